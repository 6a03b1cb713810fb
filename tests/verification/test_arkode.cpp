// ARKODE path: observed convergence order of every method through the real DEM right-hand side, the FSAL-bug
// guard, the same physics as velocity Verlet, closed-form impacts with RK4, thread independence, stability bounds.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>

#include "arkdem/integrators/arkode_erk.hpp"
#include "arkdem/integrators/methods.hpp"
#include "arkdem/simulator.hpp"
#include "support/impact.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {

// A sphere pressed onto a rigid plane by a strong field (1e4 m/s^2), oscillating on its Hertz contact with half the
// static overlap as amplitude, so the contact never opens: a smooth, nonlinear ODE through the full DEM RHS.
// The plane sits at z = -R so the centre oscillates about z = 0 (round-off relative to the motion, not to R).
json pressed_sphere(const std::string& method, double dt, double end) {
  const double r = 1e-3, rho = 2500, E = 1e7, nu = 0.3, g = 1e4;
  const double m = 4.0 / 3.0 * M_PI * r * r * r * rho, e_star = E / (1 - nu * nu);
  const double d_eq = std::pow(m * g / (4.0 / 3.0 * e_star * std::sqrt(r)), 2.0 / 3.0);
  json j{{"materials", {material("m", rho, E, nu)}},
         {"interactions", {hertz("m", "rigid", 1.0)}},
         {"particles", {particle(0, 0, -0.5 * d_eq, 0, 0, 0, r, "m")}},
         {"walls", {floor_wall(-r)}},
         {"simulator", simulator(dt, end, end, {0, 0, -g})}};
  j["simulator"]["integrator"] = method;
  return j;
}

// Linearised period of the pressed sphere: w^2 = K_n / m at the static overlap.
double pressed_period() {
  const double r = 1e-3, rho = 2500, E = 1e7, nu = 0.3, g = 1e4;
  const double m = 4.0 / 3.0 * M_PI * r * r * r * rho, e_star = E / (1 - nu * nu);
  const double d_eq = std::pow(m * g / (4.0 / 3.0 * e_star * std::sqrt(r)), 2.0 / 3.0);
  return 2 * M_PI / std::sqrt(2 * e_star * std::sqrt(r * d_eq) / m);
}

// Final state (height, vertical velocity) of the pressed sphere.
std::pair<double, double> final_state(const std::string& method, int steps, double end) {
  Simulator s(make_scene(pressed_sphere(method, end / steps, end)));
  while (!s.finished()) {
    auto bad = s.step();
    if (bad) {
      ADD_FAILURE() << method << ": " << bad->message();
      return {NAN, NAN};
    }
  }
  EXPECT_GT(s.system().forces().touching, 0u) << method;
  return {s.system().state().x[0].z, s.system().state().v[0].z};
}

// Observed order without a reference solution: the differences d_k = |y(h_k) - y(h_k / sqrt 2)| of six runs with
// h shrinking by sqrt 2 each time behave as C h_k^p, and p is the least-squares slope of log d_k against log h_k
// (a fit over a 4x range of h averages out the pre-asymptotic wiggle that two-point estimates show for some tables).
// |.| is the phase-invariant norm sqrt(dz^2 + (dv/w)^2); horizon 2.25 periods. The coarsest step is chosen per order
// so that h w stays inside every method's stability interval and the differences stay far above round-off.
double observed_order(const std::string& method, int order) {
  const double period = pressed_period(), end = 2.25 * period, w = 2 * M_PI / period;
  const int n0 = order <= 1 ? 2048 : order == 2 ? 512 : order == 3 ? 256 : order == 4 ? 128 : order == 5 ? 64 : order == 6 ? 80 : 16;
  // Leapfrog stores velocities half a step behind the positions: compare positions only.
  const double vw = method == "leapfrog" ? 0.0 : 1.0 / w;
  std::vector<int> n;
  for (int k = 0; k <= 5; ++k) n.push_back(static_cast<int>(std::lround(n0 * std::pow(2.0, 0.5 * k))));
  std::vector<std::pair<double, double>> y;
  for (int steps : n) y.push_back(final_state(method, steps, end));
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const int m = static_cast<int>(n.size()) - 1;
  for (int k = 0; k < m; ++k) {
    const double d = std::hypot(y[k].first - y[k + 1].first, (y[k].second - y[k + 1].second) * vw);
    EXPECT_GT(d, 1e-17) << method << " at " << n[k] << " steps: differences at round-off, the order is not measurable";
    const double lx = std::log(end / n[k]), ly = std::log(d);
    sx += lx; sy += ly; sxx += lx * lx; sxy += lx * ly;
  }
  return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

double final_height(const std::string& method, int steps, double end) { return final_state(method, steps, end).first; }

}  // namespace

