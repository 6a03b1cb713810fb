// Free fall: velocity Verlet integrates a constant acceleration exactly, so the trajectory equals
// x0 + v0 t + g t^2 / 2 to round-off (any symplectic second-order scheme does).
#include <gtest/gtest.h>

#include "arkdem/simulator.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {
Scene free_fall(const std::string& integrator) {
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 1.0)}},
         {"particles", {particle(0, 0, 1, 1.0, -0.5, 2.0, 1e-3, "m")}},
         {"simulator", simulator(1e-3, 1e-2, 0.7, {0.3, 0, -9.81})}};
  j["simulator"]["integrator"] = integrator;
  return make_scene(j);
}
}  // namespace

TEST(FreeFall, VelocityVerletIsExact) {
  Simulator sim(free_fall("verlet"));
  while (!sim.finished()) ASSERT_FALSE(sim.step());
  const double t = sim.time();
  ASSERT_DOUBLE_EQ(t, 0.7);
  const Vec3 x = sim.system().state().x[0], v = sim.system().state().v[0];
  EXPECT_NEAR(x.x, 1.0 * t + 0.5 * 0.3 * t * t, 1e-12);
  EXPECT_NEAR(x.y, -0.5 * t, 1e-12);
  EXPECT_NEAR(x.z, 1 + 2.0 * t - 0.5 * 9.81 * t * t, 1e-12);
  EXPECT_NEAR(v.z, 2.0 - 9.81 * t, 1e-12);
  EXPECT_NEAR(v.x, 1.0 + 0.3 * t, 1e-12);
  // Energy balance: kinetic energy change equals the work of gravity.
  const Energies e = sim.system().energies();
  EXPECT_NEAR(e.excess(sim.system().initial_energy()), 0.0, 1e-12 * e.kinetic_translational);
}

TEST(FreeFall, LeapfrogPositionsExactVelocitiesHalfStepBehind) {
  Simulator sim(free_fall("leapfrog"));
  while (!sim.finished()) ASSERT_FALSE(sim.step());
  const double t = sim.time(), dt = 1e-3;
  const Vec3 x = sim.system().state().x[0], v = sim.system().state().v[0];
  EXPECT_NEAR(x.z, 1 + 2.0 * t - 0.5 * 9.81 * t * t, 1e-12);
  // MUSEN's kick-drift with an initial half kick stores v at t - dt/2.
  EXPECT_NEAR(v.z, 2.0 - 9.81 * (t - 0.5 * dt), 1e-12);
}
