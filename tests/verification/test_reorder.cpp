// Particles re-ordered in memory by cell at neighbour rebuilds (neighbor/reorder.hpp, DemSystem::reorder_every):
// the order itself, the lists after a re-ordering against brute force, and the physics unchanged: a run that
// re-orders at every rebuild follows the run that never does (particle by particle in the user's numbering, pair
// histories with their orientation, bonds, collision records, ARKODE), and result files stay in the user's order.
// (Bitwise 1 vs 2 threads and bitwise continue with re-ordering: test_threads.cpp, test_continue.cpp.)
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <tuple>

#include "arkdem/neighbor/reorder.hpp"
#include "arkdem/simulator.hpp"
#include "support/h5.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {

// A frictional, rolling-resistant polydisperse gas (radius ratio 3) under gravity on a floor, the user's order
// random in space; optionally periodic in x and y (else two side walls).
json gas(std::size_t n, bool periodic, long reorder_every, unsigned seed = 7) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double side = 0.03, height = 0.03;
  json particles = json::array();
  // a jittered grid of 2.2 mm cells filled in a shuffled order, radii 0.35-1.05 mm: no overlap at the start
  const int per = static_cast<int>(side / 2.2e-3);
  std::vector<int> cells(static_cast<std::size_t>(per * per * static_cast<int>(height / 2.2e-3)));
  for (std::size_t k = 0; k < cells.size(); ++k) cells[k] = static_cast<int>(k);
  std::shuffle(cells.begin(), cells.end(), rng);
  for (std::size_t k = 0; k < n && k < cells.size(); ++k) {
    const int c = cells[k];
    const double r = 3.5e-4 * std::pow(3.0, u(rng));
    particles.push_back(particle(2.2e-3 * (c % per + 0.5) + 1e-4 * (u(rng) - 0.5),
                                 2.2e-3 * (c / per % per + 0.5) + 1e-4 * (u(rng) - 0.5),
                                 2.2e-3 * (c / (per * per) + 0.5) + 1e-4 * (u(rng) - 0.5),
                                 2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1, r, "m"));
  }
  json walls = {floor_wall()};
  if (!periodic) {
    walls.push_back({{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {1, 0, 0}}});
    walls.push_back({{"type", "plane"}, {"point", {side, 0, 0}}, {"normal", {-1, 0, 0}}});
  }
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 0.5, 0.5, 0.05), hertz("m", "rigid", 0.5, 0.5, 0.05)}},
         {"particles", particles},
         {"walls", walls},
         {"neighbor", {{"reorder_every", reorder_every}}},
         {"simulator", simulator(5e-6, 1e-3, 3e-3, {0, 0, -9.81})}};
  if (periodic)
    j["simulator"]["simulation_domain"] = {{"min", {0, 0, -1}}, {"max", {side, side, 1}}, {"periodic", {true, true, false}}};
  return j;
}

// A per-particle array in the scene's numbering.
std::vector<Vec3> in_user_order(const DemSystem& s, const std::vector<Vec3>& a) {
  const std::vector<std::uint32_t> pos = s.memory_positions();
  std::vector<Vec3> out(a.size());
  for (std::size_t u = 0; u < a.size(); ++u) out[u] = a[pos[u]];
  return out;
}

// Committed pair histories by the users' numbers (lower, higher), oriented as the lower number's partner's slip
// relative to it: the same quantity whatever the memory order.
std::map<std::pair<std::size_t, std::size_t>, Vec3> histories_by_user(const DemSystem& s) {
  std::map<std::pair<std::size_t, std::size_t>, Vec3> m;
  const PairList& pl = s.pairs();
  for (std::size_t p = 0; p < pl.size(); ++p) {
    const Vec3 h = s.pair_history()[p];
    if (norm2(h) == 0) continue;
    const std::size_t a = s.user_id(pl.first[p]), b = s.user_id(pl.second[p]);
    m[{std::min(a, b), std::max(a, b)}] = a < b ? h : -h;
  }
  return m;
}

double max_abs_diff(const Vec3& a, const Vec3& b) {
  return std::max({std::fabs(a.x - b.x), std::fabs(a.y - b.y), std::fabs(a.z - b.z)});
}