TEST(ArkodeConvergence, EveryMethodShowsItsDesignOrder) {
  // Within 0.2 of the design order, and never below q - 0.5 (SUNDIALS' ark_kepler criterion).
  // One documented exception to the 0.2 band: VERNER_8_5_6 approaches its order slowly on this problem (two-point
  // orders 7.76, 5.00, 5.55, 5.82 for 24, 48, 96, 192 steps; fits over 64, 72, 80 starting steps give 5.44, 5.52,
  // 5.58) and round-off arrives before it settles, so it is held to the q - 0.5 criterion only.
  for (const auto& m : describe_methods()) {
    const double p = observed_order(m.name, m.order);
    std::printf("%-30s design %d observed %.3f\n", m.name.c_str(), m.order, p);
    EXPECT_GT(p, m.order - 0.5) << m.name;
    if (m.name != "arkode:VERNER_8_5_6") EXPECT_NEAR(p, m.order, 0.2) << m.name;
  }
}

TEST(ArkodeConvergence, FsalBugGuard) {
  // SUNDIALS 6.4.1 reuses the last stage of any table with c_s = 1 as the next first stage; for the non-FSAL
  // classic RK4 that gives order 3 (platform-notes.md). With the workaround RK4 and Heun-Euler keep their order,
  // and every step costs exactly `stages` evaluations on a frictionless scene (the first stage is served by the
  // post-step evaluation, never by the stale last stage).
  EXPECT_NEAR(observed_order("arkode:RK4", 4), 4.0, 0.2);
  EXPECT_NEAR(observed_order("arkode:HEUN_EULER_2_1_2", 2), 2.0, 0.2);
  Simulator s(make_scene(pressed_sphere("arkode:RK4", pressed_period() / 50, pressed_period())));
  while (!s.finished()) ASSERT_FALSE(s.step());
  EXPECT_EQ(s.integrator().force_evaluations(), 1 + 4 * s.steps_done());
}

