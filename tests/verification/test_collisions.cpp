// Collision saving (/collisions): records against the closed-form Hertz impact (Chung & Ooi 2011 test 1 inputs;
// Johnson 1985 for d_max, F_max, t_c: tests/support/impact.hpp), a bouncing ball's impact count and speeds
// (ballistic flight between impacts, speed x e per bounce), the window, and chunked streaming.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "arkdem/simulator.hpp"
#include "support/h5.hpp"
#include "support/impact.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {

struct Collisions {
  std::vector<std::int64_t> a, b;
  std::vector<double> t0, t1, f_tot, f_n, f_t, v_n, v_t, point;
  std::size_t size() const { return a.size(); }
};

Collisions read_collisions(const std::string& path) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << path;
  Collisions c;
  c.a = read_int64s(f, "collisions/particle_a");
  c.b = read_int64s(f, "collisions/particle_b");
  c.t0 = read_doubles(f, "collisions/time_start");
  c.t1 = read_doubles(f, "collisions/time_end");
  c.f_tot = read_doubles(f, "collisions/max_total_force");
  c.f_n = read_doubles(f, "collisions/max_normal_force");
  c.f_t = read_doubles(f, "collisions/max_tangential_force");
  c.v_n = read_doubles(f, "collisions/normal_velocity");
  c.v_t = read_doubles(f, "collisions/tangential_velocity");
  c.point = read_doubles(f, "collisions/contact_point");
  EXPECT_EQ(dims_of(f, "collisions/contact_point"), (std::vector<hsize_t>{c.size(), 3}));
  H5Fclose(f);
  return c;
}

Collisions run_and_read(const json& scene, const std::string& name, const std::string& integrator = "verlet",
                        std::size_t chunk = 0) {
  const std::string path = temp_file(name);
  std::filesystem::remove(path);
  json j = scene;
  j["simulator"]["save_collisions"] = true;
  j["simulator"]["integrator"] = integrator;
  Simulator sim(make_scene(j));
  if (chunk) sim.set_collision_chunk(chunk);
  {
    ResultWriter w(path, sim.system(), integrator, sim.step_size());
    const RunSummary r = sim.run(&w);
    EXPECT_EQ(r.status, "completed") << r.message;
    EXPECT_EQ(w.collision_rows(), sim.collisions()->recorded());
  }
  Collisions c = read_collisions(path);
  std::filesystem::remove(path);
  std::filesystem::remove(std::filesystem::path(path).replace_extension(".xdmf"));
  return c;
}

}  // namespace

TEST(Collisions, HertzImpactRecordMatchesClosedForm) {
  // Chung & Ooi test 1 (glass, R = 10 mm, +-10 m/s head on); the contact is detected at steps, so start and end
  // are late by less than one step each: |duration - t_c| < dt (dt = t_c / 2000), plus the closed form's 1e-3.
  const double r = 0.01, v = 10.0, E = 4.8e10, nu = 0.2, rho = 2800.0;
  const Hertz h{E / (2 * (1 - nu * nu)), r / 2, sphere_mass(r, rho) / 2, 2 * v};
  const double dt = h.t_c() / 2000;
  const json j{{"materials", {material("glass", rho, E, nu)}}, {"interactions", {hertz("glass", "glass", 1.0)}},
               {"particles", {particle(-r * (1 + 1e-6), 0, 0, v, 0, 0, r, "glass"),
                              particle(r * (1 + 1e-6), 0, 0, -v, 0, 0, r, "glass")}},
               {"simulator", simulator(dt, 2 * h.t_c(), 1.5 * h.t_c())}};
  for (const char* method : {"verlet", "arkode:RK4"}) {
    const Collisions c = run_and_read(j, std::string("collisions_hertz_") + (method[0] == 'v' ? "v" : "rk") + ".h5", method);
    ASSERT_EQ(c.size(), 1u) << method;
    EXPECT_EQ(c.a[0], 0);
    EXPECT_EQ(c.b[0], 1);
    EXPECT_NEAR(c.t1[0] - c.t0[0], h.t_c(), 1e-3 * h.t_c() + dt) << method;
    EXPECT_NEAR(c.f_n[0], h.f_max(), 1e-3 * h.f_max()) << method;
    EXPECT_NEAR(c.f_tot[0], c.f_n[0], 1e-9 * c.f_n[0]) << method;
    EXPECT_LT(c.f_t[0], 1e-9 * c.f_n[0]) << method;
    // Impact velocity: relative speed 2v at first touch (the contact force has barely acted within one step).
    EXPECT_NEAR(c.v_n[0], 2 * v, 1e-3 * 2 * v) << method;
    EXPECT_LT(c.v_t[0], 1e-9) << method;
    // Contact point: the middle of the overlap, at the origin.
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(c.point[k], 0.0, 1e-3 * r) << method;
  }
}

