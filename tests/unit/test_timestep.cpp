#include <gtest/gtest.h>

#include "arkdem/timestep.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

TEST(Timestep, RayleighTimeOfThePeerBenchmarkMaterial) {
  // r = 1 mm, rho = 2500, E = 1e7 Pa, nu = 0.3 (physics-references.md, peer benchmark scene). By hand:
  // sqrt(2 * 2500 * 1.3) = 80.6226; pi * 1e-3 * 80.6226 = 0.253284; sqrt(1e7) = 3162.278;
  // 0.163 * 0.3 + 0.8766 = 0.9255; 0.253284 / (3162.278 * 0.9255) = 8.6543e-5 s.
  // physics-references.md quotes dt = 0.2 T_Rayleigh = 1.7308e-5 s for the same scene.
  const Material m{"m", 2500, 1e7, 0.3};
  EXPECT_NEAR(rayleigh_time(1e-3, m), 8.6543e-5, 1e-9);
  EXPECT_NEAR(0.2 * rayleigh_time(1e-3, m), 1.7308e-5, 1e-9);
}

TEST(Timestep, MinimumOverActiveParticlesNamesTheParticle) {
  json j{{"materials", {material("a", 2500, 1e7, 0.3), material("b", 7800, 2e11, 0.3)}},
         {"interactions", {hertz("a", "a", 1), hertz("a", "b", 1), hertz("b", "b", 1)}},
         {"particles", {particle(0, 0, 0, 0, 0, 0, 1e-3, "a"), particle(1, 0, 0, 0, 0, 0, 2e-3, "b"),
                        particle(2, 0, 0, 0, 0, 0, 1e-3, "b")}},
         {"simulator", {{"simulation_step", {{"fraction_of_recommended", 0.25}}}, {"saving_step", 1}, {"end_time", 1}}}};
  const Scene s = make_scene(j);
  // Steel, by hand: sqrt(2 * 7800 * 1.3) = 142.408; pi * 1e-3 * 142.408 = 0.447387; sqrt(2e11) * 0.9255 = 413896.2;
  // T = 1.08092e-6 s, set by particle 2 (the smaller steel one).
  const TimestepReport t = recommend_timestep(s);
  EXPECT_EQ(t.rayleigh_particle, 2);
  EXPECT_NEAR(t.t_rayleigh, 1.08092e-6, 1e-11);
  EXPECT_DOUBLE_EQ(t.recommended, t.t_rayleigh);  // seed rule without bonds
  EXPECT_DOUBLE_EQ(s.simulator.simulation_step, 0.25 * t.t_rayleigh);
  // With particle 2 inactive the larger steel particle sets it.
  const TimestepReport t2 = recommend_timestep(s, {1, 1, 0});
  EXPECT_EQ(t2.rayleigh_particle, 1);
  EXPECT_NEAR(t2.t_rayleigh, 2 * 1.08092e-6, 2e-11);
}