TEST(ArkodeStability, BoundsFromStabilityPolynomials) {
  // Hairer & Wanner, Solving ODEs II, sec. IV.2: classic RK4 reaches 2 sqrt 2 on the imaginary axis and 2.7853 on
  // the negative real axis; 3-stage third order sqrt 3 and 2.5127; forward Euler and 2-stage RK2: 2 on the real
  // axis and unstable on the imaginary axis. Velocity Verlet: 2 (physics-references.md) and 4 for pure damping.
  auto b = [](const std::string& n) { return stability_bounds(load_butcher_table(n)); };
  EXPECT_NEAR(b("arkode:RK4").imaginary, 2 * std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(b("arkode:RK4").negative_real, 2.7853, 1e-4);
  EXPECT_NEAR(b("arkode:RK4_38").imaginary, 2 * std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(b("arkode:SSPRK3").imaginary, std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(b("arkode:SSPRK3").negative_real, 2.5127, 1e-4);
  EXPECT_EQ(b("arkode:FORWARD_EULER").imaginary, 0.0);
  EXPECT_NEAR(b("arkode:FORWARD_EULER").negative_real, 2.0, 1e-6);
  EXPECT_EQ(b("arkode:HEUN").imaginary, 0.0);
  EXPECT_EQ(b("arkode:MIDPOINT").imaginary, 0.0);
  EXPECT_NEAR(verlet_stability_bounds().imaginary, 2.0, 1e-6);
  EXPECT_NEAR(verlet_stability_bounds().negative_real, 4.0, 1e-6);
  EXPECT_TRUE(load_butcher_table("arkode:DORMAND_PRINCE_7_4_5").fsal());
  EXPECT_FALSE(load_butcher_table("arkode:RK4").fsal());
  EXPECT_EQ(arkode_method_names().size(), 21u);
}

TEST(ArkodePhysics, SameTrajectoryAsVerletAsTheStepShrinks) {
  // Frictional, rotating, three-body oblique collision with a wall: the two integrators solve the same equations,
  // so their difference falls with the step.
  auto scene = [](const std::string& method, double dt) {
    json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
           {"interactions", {hertz("m", "m", 0.6, 0.4), hertz("m", "rigid", 0.6, 0.4)}},
           {"particles", {particle(0, 0, 1.2e-3, 0.3, 0.05, -0.2, 1e-3, "m"), particle(2.3e-3, 0.4e-3, 1.1e-3, -0.2, 0, -0.1, 1e-3, "m"),
                          particle(1.0e-3, 2.4e-3, 1.5e-3, 0, -0.3, 0, 1e-3, "m")}},
           {"walls", {floor_wall()}},
           {"simulator", simulator(dt, 1e-3, 2e-2, {0, 0, -9.81})}};
    j["simulator"]["integrator"] = method;
    return make_scene(j);
  };
  auto final_state = [&](const std::string& method, double dt) {
    Simulator s(scene(method, dt));
    while (!s.finished()) EXPECT_FALSE(s.step());
    return s.system().state();
  };
  auto distance = [](const State& a, const State& b) {
    double d = 0;
    for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, norm(a.x[i] - b.x[i]));
    return d;
  };
  const double coarse = distance(final_state("verlet", 4e-6), final_state("arkode:RK4", 4e-6));
  const double fine = distance(final_state("verlet", 2.5e-7), final_state("arkode:RK4", 2.5e-7));
  std::printf("Verlet - RK4 final distance: %.3e m at 4e-6 s, %.3e m at 2.5e-7 s\n", coarse, fine);
  // Contact onset and stick-slip switching make both methods about first order on such a scene (measured:
  // 8.8e-6 m -> 3.3e-7 m for a 16x smaller step). Bounds: the difference falls by more than 10x, and at the fine
  // step it is below 1e-4 of the distance the particles travelled (~5 mm).
  EXPECT_LT(fine, 0.1 * coarse);
  EXPECT_LT(fine, 5e-7);
}

TEST(ArkodePhysics, Rk4HertzImpactMatchesClosedForm) {
  // Chung & Ooi test 1 (glass, R = 0.01 m, +-10 m/s): t_c = 2.9432 d_max / v_rel, F_max = 4/3 E* sqrt(R*) d_max^{3/2}.
  const double r = 0.01, v = 10.0, E = 4.8e10, nu = 0.2, rho = 2800;
  const double e_star = E / (2 * (1 - nu * nu)), r_eff = r / 2, m_eff = 4.0 / 3.0 * M_PI * r * r * r * rho / 2;
  const double d_max = std::pow(15 * m_eff * 4 * v * v / (16 * e_star * std::sqrt(r_eff)), 0.4);
  const double t_c = 0.8 * std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9) * d_max / (2 * v);
  const double f_max = 4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(d_max, 1.5);
  json j{{"materials", {material("glass", rho, E, nu)}}, {"interactions", {hertz("glass", "glass", 1.0)}},
         {"particles", {particle(-r * (1 + 1e-6), 0, 0, v, 0, 0, r, "glass"), particle(r * (1 + 1e-6), 0, 0, -v, 0, 0, r, "glass")}},
         {"simulator", simulator(t_c / 500, 2 * t_c, 1.5 * t_c)}};
  j["simulator"]["integrator"] = "arkode:RK4";
  Simulator sim(make_scene(j));
  const ImpactRecord rec = measure_impact(
      sim, [](const DemSystem& s) { return 2e-2 - norm(s.state().x[0] - s.state().x[1]); },
      [](const DemSystem& s) { return norm(s.forces().force[0]); });
  EXPECT_NEAR(rec.duration(), t_c, 2e-3 * t_c);
  EXPECT_NEAR(rec.max_force, f_max, 2e-3 * f_max);
  EXPECT_NEAR(sim.system().state().v[1].x, v, 1e-4 * v);
}