TEST(Collisions, BouncingBallImpactCountAndSpeeds) {
  // A sphere dropped from rest at height H (centre-to-contact) on a floor under g, restitution e: impact k comes at
  // speed v_k = e^k sqrt(2 g H) (Chung-Ooi 3 calibration, within 1 %), flights between impacts last 2 v_k / g. The
  // end time lies half-way through the 5th flight, so exactly 5 impacts are recorded and closed.
  const double r = 1e-3, g = 9.81, H = 0.05, e = 0.6;
  const double v0 = std::sqrt(2 * g * H);
  double t = std::sqrt(2 * H / g);  // first impact
  std::vector<double> impact_time{t};
  for (int k = 0; k < 4; ++k) impact_time.push_back(impact_time.back() + 2 * v0 * std::pow(e, k + 1) / g);
  const double end = impact_time.back() + v0 * std::pow(e, 5) / g;
  const Hertz hz{1e7 / (1 - 0.09), r, sphere_mass(r, 2500), v0 * std::pow(e, 4)};
  const double dt = hz.t_c() / 200;
  const json j{{"materials", {material("m", 2500, 1e7, 0.3)}}, {"interactions", {hertz("m", "rigid", e)}},
               {"particles", {particle(0, 0, r + H, 0, 0, 0, r, "m")}}, {"walls", {floor_wall()}},
               {"simulator", simulator(dt, end, end, {0, 0, -g})}};
  const Collisions c = run_and_read(j, "collisions_bounce.h5");
  ASSERT_EQ(c.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(c.a[k], 0);
    EXPECT_EQ(c.b[k], -1) << "wall 0 is encoded as -1";
    EXPECT_NEAR(c.v_n[k], v0 * std::pow(e, k), 0.02 * v0 * std::pow(e, k)) << k;
    // Impacts start within the contact durations' accumulated shift (each contact takes < 0.2 ms here).
    EXPECT_NEAR(c.t0[k], impact_time[k], 2e-4 * (k + 1)) << k;
    EXPECT_GT(c.t1[k], c.t0[k]);
    EXPECT_NEAR(c.point[3 * k + 2], 0.0, 1e-9) << "on the floor";
  }
}

TEST(Collisions, WindowAndChunkedStreaming) {
  // A dense random gas in a box: thousands of collisions, written in 256-row chunks (many writes). Every row is a
  // closed or open collision with consistent fields; with a window, only collisions starting inside it are kept.
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}}, {"interactions", {hertz("m", "m", 0.5, 0.3), hertz("m", "rigid", 0.5, 0.3)}},
         {"generators", {{{"type", "lattice"}, {"packing", "sc"}, {"counts", {8, 8, 8}}, {"origin", {1.1e-3, 1.1e-3, 1.1e-3}},
                          {"spacing", 2.05e-3}, {"radius", 1e-3}, {"material", "m"},
                          {"random_velocity", {{"amplitude", 0.3}, {"seed", 3}}}}}},
         {"walls", {floor_wall(), {{"type", "plane"}, {"point", {0, 0, 0.0175}}, {"normal", {0, 0, -1}}, {"material", "rigid"}},
                    {{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {1, 0, 0}}, {"material", "rigid"}},
                    {{"type", "plane"}, {"point", {0.0175, 0, 0}}, {"normal", {-1, 0, 0}}, {"material", "rigid"}},
                    {{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {0, 1, 0}}, {"material", "rigid"}},
                    {{"type", "plane"}, {"point", {0, 0.0175, 0}}, {"normal", {0, -1, 0}}, {"material", "rigid"}}}},
         {"simulator", simulator(2e-6, 2e-3, 0.02)}};
  const Collisions all = run_and_read(j, "collisions_gas.h5", "verlet", 256);
  EXPECT_GT(all.size(), 256u * 8) << "the scene must fill many chunks";
  std::size_t walls = 0, open = 0;
  for (std::size_t k = 0; k < all.size(); ++k) {
    ASSERT_GE(all.a[k], 0);
    ASSERT_LT(all.a[k], 512);
    if (all.b[k] < 0) { ++walls; EXPECT_GE(all.b[k], -6); } else { EXPECT_LT(all.a[k], all.b[k]); }
    if (all.t1[k] < 0) ++open; else EXPECT_GT(all.t1[k], all.t0[k]);
    EXPECT_GE(all.f_tot[k], all.f_n[k] - 1e-12);
    EXPECT_GE(all.t0[k], 0.0);
  }
  EXPECT_GT(walls, 0u);
  EXPECT_GT(open, 0u) << "contacts closed at the end are written open (time_end = -1)";
  // Window [5 ms, 10 ms]: exactly the collisions of the full run that start inside it.
  json jw = j;
  jw["simulator"]["collisions_window"] = {0.005, 0.010};
  const Collisions win = run_and_read(jw, "collisions_gas_window.h5", "verlet", 256);
  std::size_t inside = 0;
  for (double t0 : all.t0) inside += t0 >= 0.005 && t0 <= 0.010;
  EXPECT_EQ(win.size(), inside);
  for (double t0 : win.t0) { EXPECT_GE(t0, 0.005); EXPECT_LE(t0, 0.010); }
}
