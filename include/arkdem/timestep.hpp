// Recommended time step, as the seed defines it:
//   T_Rayleigh = min over active particles of  pi R sqrt(2 rho (1 + nu)) / ( sqrt(E) (0.163 nu + 0.8766) )
//   recommended = T_Rayleigh (no bonds); with bonds 0.1 min(T_Rayleigh, T_bond) (bonds arrive with their issue).
#pragma once
#include <cstdint>
#include <vector>

#include "arkdem/scene.hpp"

namespace arkdem {

double rayleigh_time(double radius, const Material& m);

struct TimestepReport {
  double t_rayleigh = 0;
  std::int64_t rayleigh_particle = -1;  // the particle that sets it (-1: no active particle)
  double recommended = 0;
  double scene_step = 0;
};

// Over the particles flagged active (all when `active` is empty).
TimestepReport recommend_timestep(const Scene& scene, const std::vector<std::uint8_t>& active = {});

}  // namespace arkdem