TEST(ArkodePhysics, Rk4RestitutionAndEnergyBalance) {
  // Damped Hertz wall impact (Chung & Ooi test 3 material, e = 0.5) with RK4: requested restitution within 1 %,
  // and the energy balance (dissipation booked by the trapezoid of the dissipation rate) closes to 1 %.
  const double r = 2.5e-3, v = 3.9, E = 3.8e11, nu = 0.23, rho = 4000;
  json j{{"materials", {material("al_oxide", rho, E, nu)}}, {"interactions", {hertz("al_oxide", "rigid", 0.5)}},
         {"particles", {particle(0, 0, r * (1 + 1e-6), 0, 0, -v, r, "al_oxide")}}, {"walls", {floor_wall()}},
         {"simulator", simulator(1e-8, 1e-6, 2e-5)}};
  j["simulator"]["integrator"] = "arkode:RK4";
  Simulator s(make_scene(j));
  while (!s.finished()) ASSERT_FALSE(s.step());
  EXPECT_NEAR(s.system().state().v[0].z / v, 0.5, 0.005);
  const Energies e = s.system().energies();
  EXPECT_NEAR(e.excess(s.system().initial_energy()), 0.0, 0.01 * s.system().initial_energy());
}

TEST(ArkodeThreads, OneAndTwoThreadsBitwiseIdentical) {
  // Frictional pre-compressed lattice with walls: rebuilds (and so ERKStepResize) happen during the run.
  auto run = [](int threads) {
    omp_set_num_threads(threads);
    json gen{{"type", "lattice"}, {"packing", "fcc"}, {"counts", {8, 8, 10}}, {"spacing", 1.99e-3},
             {"origin", {1.1e-3, 1.1e-3, 1.1e-3}}, {"radius", 1e-3}, {"material", "m"},
             {"random_velocity", {{"amplitude", 0.3}, {"seed", 3}}}};
    json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
           {"interactions", {hertz("m", "m", 0.5, 0.5, 0.05), hertz("m", "rigid", 0.5, 0.5, 0.05)}},
           {"generators", {gen}}, {"walls", {floor_wall()}},
           {"simulator", simulator(1.7e-5, 1e-3, 80 * 1.7e-5, {0, 0, -9.81})}};
    j["simulator"]["integrator"] = "arkode:RK4";
    Simulator s(make_scene(j));
    while (!s.finished()) EXPECT_FALSE(s.step());
    EXPECT_GT(s.system().rebuilds(), 1u);
    EXPECT_GT(s.system().state().size(), s.system().block_size());  // more than one block of the force sweep
    return s.system().state();
  };
  const int before = omp_get_max_threads();
  const State one = run(1), two = run(2);
  omp_set_num_threads(before);
  EXPECT_EQ(std::memcmp(one.x.data(), two.x.data(), one.x.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(one.v.data(), two.v.data(), one.v.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(one.w.data(), two.w.data(), one.w.size() * sizeof(Vec3)), 0);
}

TEST(ArkodeAdaptive, DormandPrinceMeetsTolerance) {
  // Adaptive DP5 on the pressed sphere against a fine fixed-step RK4 reference: the error follows the tolerance.
  const double end = 2 * pressed_period();
  const double ref = final_height("arkode:RK4", 4000, end);
  for (double rtol : {1e-6, 1e-9}) {
    json j = pressed_sphere("arkode:DORMAND_PRINCE_7_4_5", pressed_period() / 20, end);
    j["simulator"]["integrator"] = {{"name", "arkode:DORMAND_PRINCE_7_4_5"}, {"adaptive", {{"rtol", rtol}, {"atol", 1e-14}}}};
    Simulator s(make_scene(j));
    while (!s.finished()) {
      auto bad = s.step();
      ASSERT_FALSE(bad) << bad->message();
    }
    const double err = std::fabs(s.system().state().x[0].z - ref);
    std::printf("DP5 rtol %.0e: error %.3e m, %llu evaluations, %llu rejected\n", rtol, err,
                static_cast<unsigned long long>(s.integrator().force_evaluations()),
                static_cast<unsigned long long>(s.integrator().rejected_steps()));
    EXPECT_LT(err, 1e3 * rtol * 1e-3);  // relative to the position scale (1 mm), with the usual slack of ERK control
    EXPECT_GT(s.integrator().force_evaluations(), 20u);
  }
}
