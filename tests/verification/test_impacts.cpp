// Normal impacts against closed forms (Chung & Ooi 2011, Granular Matter 13:643, tests 1-3; inputs as in
// physics-references.md). Hertz (Johnson 1985, sec. 11.4):
//   d_max = (15 m* v^2 / (16 E* sqrt(R*)))^{2/5},  F_max = 4/3 E* sqrt(R*) d_max^{3/2},
//   t_c = (4/5) B(2/5, 1/2) d_max / v = 2.9432 d_max / v  (= 2.868 (m*^2 / (R* E*^2 v))^{1/5}).
// Linear spring-dashpot: t_c = pi / (w0 sqrt(1 - zeta^2)), e exact (e.g. Schwager & Poeschel 2007).
#include <gtest/gtest.h>

#include <cmath>

#include "arkdem/simulator.hpp"
#include "support/impact.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {

double pair_overlap(const DemSystem& s) {
  const auto& x = s.state().x;
  return s.props().radius[0] + s.props().radius[1] - norm(x[0] - x[1]);
}
double wall_overlap(const DemSystem& s) { return s.props().radius[0] - s.state().x[0].z; }
double force0(const DemSystem& s) { return norm(s.forces().force[0]); }

// Sphere of radius r dropped on a rigid plane at normal speed v (no gravity), starting just above contact.
json wall_impact_scene(const json& mat, const json& inter, double r, double v, double dt, double end) {
  return json{{"materials", {mat}}, {"interactions", {inter}},
              {"particles", {particle(0, 0, r * (1 + 1e-6), 0, 0, -v, r, mat["name"])}},
              {"walls", {floor_wall()}}, {"simulator", simulator(dt, end, end)}};
}

// Runs a sphere-wall impact and returns (record, rebound speed).
std::pair<ImpactRecord, double> wall_impact(const json& scene) {
  Simulator sim(make_scene(scene));
  ImpactRecord rec = measure_impact(sim, wall_overlap, force0);
  return {rec, sim.system().state().v[0].z};
}

}  // namespace

TEST(ChungOoi1, ElasticSphereSphereImpact) {
  // Test 1: two equal spheres, R = 0.010 m, v = +-10 m/s, glass and limestone.
  for (const auto& [name, E, nu, rho] : {std::tuple{"glass", 4.8e10, 0.20, 2800.0}, std::tuple{"limestone", 2.0e10, 0.25, 2500.0}}) {
    const double r = 0.01, v = 10.0;
    const Hertz h{E / (2 * (1 - nu * nu)), r / 2, sphere_mass(r, rho) / 2, 2 * v};
    const double dt = h.t_c() / 2000;
    json j{{"materials", {material(name, rho, E, nu)}}, {"interactions", {hertz(name, name, 1.0)}},
           {"particles", {particle(-r * (1 + 1e-6), 0, 0, v, 0, 0, r, name), particle(r * (1 + 1e-6), 0, 0, -v, 0, 0, r, name)}},
           {"simulator", simulator(dt, 2 * h.t_c(), 1.5 * h.t_c())}};
    Simulator sim(make_scene(j));
    const ImpactRecord rec = measure_impact(sim, pair_overlap, force0);
    EXPECT_NEAR(rec.duration(), h.t_c(), 1e-3 * h.t_c()) << name;
    EXPECT_NEAR(rec.max_overlap, h.d_max(), 1e-3 * h.d_max()) << name;
    EXPECT_NEAR(rec.max_force, h.f_max(), 1e-3 * h.f_max()) << name;
    EXPECT_NEAR(sim.system().state().v[1].x, v, 1e-3 * v) << name;  // elastic: speeds exchanged
  }
}

