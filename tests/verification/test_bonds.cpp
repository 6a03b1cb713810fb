// Solid bonds against closed forms (docs/physics.md "Solid bonds").
// Two-body oscillators: a bond between two equal free spheres is a spring between two bodies; each mode has the
// reduced inertia of the pair (m/2 or I/2), so w^2 = 2 k / m (axial, k_n = E A / L0), 2 k_tw / I (twist,
// k_tw = G J / L0) and 2 k_b / I (symmetric bending, equal and opposite rotations: no shear is excited since the
// relative velocity at the centre, v_j - v_i - L/2 (w_i + w_j) x n, stays 0). Source: the two-body harmonic
// oscillator (e.g. Goldstein, Classical Mechanics, ch. 6) with the beam stiffnesses of Potyondy & Cundall (2004).
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>

#include <cmath>
#include <numbers>

#include "arkdem/integrators/integrator.hpp"
#include "arkdem/rhs.hpp"
#include "arkdem/simulator.hpp"
#include "arkdem/timestep.hpp"
#include "support/scenes.hpp"

namespace arkdem {
namespace {

using test::json;
constexpr double kE = 1e8, kNu = 0.25, kRho = 2000, kR = 1e-3, kD = 1e-3;  // bond diameter = particle radius
const double kG = kE / (2 * (1 + kNu));
const double kL0 = 2 * kR;
const double kA = std::numbers::pi * kD * kD / 4, kI = std::numbers::pi * std::pow(kD, 4) / 64, kJ = 2 * kI;
const double kMass = 4.0 / 3.0 * std::numbers::pi * kR * kR * kR * kRho;
const double kInertia = 0.4 * kMass * kR * kR;

json bonded_pair(json pi, json pj, json bond_extra = json::object(), double dt = 0, double end = 0) {
  json bond = {{"particles", {0, 1}}, {"material", "b"}, {"diameter", kD}};
  for (auto& [k, v] : bond_extra.items()) bond[k] = v;
  return {{"materials", {test::material("p", kRho, kE, kNu), test::material("b", kRho, kE, kNu)}},
          {"interactions", {test::hertz("p", "p", 1.0)}},
          {"particles", {pi, pj}},
          {"bonds", {bond}},
          {"simulator", test::simulator(dt > 0 ? dt : 1e-7, dt > 0 ? dt : 1e-7, end > 0 ? end : 1e-6)}};
}

json sphere(double x, Vec3 v = {}, Vec3 w = {}) {
  return {{"position", {x, 0, 0}}, {"velocity", {v.x, v.y, v.z}}, {"angular_velocity", {w.x, w.y, w.z}},
          {"radius", kR}, {"material", "p"}};
}

// Period of a signal from its upward zero crossings (linear interpolation), over a run of `steps` Verlet steps.
template <class Signal>
double measured_period(DemSystem& sys, double dt, int steps, Signal signal) {
  auto integ = make_integrator(IntegratorSettings{}, sys, dt);
  std::vector<double> ups;
  double prev = signal(sys);
  for (int k = 1; k <= steps; ++k) {
    integ->step(sys, dt);
    const double cur = signal(sys);
    if (prev < 0 && cur >= 0) ups.push_back((k - 1 + prev / (prev - cur)) * dt);
    prev = cur;
  }
  EXPECT_GE(ups.size(), 3u);
  return (ups.back() - ups.front()) / static_cast<double>(ups.size() - 1);
}

// Steps until bond 0 breaks; the time it broke at, or -1 if it held for `max_steps`.
double time_of_break(DemSystem& sys, Integrator& integ, double dt, int max_steps) {
  for (int s = 1; s <= max_steps; ++s) {
    integ.step(sys, dt);
    if (sys.bond_status()[0] == DemSystem::BondStatus::Broken) return s * dt;
  }
  return -1;
}

TEST(Bonds, AxialPeriodIsTwoBodyClosedForm) {
  const double k = kE * kA / kL0;
  const double period = 2 * std::numbers::pi / std::sqrt(2 * k / kMass);
  const double v0 = 1e-3;
  DemSystem sys(test::make_scene(bonded_pair(sphere(0, {-v0, 0, 0}), sphere(kL0, {v0, 0, 0}))));
  const double dt = period / 400;
  // Signal: stretch velocity (starts positive: first upward crossing after one period).
  const double t = measured_period(sys, dt, 2000, [](const DemSystem& s) {
    return s.state().v[1].x - s.state().v[0].x;
  });
  RecordProperty("period_ratio", std::to_string(t / period));
  EXPECT_NEAR(t / period, 1.0, 2e-4);  // Verlet's period error at w dt = 2 pi / 400 is (w dt)^2 / 24 = 1e-5
}

TEST(Bonds, TorsionalPeriodIsTwoBodyClosedForm) {
  const double k = kG * kJ / kL0;
  const double period = 2 * std::numbers::pi / std::sqrt(2 * k / kInertia);
  const double w0 = 1e-2;
  DemSystem sys(test::make_scene(bonded_pair(sphere(0, {}, {-w0, 0, 0}), sphere(kL0, {}, {w0, 0, 0}))));
  const double t = measured_period(sys, period / 400, 2000, [](const DemSystem& s) {
    return s.state().w[1].x - s.state().w[0].x;
  });
  EXPECT_NEAR(t / period, 1.0, 2e-4);
  EXPECT_LT(std::fabs(sys.state().v[0].x) + std::fabs(sys.state().v[0].y), 1e-12);  // no translation excited
}

TEST(Bonds, SymmetricBendingPeriodIsTwoBodyClosedForm) {
  const double k = kE * kI / kL0;
  const double period = 2 * std::numbers::pi / std::sqrt(2 * k / kInertia);
  const double w0 = 1e-2;
  DemSystem sys(test::make_scene(bonded_pair(sphere(0, {}, {0, -w0, 0}), sphere(kL0, {}, {0, w0, 0}))));
  const double t = measured_period(sys, period / 400, 2000, [](const DemSystem& s) {
    return s.state().w[1].y - s.state().w[0].y;
  });
  EXPECT_NEAR(t / period, 1.0, 2e-4);
}

// Breakage in tension: equal and opposite velocities stretch the bond as s(t) = (2 v0 / w) sin(w t); the tensile
// stress k_n s / A reaches sigma when s = sigma L0 / E, at t_b = asin(sigma L0 w / (2 v0 E)) / w.
TEST(Bonds, BreaksInTensionAtTheStrength) {
  const double k = kE * kA / kL0, w = std::sqrt(2 * k / kMass);
  const double v0 = 1e-2, sigma = 0.5 * (2 * v0 / w) * kE / kL0;  // half the peak stress
  const double t_b = std::asin(sigma * kL0 * w / (2 * v0 * kE)) / w;
  const double dt = (2 * std::numbers::pi / w) / 2000;
  DemSystem sys(test::make_scene(bonded_pair(sphere(0, {-v0, 0, 0}), sphere(kL0, {v0, 0, 0}),
                                             {{"tensile_strength", sigma}, {"shear_strength", 1e30}})));
  auto integ = make_integrator(IntegratorSettings{}, sys, dt);
  const double broke_at = time_of_break(sys, *integ, dt, 2000);
  ASSERT_GT(broke_at, 0);
  EXPECT_NEAR(broke_at, t_b, 1.01 * dt);
  // Afterwards nothing holds the particles: they separate at constant velocity, and the bond stays broken.
  const double gap_rate = sys.state().v[1].x - sys.state().v[0].x;
  EXPECT_GT(gap_rate, 0);
  for (int s = 0; s < 200; ++s) integ->step(sys, dt);
  EXPECT_NEAR(sys.state().v[1].x - sys.state().v[0].x, gap_rate, 1e-12 * std::fabs(gap_rate));
  EXPECT_EQ(sys.bond_status()[0], DemSystem::BondStatus::Broken);
  EXPECT_EQ(sys.energies().elastic_bond, 0.0);
}

// Breakage in shear through twisting: the twist moment k_tw theta(t), theta = (2 w0 / W) sin(W t), gives the
// shear stress |m_tw| (d/2) / J; it reaches tau at t_b = asin(tau J W / (k_tw (d/2) 2 w0)) / W.
TEST(Bonds, BreaksInShearByTwistAtTheStrength) {
  const double k_tw = kG * kJ / kL0, W = std::sqrt(2 * k_tw / kInertia);
  const double w0 = 1.0;
  const double peak = k_tw * (2 * w0 / W) * (0.5 * kD) / kJ;
  const double tau = 0.6 * peak;
  const double t_b = std::asin(tau / peak) / W;
  const double dt = (2 * std::numbers::pi / W) / 2000;
  DemSystem sys(test::make_scene(bonded_pair(sphere(0, {}, {-w0, 0, 0}), sphere(kL0, {}, {w0, 0, 0}),
                                             {{"tensile_strength", 1e30}, {"shear_strength", tau}})));
  auto integ = make_integrator(IntegratorSettings{}, sys, dt);
  const double broke_at = time_of_break(sys, *integ, dt, 2000);
  ASSERT_GT(broke_at, 0);
  EXPECT_NEAR(broke_at, t_b, 1.01 * dt);
}

// A bonded pair that leaves the simulation domain: its particles and its bond become inactive (not broken).
TEST(Bonds, DomainExitDeactivatesBonds) {
  json j = bonded_pair(sphere(0, {0, 0, 1.0}), sphere(kL0, {0, 0, 1.0}), json::object(), 1e-5, 2e-3);
  j["simulator"]["simulation_domain"] = {{"min", {-0.01, -0.01, -0.01}}, {"max", {0.01, 0.01, 0.001}}};
  Simulator sim(test::make_scene(j));
  sim.run(nullptr, {});
  EXPECT_EQ(sim.system().state().active[0], 0);
  EXPECT_EQ(sim.system().bond_status()[0], DemSystem::BondStatus::Inactive);
}

// Cantilever: particle 0 is fixed (a clamp: no translation, no rotation), N bonds of length L0, a small
// transverse tip load P. Static tip deflection of this chain of rigid spheres joined by beam bonds (sum over the
// bonds of the rotation M_k / k_b times its lever, M_k = P (N - k - 1/2) L0, plus the shear P / k_t of each bond):
//   delta = P L^3 / (3 E I) (1 - 1/(4 N^2)) + P L / (G A),   L = N L0,
// i.e. Timoshenko's cantilever with shear coefficient 1 and a discretisation correction 1/(4N^2) to
// Euler-Bernoulli (Timoshenko & Gere, Mechanics of Materials: P L^3 / (3 E I) + P L / (kappa G A)). The static
// state is found by dynamic relaxation: Verlet steps with the velocities scaled down after each step (kinetic
// damping, a test-only driver), which leaves the static equilibrium unchanged.
TEST(Bonds, CantileverTipDeflectionMatchesBeamTheory) {
  const int nb = 10;
  const double P = 1e-4;  // N: small (tip deflection ~ 1e-3 of the length)
  json parts = json::array();
  for (int k = 0; k <= nb; ++k) {
    json p = sphere(k * kL0);
    if (k == 0) p["fixed"] = true;
    if (k == nb) p["force"] = {0, 0, -P};
    parts.push_back(p);
  }
  json bonds = json::array();
  for (int k = 0; k < nb; ++k) bonds.push_back({{"particles", {k, k + 1}}, {"material", "b"}, {"diameter", kD}});
  json j = {{"materials", {test::material("p", kRho, kE, kNu), test::material("b", kRho, kE, kNu)}},
            {"interactions", {test::hertz("p", "p", 1.0)}},
            {"particles", parts},
            {"bonds", bonds},
            {"simulator", test::simulator(1e-7, 1e-7, 1e-6)}};
  const Scene scene = test::make_scene(j);
  DemSystem sys{Scene(scene)};
  const double dt = 0.1 * recommend_timestep(scene).t_bond;
  auto integ = make_integrator(IntegratorSettings{}, sys, dt);
  const double L = nb * kL0;
  const double expected = P * L * L * L / (3 * kE * kI) * (1 - 1.0 / (4 * nb * nb)) + P * L / (kG * kA);
  // Kinetic damping near critical for the fundamental (w1 = 3.516 sqrt(E I / (rho_l L^4)), rho_l = m / L0).
  const double w1 = 3.516 * std::sqrt(kE * kI / (kMass / kL0 * std::pow(L, 4)));
  const double keep = 1 - 2 * w1 * dt;
  double deflection = 0;
  for (int s = 0; s < 60000; ++s) {
    integ->step(sys, dt);
    for (auto& v : sys.state().v) v *= keep;
    for (auto& w : sys.state().w) w *= keep;
    deflection = -sys.state().x[nb].z;
  }
  EXPECT_EQ(sys.state().x[0].z, 0.0);  // the clamp never moved
  RecordProperty("deflection_over_expected", std::to_string(deflection / expected));
  // 0.1 %: geometric nonlinearity at deflection/length ~ 3e-3 is ~1e-5; the relaxation residual is checked
  // by the tip velocity.
  EXPECT_NEAR(deflection / expected, 1.0, 1e-3) << "deflection " << deflection << " expected " << expected;
  EXPECT_LT(std::fabs(sys.state().v[nb].z) / (w1 * expected), 1e-3);
  // Continuum Timoshenko (shear coefficient 6 (1 + nu) / (7 + 6 nu) for a circle) differs from the chain by the
  // discretisation term 1/(4 N^2) = 0.25 % and the shear coefficient: within 0.5 %.
  const double kappa = 6 * (1 + kNu) / (7 + 6 * kNu);
  EXPECT_NEAR(deflection / (P * L * L * L / (3 * kE * kI) + P * L / (kappa * kG * kA)), 1.0, 5e-3);
}

// An undamped bonded agglomerate (fcc, every neighbour pair bonded) with random velocities, no gravity and no
// contacts acting (all neighbours bonded): velocity Verlet at 0.1 T_bond conserves the energy to second order,
// and momentum exactly (the bond forces and moments are equal and opposite, the lever torques balance).
TEST(Bonds, UndampedAgglomerateConservesEnergyAndMomentum) {
  json j = {{"materials", {test::material("p", kRho, kE, kNu), test::material("b", kRho, kE, kNu)}},
            {"interactions", {test::hertz("p", "p", 1.0)}},
            {"generators", {{{"type", "agglomerate"}, {"packing", "fcc"}, {"centre", {0, 0, 0}},
                             {"agglomerate_radius", 4.5 * kR}, {"spacing", 2 * kR}, {"radius", kR},
                             {"material", "p"}, {"random_velocity", {{"amplitude", 0.01}, {"seed", 3}}},
                             {"bond", {{"material", "b"}, {"diameter_ratio", 0.5}}}}}},
            {"simulator", test::simulator(1e-7, 1e-7, 1e-6)}};
  const Scene scene = test::make_scene(j);
  ASSERT_GT(scene.bonds.size(), 3 * scene.particles.size());  // fcc neighbours: a well-connected structure
  // The agglomerate's highest frequency is well above the two-body sqrt(2 k_n / m) that T_bond is built on (12
  // bonded neighbours, shear-rotation coupling), so the step fraction matters: the energy error is checked for
  // second order (error ratio ~4 when the step halves) and size at the smaller step.
  double worst_at[2] = {0, 0};
  const double fracs[2] = {0.1, 0.05};
  for (int f = 0; f < 2; ++f) {
    DemSystem sys{Scene(scene)};
    const double dt = fracs[f] * recommend_timestep(scene).t_bond;
    auto integ = make_integrator(IntegratorSettings{}, sys, dt);
    const double e0 = sys.energies().mechanical();
    const int steps = static_cast<int>(400 * 0.1 / fracs[f]) * 10;  // the same physical time
    for (int s = 0; s < steps; ++s) {
      integ->step(sys, dt);
      if (s % 10 == 0) worst_at[f] = std::max(worst_at[f], std::fabs(sys.energies().mechanical() - e0) / e0);
    }
    EXPECT_GT(sys.energies().elastic_bond, 0.05 * e0);  // the bonds take part
    Vec3 p{};
    for (std::size_t i = 0; i < sys.state().size(); ++i) p += sys.props().mass[i] * sys.state().v[i];
    Vec3 p0{};
    for (const Particle& q : scene.particles) p0 += kMass * q.velocity;
    EXPECT_LT(norm(p - p0), 1e-10 * kMass * 0.01 * static_cast<double>(scene.particles.size()));
    // Angular momentum about the origin, sum of m x × v + I w: conserved only if the lever torques are right.
    Vec3 l{}, l0{};
    for (std::size_t i = 0; i < sys.state().size(); ++i)
      l += sys.props().mass[i] * cross(sys.state().x[i], sys.state().v[i]) + sys.props().inertia(i) * sys.state().w[i];
    for (const Particle& q : scene.particles) l0 += kMass * cross(q.position, q.velocity);
    EXPECT_LT(norm(l - l0), 1e-9 * norm(l0)) << "angular momentum";
  }
  RecordProperty("energy_error_0.1", std::to_string(worst_at[0]));
  RecordProperty("energy_error_0.05", std::to_string(worst_at[1]));
  EXPECT_LT(worst_at[1], 1e-2);
  EXPECT_NEAR(worst_at[0] / worst_at[1], 4.0, 1.5) << worst_at[0] << " " << worst_at[1];
}

// The same agglomerate integrated by ARKODE RK4, the bond state in the ODE state: energy conserved to RK4 accuracy.
TEST(Bonds, ArkodeRk4CarriesTheBondState) {
  json j = {{"materials", {test::material("p", kRho, kE, kNu), test::material("b", kRho, kE, kNu)}},
            {"interactions", {test::hertz("p", "p", 1.0)}},
            {"generators", {{{"type", "beam"}, {"count", 6}, {"start", {0, 0, 0}}, {"radius", kR}, {"material", "p"},
                             {"bond", {{"material", "b"}, {"diameter_ratio", 0.5}}}}}},
            {"simulator", test::simulator(1e-7, 1e-7, 1e-6)}};
  Scene scene = test::make_scene(j);
  ASSERT_EQ(scene.bonds.size(), 5u);
  scene.particles[0].velocity = {0, 0, 0.01};
  scene.particles[5].angular_velocity = {1, 2, 3};
  for (const char* name : {"verlet", "arkode:RK4"}) {
    DemSystem sys{Scene(scene)};
    IntegratorSettings is;
    is.name = name;
    const double dt = 0.05 * recommend_timestep(scene).t_bond;
    auto integ = make_integrator(is, sys, dt);
    const double e0 = sys.energies().mechanical();
    for (int s = 0; s < 2000; ++s) integ->step(sys, dt);
    const double err = std::fabs(sys.energies().mechanical() - e0) / e0;
    EXPECT_LT(err, std::string(name) == "verlet" ? 2e-3 : 1e-4) << name;
    EXPECT_GT(sys.energies().elastic_bond, 0.0) << name;
  }
}

// While a bond holds, the contact between its particles is off; once it breaks, the contact acts. Two overlapping
// spheres (centre distance 1.9 R) bonded at that distance sit still; spun in opposite senses about their axis, the
// twist breaks the bond and the Hertz contact then pushes them apart.
TEST(Bonds, ContactIsOffWhileBondedAndOnAfterBreakage) {
  const double gap = 1.9 * kR;
  {
    DemSystem sys(test::make_scene(bonded_pair(sphere(0), sphere(gap))));
    EXPECT_EQ(sys.forces().touching, 0u);  // overlapping, but bonded: no contact
    auto integ = make_integrator(IntegratorSettings{}, sys, 1e-7);
    for (int s = 0; s < 100; ++s) integ->step(sys, 1e-7);
    EXPECT_EQ(norm(sys.state().v[0]) + norm(sys.state().v[1]), 0.0);
  }
  const double k_tw = kG * kJ / gap, W = std::sqrt(2 * k_tw / kInertia);
  const double w0 = 1.0, tau = 0.3 * k_tw * (2 * w0 / W) * (0.5 * kD) / kJ;
  DemSystem sys(test::make_scene(bonded_pair(sphere(0, {}, {-w0, 0, 0}), sphere(gap, {}, {w0, 0, 0}),
                                             {{"shear_strength", tau}})));
  const double dt = (2 * std::numbers::pi / W) / 2000;
  auto integ = make_integrator(IntegratorSettings{}, sys, dt);
  for (int s = 0; s < 3000; ++s) integ->step(sys, dt);
  EXPECT_EQ(sys.bond_status()[0], DemSystem::BondStatus::Broken);
  EXPECT_GT(sys.state().v[1].x - sys.state().v[0].x, 0.0);  // pushed apart by the contact
  EXPECT_GT(sys.state().x[1].x - sys.state().x[0].x, 2 * kR);  // and separated
}

// An agglomerate dropped on a floor shatters; the balance closes once the energy released by breakage is counted,
// and 1 and 2 threads give bitwise identical trajectories (more bonds than kParallelMin: the bond loop runs in
// parallel).
Scene shattering_agglomerate(double agglomerate_radius) {
  json j = {{"materials", {test::material("p", 2500, 1e8, 0.25), test::material("b", 2000, 5e7, 0.25)}},
            {"interactions", {test::hertz("p", "p", 0.5, 0.4), test::hertz("p", "rigid", 0.5, 0.4)}},
            {"generators", {{{"type", "agglomerate"}, {"packing", "fcc"}, {"centre", {0, 0, agglomerate_radius + 1e-4}},
                             {"agglomerate_radius", agglomerate_radius}, {"spacing", 2 * kR}, {"radius", kR},
                             {"material", "p"}, {"velocity", {0, 0, -3.0}},
                             {"bond", {{"material", "b"}, {"diameter_ratio", 0.5}, {"tensile_strength", 4e5},
                                       {"shear_strength", 4e5}}}}}},
            {"walls", {test::floor_wall()}},
            {"simulator", test::simulator(0, 1e-4, 3e-3, {0, 0, -9.81})}};
  j["simulator"]["simulation_step"] = {{"fraction_of_recommended", 1.0}};
  return test::make_scene(j);
}

TEST(Bonds, ShatteringBalancesEnergyWithBreakage) {
  Simulator sim(shattering_agglomerate(6 * kR));
  while (!sim.finished()) ASSERT_FALSE(sim.step());
  const DemSystem& sys = sim.system();
  std::size_t broken = 0;
  for (auto st : sys.bond_status()) broken += st == DemSystem::BondStatus::Broken;
  EXPECT_GT(broken, sys.bond_status().size() / 2);
  const Energies e = sys.energies();
  EXPECT_GT(e.released_by_breakage, 0.05 * sys.initial_energy());
  const double flow = sys.initial_energy() + std::fabs(e.external_work) + e.dissipated;
  // Hertz-Mindlin's own non-conservation (docs/physics.md) is a few percent of the flow; breakage is counted.
  EXPECT_LT(std::fabs(e.excess(sys.initial_energy())) / flow, 0.03);
  RecordProperty("balance_residual", std::to_string(e.excess(sys.initial_energy()) / flow));
}

TEST(Bonds, OneAndTwoThreadsBitwiseIdentical) {
  const int before = omp_get_max_threads();
  std::vector<Vec3> x[2], w[2];
  std::vector<DemSystem::BondStatus> st[2];
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    Simulator sim(shattering_agglomerate(10 * kR));
    ASSERT_GT(sim.system().bond_params().size(), kParallelMin);
    for (int s = 0; s < 400 && !sim.finished(); ++s) ASSERT_FALSE(sim.step());
    x[t] = sim.system().state().x;
    w[t] = sim.system().state().w;
    st[t] = sim.system().bond_status();
  }
  omp_set_num_threads(before);
  EXPECT_EQ(std::memcmp(x[0].data(), x[1].data(), x[0].size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(w[0].data(), w[1].data(), w[0].size() * sizeof(Vec3)), 0);
  EXPECT_EQ(st[0], st[1]);
}

// T_bond and the recommended step by hand: K_b,max = E A / L0 (> E A / (2 L0 (1 + nu))), m_min the lighter particle.
TEST(Bonds, BondTimeStepByHand) {
  json pj = sphere(kL0 + 0.5 * kR);
  pj["radius"] = 0.5 * kR;  // the lighter particle
  const Scene scene = test::make_scene(bonded_pair(sphere(0), pj));
  const TimestepReport t = recommend_timestep(scene);
  const double l_init = kL0 + 0.5 * kR - 0.0;
  const double m_min = kMass / 8;
  const double k_max = kE * kA / l_init;
  EXPECT_NEAR(t.t_bond, 2 * std::sqrt(m_min / k_max), 1e-15);
  EXPECT_EQ(t.bond, 0);
  EXPECT_NEAR(t.bond_m_min, m_min, 1e-18);
  EXPECT_NEAR(t.recommended, 0.1 * std::min(t.t_rayleigh, t.t_bond), 1e-18);
  // Without the bond, the recommendation is T_Rayleigh itself.
  Scene unbonded = scene;
  unbonded.bonds.clear();
  EXPECT_EQ(recommend_timestep(unbonded).recommended, recommend_timestep(unbonded).t_rayleigh);
  // A bond of an inactive particle does not count.
  EXPECT_EQ(recommend_timestep(scene, {1, 0}).bond, -1);
}

}  // namespace
}  // namespace arkdem
