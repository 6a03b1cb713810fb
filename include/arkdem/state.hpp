// Dynamic state and fixed per-particle properties, as SoA arrays sized by what the scene needs:
// x and v always; w only when something in the scene can make torque (friction or rolling resistance).
#pragma once
#include <cstdint>
#include <vector>

#include "arkdem/vec3.hpp"

namespace arkdem {

struct ParticleProps {
  std::vector<double> radius, mass, inv_mass, inv_inertia;  // inertia of a solid sphere 2/5 m R^2
  // inverses are 0 for fixed particles (and inv_inertia with locked rotation)
  std::vector<int> material;
  std::vector<std::uint8_t> fixed;  // 1 for a clamped particle (never moves)
  std::size_t size() const { return radius.size(); }
  double inertia(std::size_t i) const { return 0.4 * mass[i] * radius[i] * radius[i]; }  // solid sphere, 2/5 m R^2
};

struct State {
  std::vector<Vec3> x, v, w;  // w is empty when the scene has no rotation
  std::vector<std::uint8_t> active;
  std::size_t size() const { return x.size(); }
  bool has_rotation() const { return !w.empty(); }
};

}  // namespace arkdem
