#include "arkdem/integrators/arkode_erk.hpp"
#include "arkdem/integrators/methods.hpp"
#include "arkdem/integrators/verlet.hpp"

namespace arkdem {

std::unique_ptr<Integrator> make_integrator(const IntegratorSettings& settings, DemSystem& sys, double dt) {
  if (settings.name == "verlet") return std::make_unique<VelocityVerlet>();
  if (settings.name == "leapfrog") return std::make_unique<Leapfrog>();
  if (is_arkode_method(settings.name)) return std::make_unique<ArkodeErk>(sys, settings, dt);
  throw std::invalid_argument("unknown integrator '" + settings.name + "'");
}

}  // namespace arkdem
