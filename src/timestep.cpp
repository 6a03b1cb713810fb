#include "arkdem/timestep.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace arkdem {

double rayleigh_time(double radius, const Material& m) {
  const double nu = m.poisson_ratio;
  return std::numbers::pi * radius * std::sqrt(2.0 * m.density * (1.0 + nu)) /
         (std::sqrt(m.youngs_modulus) * (0.163 * nu + 0.8766));
}

TimestepReport recommend_timestep(const Scene& scene, const std::vector<std::uint8_t>& active) {
  TimestepReport r;
  r.t_rayleigh = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < scene.particles.size(); ++i) {
    if (!active.empty() && !active[i]) continue;
    const Particle& p = scene.particles[i];
    const double t = rayleigh_time(p.radius, scene.materials[p.material]);
    if (t < r.t_rayleigh) { r.t_rayleigh = t; r.rayleigh_particle = static_cast<std::int64_t>(i); }
  }
  r.recommended = r.t_rayleigh;
  r.scene_step = scene.simulator.simulation_step;
  return r;
}

}  // namespace arkdem