TEST(ChungOoi2, ElasticSphereWallImpact) {
  // Test 2: R = 0.10 m on a rigid plane at 0.2 m/s, aluminium and magnesium alloys.
  for (const auto& [name, E, nu, rho] : {std::tuple{"al_alloy", 7.0e10, 0.30, 2699.0}, std::tuple{"mg_alloy", 4.0e10, 0.35, 1800.0}}) {
    const double r = 0.1, v = 0.2;
    const Hertz h{E / (1 - nu * nu), r, sphere_mass(r, rho), v};
    const double dt = h.t_c() / 2000;
    auto [rec, v_out] = wall_impact(wall_impact_scene(material(name, rho, E, nu), hertz(name, "rigid", 1.0), r, v, dt, 1.5 * h.t_c()));
    EXPECT_NEAR(rec.duration(), h.t_c(), 1e-3 * h.t_c()) << name;
    EXPECT_NEAR(rec.max_overlap, h.d_max(), 1e-3 * h.d_max()) << name;
    EXPECT_NEAR(rec.max_force, h.f_max(), 1e-3 * h.f_max()) << name;
    EXPECT_NEAR(v_out, v, 1e-3 * v) << name;
  }
}

TEST(ChungOoi3, RestitutionOfDampedHertzImpact) {
  // Test 3: R = 2.5 mm at v_n = 3.9 m/s on a rigid plane; requested e reproduced within 1 % (issue: e in [0.2, 1]).
  for (const auto& [name, E, nu, rho] : {std::tuple{"al_oxide", 3.8e11, 0.23, 4000.0}, std::tuple{"cast_iron", 1.0e11, 0.25, 7000.0}}) {
    for (double e : {0.2, 0.4, 0.6, 0.8, 1.0}) {
      const double r = 2.5e-3, v = 3.9;
      const Hertz h{E / (1 - nu * nu), r, sphere_mass(r, rho), v};
      auto [rec, v_out] = wall_impact(wall_impact_scene(material(name, rho, E, nu), hertz(name, "rigid", e), r, v,
                                                        h.t_c() / 1000, 2 * h.t_c()));
      EXPECT_NEAR(v_out / v, e, 0.01 * e) << name << " e = " << e;
    }
  }
}

TEST(ChungOoi3, RestitutionWithTensileCutoff) {
  // With the normal force clipped at 0 the contact ends early; the calibrated coefficient still gives e.
  const double r = 2.5e-3, v = 3.9, E = 3.8e11, nu = 0.23, rho = 4000;
  for (double e : {0.2, 0.5, 0.8}) {
    json inter = hertz("al_oxide", "rigid", e);
    inter["tensile_cutoff"] = true;
    const Hertz h{E / (1 - nu * nu), r, sphere_mass(r, rho), v};
    auto [rec, v_out] = wall_impact(wall_impact_scene(material("al_oxide", rho, E, nu), inter, r, v, h.t_c() / 1000, 2 * h.t_c()));
    EXPECT_NEAR(v_out / v, e, 0.01 * e) << "e = " << e;
  }
}

TEST(ChungOoi3, CalibratedRestitutionIsIndependentOfSpeed) {
  // The Tsuji-type damping makes e a function of the damping coefficient only (dimensional analysis).
  for (double v : {0.01, 0.3, 3.0}) {
    const double r = 1e-3, e = 0.5;
    const Hertz h{1e7 / (1 - 0.09), r, sphere_mass(r, 2500), v};
    auto [rec, v_out] = wall_impact(wall_impact_scene(material("m", 2500, 1e7, 0.3), hertz("m", "rigid", e), r, v,
                                                      h.t_c() / 1000, 2 * h.t_c()));
    EXPECT_NEAR(v_out / v, e, 0.005) << "v = " << v;
  }
}

TEST(ChungOoi3, MusenDampingMissesTheRestitutionOnlyWithCutoff) {
  // The "musen" option keeps MUSEN's ln(e) coefficient. It is exact while the normal force may pull (the default)
  // and misses the requested e once the pull is cut off: the calibrated coefficient is the one that always holds.
  const double r = 1e-3, v = 1.0, e = 0.5;
  const Hertz h{1e7 / (1 - 0.09), r, sphere_mass(r, 2500), v};
  for (bool cut : {false, true}) {
    json inter = hertz("m", "rigid", e);
    inter["damping"] = "musen";
    inter["tensile_cutoff"] = cut;
    auto [rec, v_out] = wall_impact(wall_impact_scene(material("m", 2500, 1e7, 0.3), inter, r, v, h.t_c() / 1000, 2 * h.t_c()));
    if (cut) EXPECT_GT(std::fabs(v_out / v - e), 0.02) << v_out / v;
    else EXPECT_NEAR(v_out / v, e, 0.005);
  }
}