// Runs both scenes step by step and compares them in the users' numbering after every step.
void expect_same_run(const json& never, const json& every, const std::string& tag, std::size_t min_histories) {
  Simulator a(make_scene(never)), b(make_scene(every));
  ASSERT_EQ(a.system().reorder_every(), 0);
  const std::size_t n = a.system().state().size();
  double dx = 0, dv = 0, dw = 0, dh = 0, hmax = 0;
  std::size_t steps = 0, compared_histories = 0;
  while (!a.finished()) {
    ASSERT_FALSE(a.step()) << tag;
    ASSERT_FALSE(b.step()) << tag;
    ++steps;
    const DemSystem &sa = a.system(), &sb = b.system();
    const std::vector<Vec3> xb = in_user_order(sb, sb.state().x), vb = in_user_order(sb, sb.state().v),
                            wb = in_user_order(sb, sb.state().w);
    const std::vector<std::uint32_t> pos = sb.memory_positions();
    for (std::size_t u = 0; u < n; ++u) {
      ASSERT_EQ(sa.state().active[u], sb.state().active[pos[u]]) << tag << ": particle " << u << " at step " << steps;
      dx = std::max(dx, max_abs_diff(sa.state().x[u], xb[u]));
      dv = std::max(dv, max_abs_diff(sa.state().v[u], vb[u]));
      dw = std::max(dw, max_abs_diff(sa.state().w[u], wb[u]));
    }
    if (steps % 10 == 0) {
      const auto ha = histories_by_user(sa), hb = histories_by_user(sb);
      EXPECT_EQ(ha.size(), hb.size()) << tag << ": contacts with history at step " << steps;
      for (const auto& [key, h] : ha) {
        const auto it = hb.find(key);
        ASSERT_TRUE(it != hb.end()) << tag << ": pair " << key.first << "-" << key.second << " at step " << steps;
        dh = std::max(dh, max_abs_diff(h, it->second));
        hmax = std::max(hmax, std::sqrt(norm2(h)));
        ++compared_histories;
      }
    }
  }
  // The two runs differ only in the order of additions (rounding): differences stay near round-off. A history
  // carried with the wrong orientation, or a particle's property left behind, differs by its own size.
  EXPECT_GT(b.system().reorders(), 2u) << tag << ": the run must re-order several times";
  EXPECT_GT(compared_histories, min_histories) << tag;
  EXPECT_LT(dx, 1e-12) << tag;  // m (particles ~1 mm)
  EXPECT_LT(dv, 1e-9) << tag;   // m/s (velocities ~0.5 m/s)
  EXPECT_LT(dw, 1e-6) << tag;   // rad/s (~1e2-1e3 rad/s)
  EXPECT_LT(dh, 1e-6 * hmax) << tag;
  const Energies ea = a.system().energies(), eb = b.system().energies();
  EXPECT_NEAR(ea.dissipated, eb.dissipated, 1e-9 * ea.dissipated) << tag;
  EXPECT_NEAR(ea.kinetic_translational, eb.kinetic_translational, 1e-9 * ea.kinetic_translational) << tag;
  EXPECT_NEAR(ea.external_work, eb.external_work, 1e-9 * std::fabs(ea.external_work) + 1e-18) << tag;
  EXPECT_NEAR(ea.removed, eb.removed, 1e-9 * ea.removed + 1e-18) << tag;
}

}  // namespace

TEST(Reorder, CellOrderIsAPermutationByCell) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const std::size_t n = 5000;
  std::vector<Vec3> x(n);
  std::vector<std::uint8_t> active(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = {0.01 * u(rng), 0.03 * u(rng), 0.02 * u(rng)};  // y longest, then z, then x
    active[i] = u(rng) < 0.9;
  }
  const double cell = 1e-3;
  std::vector<std::uint32_t> order;
  cell_order(x, active, cell, order);
  ASSERT_EQ(order.size(), n);
  std::vector<std::uint8_t> seen(n, 0);
  for (std::uint32_t i : order) { ASSERT_LT(i, n); ASSERT_FALSE(seen[i]); seen[i] = 1; }
  // Expected: cells (y, z, x) counted from the lowest active coordinate, lexicographic, ties by index; the
  // inactive particles after them in index order.
  Vec3 lo{1, 1, 1};
  for (std::size_t i = 0; i < n; ++i)
    if (active[i]) for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], x[i][k]);
  auto key = [&](std::uint32_t i) {
    auto c = [&](int k) { return static_cast<long>(std::floor((x[i][k] - lo[k]) / cell)); };
    return std::make_tuple(active[i] ? 0 : 1, active[i] ? c(1) : 0, active[i] ? c(2) : 0, active[i] ? c(0) : 0, i);
  };
  for (std::size_t k = 1; k < n; ++k) EXPECT_LT(key(order[k - 1]), key(order[k])) << "at " << k;
  // A cubic lattice numbered x fastest (as the lattice generator numbers it), one particle per cell: equal extents
  // keep z slowest, so its order is kept.
  std::vector<Vec3> lattice;
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 6; ++i) lattice.push_back({i + 0.5, j + 0.5, k + 0.5});  // unit cells: exact arithmetic
  cell_order(lattice, std::vector<std::uint8_t>(lattice.size(), 1), 1.0, order);
  for (std::size_t k = 0; k < lattice.size(); ++k) EXPECT_EQ(order[k], k);
}