TEST(LinearSpringDashpot, DurationAndRestitution) {
  const double r = 1e-3, rho = 2500, kn = 1e5, v = 0.5;
  const double m = sphere_mass(r, rho), w0 = std::sqrt(kn / m);
  for (double e : {0.3, 0.7, 1.0}) {
    const double l = std::log(e), zeta = -l / std::sqrt(M_PI * M_PI + l * l);
    const double t_c = M_PI / (w0 * std::sqrt(1 - zeta * zeta));
    auto [rec, v_out] = wall_impact(wall_impact_scene(material("m", rho, 1e7, 0.3), linear("m", "rigid", kn, 0, e), r, v,
                                                      t_c / 2000, 2 * t_c));
    EXPECT_NEAR(rec.duration(), t_c, 1e-3 * t_c) << "e = " << e;
    EXPECT_NEAR(v_out / v, e, 1e-3 * e) << "e = " << e;
    if (e == 1.0) EXPECT_NEAR(rec.max_overlap, v / w0, 1e-3 * v / w0);  // undamped amplitude v / w0
  }
}

// Tests 1-3 with two ARKODE methods (the suite's requirement: Verlet and at least two ARKODE methods), same
// closed forms and tolerances as above.
TEST(ChungOoi1to3, ArkodeMethodsMatchTheClosedForms) {
  for (const char* method : {"arkode:RK4", "arkode:SSPRK3"}) {
    {  // test 1, glass
      const double r = 0.01, v = 10.0, E = 4.8e10, nu = 0.20, rho = 2800.0;
      const Hertz h{E / (2 * (1 - nu * nu)), r / 2, sphere_mass(r, rho) / 2, 2 * v};
      json j{{"materials", {material("glass", rho, E, nu)}}, {"interactions", {hertz("glass", "glass", 1.0)}},
             {"particles", {particle(-r * (1 + 1e-6), 0, 0, v, 0, 0, r, "glass"), particle(r * (1 + 1e-6), 0, 0, -v, 0, 0, r, "glass")}},
             {"simulator", simulator(h.t_c() / 2000, 2 * h.t_c(), 1.5 * h.t_c())}};
      j["simulator"]["integrator"] = method;
      Simulator sim(make_scene(j));
      const ImpactRecord rec = measure_impact(sim, pair_overlap, force0);
      EXPECT_NEAR(rec.duration(), h.t_c(), 1e-3 * h.t_c()) << method;
      EXPECT_NEAR(rec.max_overlap, h.d_max(), 1e-3 * h.d_max()) << method;
      EXPECT_NEAR(rec.max_force, h.f_max(), 1e-3 * h.f_max()) << method;
      EXPECT_NEAR(sim.system().state().v[1].x, v, 1e-3 * v) << method;
    }
    {  // test 2, Al alloy on a rigid plane
      const double r = 0.1, v = 0.2, E = 7.0e10, nu = 0.30, rho = 2699.0;
      const Hertz h{E / (1 - nu * nu), r, sphere_mass(r, rho), v};
      json j = wall_impact_scene(material("al", rho, E, nu), hertz("al", "rigid", 1.0), r, v, h.t_c() / 2000, 1.5 * h.t_c());
      j["simulator"]["integrator"] = method;
      auto [rec, v_out] = wall_impact(j);
      EXPECT_NEAR(rec.duration(), h.t_c(), 1e-3 * h.t_c()) << method;
      EXPECT_NEAR(rec.max_force, h.f_max(), 1e-3 * h.f_max()) << method;
      EXPECT_NEAR(v_out, v, 1e-3 * v) << method;
    }
    for (double e : {0.2, 0.5, 0.8}) {  // test 3, Al oxide
      const double r = 2.5e-3, v = 3.9, E = 3.8e11, nu = 0.23, rho = 4000.0;
      const Hertz h{E / (1 - nu * nu), r, sphere_mass(r, rho), v};
      json j = wall_impact_scene(material("ox", rho, E, nu), hertz("ox", "rigid", e), r, v, h.t_c() / 1000, 2 * h.t_c());
      j["simulator"]["integrator"] = method;
      auto [rec, v_out] = wall_impact(j);
      EXPECT_NEAR(v_out / v, e, 0.01 * e) << method << " e = " << e;
    }
  }
}