TEST(Reorder, ListsEqualBruteForceAfterReordering) {
  for (const bool periodic : {false, true}) {
    Simulator sim(make_scene(gas(1500, periodic, 1)));
    const DemSystem& s = sim.system();
    ASSERT_TRUE(s.reordered()) << "the user's order is random in space: the first build must move particles";
    // every memory position holds the scene particle its user number names
    const Scene scene = make_scene(gas(1500, periodic, 1));
    const std::vector<std::uint32_t> pos = s.memory_positions();
    for (std::size_t u = 0; u < scene.particles.size(); ++u) {
      ASSERT_EQ(s.user_id(pos[u]), u);
      EXPECT_EQ(max_abs_diff(s.state().x[pos[u]], scene.particles[u].position), 0.0) << u;
      EXPECT_EQ(s.props().radius[pos[u]], scene.particles[u].radius) << u;
    }
    std::size_t checked = 0, last = 0, pairs = 0;
    while (true) {  // the list of every build (the first one before any step)
      if (s.rebuilds() != last) {
        last = s.rebuilds();
        PairList slow;
        build_pairs_brute_force(s.state().x, s.props().radius, s.state().active, s.skin(), slow, s.box());
        EXPECT_EQ(s.pairs().first, slow.first) << "periodic " << periodic << ", build " << last;
        EXPECT_EQ(s.pairs().second, slow.second) << "periodic " << periodic << ", build " << last;
        pairs += slow.size();
        ++checked;
      }
      if (sim.finished()) break;
      ASSERT_FALSE(sim.step());
    }
    EXPECT_GT(checked, 5u);
    EXPECT_GT(pairs, 1000u);
    EXPECT_GT(s.reorders(), 1u);
  }
}

TEST(Reorder, SameTrajectoryInTheUsersOrderVerlet) {
  expect_same_run(gas(1500, false, 0), gas(1500, false, 1), "walled", 1000);
  expect_same_run(gas(1500, true, 0), gas(1500, true, 1), "periodic", 1000);
}

// Applied loads, fixed particles and particles leaving the domain (inactive ones go last in memory) follow too.
TEST(Reorder, LoadsFixedParticlesAndTheDomainFollow) {
  json never = gas(1500, false, 0), every = gas(1500, false, 1);
  for (json* j : {&never, &every}) {
    json& ps = (*j)["particles"];
    for (std::size_t k = 0; k < 100; ++k) ps[k]["force"] = {0, 0, 2e-5 * (k % 2 ? 1.0 : -1.0)};  // N, ~ its weight
    for (std::size_t k = 100; k < 150; ++k) { ps[k]["fixed"] = true; ps[k].erase("velocity"); }
    (*j)["simulator"]["simulation_domain"] = {{"min", {-1, -1, -1}}, {"max", {1, 1, 0.0285}}};
  }
  Simulator probe(make_scene(every));
  std::size_t left = 0;
  while (!probe.finished()) { ASSERT_FALSE(probe.step()); }
  for (auto a : probe.system().state().active) left += !a;
  EXPECT_GT(left, 20u) << "particles must leave the domain";
  EXPECT_GT(probe.system().energies().removed, 0.0);
  expect_same_run(never, every, "loads", 1000);
}

TEST(Reorder, SameTrajectoryInTheUsersOrderRk4) {
  json never = gas(1200, true, 0), every = gas(1200, true, 1);
  for (json* j : {&never, &every}) {
    (*j)["simulator"]["integrator"] = "arkode:RK4";
    (*j)["simulator"]["end_time"] = 1.5e-3;
  }
  expect_same_run(never, every, "rk4", 300);
}

TEST(Reorder, BondsFollowTheirParticles) {
  std::ifstream in(std::string(ARKDEM_SOURCE_DIR) + "/scenes/agglomerate_impact.json");
  std::stringstream ss;
  ss << in.rdbuf();
  json never = json::parse(ss.str()), every = never;
  never["neighbor"]["reorder_every"] = 0;
  every["neighbor"]["reorder_every"] = 1;
  for (json* j : {&never, &every}) (*j)["simulator"]["end_time"] = 0.004;
  Simulator a(make_scene(never)), b(make_scene(every));
  ASSERT_TRUE(b.system().reordered());
  ASSERT_TRUE(b.system().has_bonds());
  while (!a.finished()) { ASSERT_FALSE(a.step()); ASSERT_FALSE(b.step()); }
  const DemSystem &sa = a.system(), &sb = b.system();
  std::size_t broken = 0;
  double fmax = 0, df = 0, dx = 0;
  for (std::size_t k = 0; k < sa.bond_params().size(); ++k) {
    EXPECT_EQ(sa.bond_status()[k], sb.bond_status()[k]) << "bond " << k;
    broken += sa.bond_status()[k] == DemSystem::BondStatus::Broken;
    fmax = std::max(fmax, std::sqrt(norm2(sa.forces().bond_force[k])));
    df = std::max(df, max_abs_diff(sa.forces().bond_force[k], sb.forces().bond_force[k]));
    // the ends in memory name the scene's particles
    EXPECT_EQ(sb.user_id(sb.bond_ends()[k].i), sa.bond_ends()[k].i);
    EXPECT_EQ(sb.user_id(sb.bond_ends()[k].j), sa.bond_ends()[k].j);
  }
  const std::vector<Vec3> xb = in_user_order(sb, sb.state().x);
  for (std::size_t u = 0; u < sa.state().size(); ++u) dx = std::max(dx, max_abs_diff(sa.state().x[u], xb[u]));
  EXPECT_GT(broken, 10u) << "the agglomerate must shatter";
  EXPECT_LT(df, 1e-6 * fmax);
  EXPECT_LT(dx, 1e-12);
}

TEST(Reorder, ResultFileAndCollisionsInTheUsersOrder) {
  json never = gas(1500, true, 0), every = gas(1500, true, 1);
  for (json* j : {&never, &every}) (*j)["simulator"]["save_collisions"] = true;
  const Scene scene = make_scene(every);
  std::vector<std::tuple<std::int64_t, std::int64_t, double>> records[2];
  std::vector<double> final_x[2];
  int k = 0;
  for (const json* j : {&never, &every}) {
    const std::string path = temp_file("reorder_" + std::to_string(k) + ".h5");
    std::filesystem::remove(path);
    Simulator sim(make_scene(*j));
    {
      ResultWriter w(path, sim.system(), "verlet", sim.step_size());
      ASSERT_EQ(sim.run(&w).status, "completed");
    }
    const DemSystem& s = sim.system();
    EXPECT_EQ(s.reordered(), k == 1);
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const std::vector<double> x = read_doubles(f, "particles/position"), r = read_doubles(f, "particles/radius");
    const std::vector<double> w = read_doubles(f, "particles/angular_velocity");
    const std::size_t n = scene.particles.size(), last = x.size() / (3 * n) - 1;
    ASSERT_EQ(r.size(), n);
    const std::vector<Vec3> xs = in_user_order(s, s.state().x), ws = in_user_order(s, s.state().w);
    for (std::size_t u = 0; u < n; ++u) {
      EXPECT_EQ(r[u], scene.particles[u].radius) << u;
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(x[3 * u + c], scene.particles[u].position[c]) << "initial position of " << u;
        EXPECT_EQ(x[(last * n + u) * 3 + c], xs[u][c]) << "final position of " << u;
        EXPECT_EQ(w[(last * n + u) * 3 + c], ws[u][c]) << "final angular velocity of " << u;
      }
    }
    final_x[k].assign(x.begin() + static_cast<long>(last * n * 3), x.end());
    const auto a = read_int64s(f, "collisions/particle_a"), b = read_int64s(f, "collisions/particle_b");
    const auto t0 = read_doubles(f, "collisions/time_start");
    for (std::size_t q = 0; q < a.size(); ++q) records[k].emplace_back(a[q], b[q], t0[q]);
    std::sort(records[k].begin(), records[k].end());
    H5Fclose(f);
    std::filesystem::remove(path);
    std::filesystem::remove(std::filesystem::path(path).replace_extension(".xdmf"));
    ++k;
  }
  EXPECT_GT(records[0].size(), 500u);
  EXPECT_TRUE(records[0] == records[1]) << records[0].size() << " vs " << records[1].size() << " collisions";
  double dx = 0;
  for (std::size_t q = 0; q < final_x[0].size(); ++q) dx = std::max(dx, std::fabs(final_x[0][q] - final_x[1][q]));
  EXPECT_LT(dx, 1e-12);
}

// An instability names the particle by the scene's number, whatever its memory position.
TEST(Reorder, InstabilityReportNamesTheScenesParticle) {
  Simulator sim(make_scene(gas(1500, false, 1)));
  ASSERT_TRUE(sim.system().reordered());
  const std::size_t u = 777, k = sim.system().memory_positions()[u];
  ASSERT_NE(k, u) << "pick a particle that moved in memory";
  sim.system().state().v[k].y = std::numeric_limits<double>::quiet_NaN();
  const auto bad = sim.step();
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->particle, static_cast<std::int64_t>(u)) << bad->message();
}
