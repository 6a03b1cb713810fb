// The cell-grid candidate list equals the O(N^2) brute-force list; the Verlet list misses no contact between rebuilds.
#include <gtest/gtest.h>

#include <omp.h>

#include <array>
#include <functional>
#include <random>

#include "arkdem/neighbor/cell_grid.hpp"
#include "arkdem/simulator.hpp"
#include "support/scenes.hpp"

using namespace arkdem;

namespace {
void random_set(std::size_t n, double rmin, double rmax, double box, unsigned seed, std::vector<Vec3>& x,
                std::vector<double>& r, std::vector<std::uint8_t>& active) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  x.resize(n); r.resize(n); active.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = {box * u(rng), box * u(rng), box * u(rng)};
    r[i] = rmin * std::pow(rmax / rmin, u(rng));  // log-uniform: many small, a few large
    active[i] = u(rng) < 0.95;
  }
}
// A jittered 7^3 grid of 3 mm (from x0 along x), radii 0.4-1.2 mm: no overlap at the start; velocities (drift, 0, 0)
// plus up to `spread` m/s on each axis. The Verlet-list tests' polydisperse gas.
nlohmann::json gas_particles(double x0, double drift, double spread) {
  using namespace arkdem::test;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  json particles = json::array();
  for (int k = 0; k < 343; ++k) {
    const double r = 4e-4 * std::pow(3.0, u(rng));
    const double gx = 3e-3 * (k % 7), gy = 3e-3 * (k / 7 % 7), gz = 3e-3 * (k / 49);
    particles.push_back(particle(x0 + gx + 2e-4 * u(rng), gy + 2e-4 * u(rng), gz + 2e-4 * u(rng),
                                 drift + spread * (2 * u(rng) - 1), spread * (2 * u(rng) - 1),
                                 spread * (2 * u(rng) - 1), r, "m"));
  }
  return particles;
}
}  // namespace

TEST(Neighbor, CellGridEqualsBruteForcePolydisperse) {
  for (unsigned seed : {1u, 2u, 3u}) {
    std::vector<Vec3> x; std::vector<double> r; std::vector<std::uint8_t> a;
    random_set(3000, 1e-4, 1e-3, 0.02, seed, x, r, a);  // radius ratio 10
    PairList slow;
    build_pairs_brute_force(x, r, a, 5e-5, slow);
    ASSERT_GT(slow.size(), 1000u);
    // both searches of the rows: through the cell-ordered copy of the positions (eight candidates at a time on an
    // AVX-512 processor; cell ranges of up to ~20 candidates here) and, with compact_memory, the plain one
    for (bool compact : {false, true}) {
      CellGridWork work;
      work.compact_memory = compact;
      PairList fast;
      build_pairs_cell_grid(x, r, a, 5e-5, fast, {}, &work);
      EXPECT_EQ(fast.first, slow.first) << "compact_memory " << compact;
      EXPECT_EQ(fast.second, slow.second) << "compact_memory " << compact;
      EXPECT_EQ(work.placed.empty(), compact || !compact_vectorised());
    }
  }
}

TEST(Neighbor, SparseCloudAndTwoParticles) {
  // A far-away particle must not blow up the grid, and pairs across it are still found.
  std::vector<Vec3> x{{0, 0, 0}, {1.9e-3, 0, 0}, {1e3, 1e3, 1e3}, {1e3 + 1e-3, 1e3, 1e3}};
  std::vector<double> r{1e-3, 1e-3, 1e-3, 1e-3};
  std::vector<std::uint8_t> a{1, 1, 1, 1};
  PairList fast, slow;
  build_pairs_cell_grid(x, r, a, 1e-4, fast);
  build_pairs_brute_force(x, r, a, 1e-4, slow);
  EXPECT_EQ(fast.first, slow.first);
  EXPECT_EQ(fast.second, slow.second);
  EXPECT_EQ(fast.size(), 2u);
}

TEST(Neighbor, WallCandidatesAndHistoryTransfer) {
  std::vector<Vec3> x{{0, 0, 0.5e-3}, {0, 0, 5e-3}};
  std::vector<double> r{1e-3, 1e-3};
  std::vector<std::uint8_t> a{1, 1};
  std::vector<PlaneWall> walls{{{0, 0, 0}, {0, 0, 1}, kRigidMaterial}};
  PairList w;
  build_wall_pairs(x, r, a, walls, 1e-4, w);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w.first[0], 0u);
  // History follows the pair (0, 2) when the list changes around it.
  PairList old_list{{0, 0, 1}, {1, 2, 2}}, new_list{{0, 1, 3}, {2, 2, 4}};
  std::vector<Vec3> old_h{{1, 0, 0}, {2, 0, 0}, {3, 0, 0}}, new_h;
  transfer_history(old_list, old_h, new_list, new_h);
  EXPECT_EQ(new_h[0].x, 2);
  EXPECT_EQ(new_h[1].x, 3);
  EXPECT_EQ(new_h[2].x, 0);
}

TEST(Neighbor, WallCandidatesAreTheReferenceLoop) {
  // The masked, chunked build against the plain double loop (every active particle nearer a wall than r + skin, in
  // particle-then-wall order): random polydisperse particles (5 % inactive) in a box bounded by six planes and cut
  // by two oblique ones, several chunks of 1024 (the parallel passes), and particles placed exactly at r + skin
  // from the floor (not candidates: the test is strict).
  std::vector<Vec3> x; std::vector<double> r; std::vector<std::uint8_t> a;
  random_set(5000, 1e-4, 1e-3, 0.01, 23, x, r, a);
  const double skin = 5e-5;
  for (std::size_t i = 0; i < 200; ++i) x[i].z = r[i] + skin;  // on the floor's boundary (counted below)
  std::vector<PlaneWall> walls{{{0, 0, 0}, {0, 0, 1}, kRigidMaterial},     {{0, 0, 0.01}, {0, 0, -1}, kRigidMaterial},
                               {{0, 0, 0}, {1, 0, 0}, kRigidMaterial},     {{0.01, 0, 0}, {-1, 0, 0}, kRigidMaterial},
                               {{0, 0, 0}, {0, 1, 0}, kRigidMaterial},     {{0, 0.01, 0}, {0, -1, 0}, kRigidMaterial},
                               {{0.005, 0.005, 0.005}, {0.6, 0.8, 0}, kRigidMaterial},
                               {{0.002, 0.003, 0.004}, {0, 0.6, -0.8}, kRigidMaterial}};
  std::size_t on_boundary = 0;
  for (std::size_t i = 0; i < 200; ++i) on_boundary += dot(x[i] - walls[0].point, walls[0].normal) == r[i] + skin;
  ASSERT_GT(on_boundary, 100u);  // most of them land exactly on it
  const int before = omp_get_max_threads();
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    PairList fast, slow;
    build_wall_pairs(x, r, a, walls, skin, fast);
    build_wall_pairs_reference(x, r, a, walls, skin, slow);
    EXPECT_GT(slow.size(), 500u);
    EXPECT_EQ(fast.first, slow.first);
    EXPECT_EQ(fast.second, slow.second);
  }
  omp_set_num_threads(before);
}

TEST(Neighbor, PeriodicCellGridEqualsBruteForce) {
  for (auto axes : {std::array<bool, 3>{true, true, false}, std::array<bool, 3>{true, true, true},
                    std::array<bool, 3>{false, false, true}}) {
    std::vector<Vec3> x; std::vector<double> r; std::vector<std::uint8_t> a;
    random_set(2000, 1e-4, 1e-3, 0.01, 11, x, r, a);  // radius ratio 10; box 1 cm, 3-5 cells per axis
    PeriodicBox box;
    box.lo = {0, 0, 0};
    box.length = {0.01, 0.01, 0.01};
    for (int k = 0; k < 3; ++k) box.periodic[k] = axes[k];
    PairList slow;
    build_pairs_brute_force(x, r, a, 5e-5, slow, box);
    PairList open_list;
    build_pairs_brute_force(x, r, a, 5e-5, open_list);
    EXPECT_GT(slow.size(), open_list.size());  // pairs across the boundary exist and are found
    for (bool compact : {false, true}) {  // both searches of the rows (above)
      CellGridWork work;
      work.compact_memory = compact;
      PairList fast;
      build_pairs_cell_grid(x, r, a, 5e-5, fast, box, &work);
      EXPECT_EQ(fast.first, slow.first) << "compact_memory " << compact;
      EXPECT_EQ(fast.second, slow.second) << "compact_memory " << compact;
    }
  }
}

TEST(Neighbor, PeriodicSmallBoxFewCells) {
  // 2 and 1 cells along periodic axes: each neighbouring cell is visited once (no duplicate pairs).
  std::vector<Vec3> x{{0.1e-3, 1e-3, 1e-3}, {4.9e-3, 1e-3, 1e-3}, {2.5e-3, 1e-3, 1e-3}};
  std::vector<double> r{1e-3, 1e-3, 1e-3};
  std::vector<std::uint8_t> a{1, 1, 1};
  PeriodicBox box;
  box.lo = {0, 0, 0};
  box.length = {5e-3, 2.5e-3, 20e-3};
  box.periodic[0] = box.periodic[1] = true;
  PairList fast, slow;
  build_pairs_cell_grid(x, r, a, 1e-4, fast, box);
  build_pairs_brute_force(x, r, a, 1e-4, slow, box);
  EXPECT_EQ(fast.first, slow.first);
  EXPECT_EQ(fast.second, slow.second);
  ASSERT_GE(fast.size(), 1u);
  EXPECT_EQ(fast.first[0], 0u);  // 0 and 1 touch through the x boundary (0.2 mm apart)
  EXPECT_EQ(fast.second[0], 1u);
}

TEST(Neighbor, ParallelBuildIndependentOfThreads) {
  std::vector<Vec3> x; std::vector<double> r; std::vector<std::uint8_t> a;
  random_set(20000, 1e-4, 5e-4, 0.03, 5, x, r, a);
  PairList one, two;
  const int before = omp_get_max_threads();
  omp_set_num_threads(1);
  build_pairs_cell_grid(x, r, a, 5e-5, one);
  omp_set_num_threads(2);
  build_pairs_cell_grid(x, r, a, 5e-5, two);
  omp_set_num_threads(before);
  EXPECT_EQ(one.first, two.first);
  EXPECT_EQ(one.second, two.second);
}


// Runs a scene step by step and checks after every step that the force sweep found every contact: pairs against
// the brute-force count of overlapping pairs, walls against the particles whose centre is closer to a plane than
// the radius. Returns the steps with a pair contact and with a wall contact, and the rebuilds.
struct ContactRun { std::size_t steps = 0, pair_steps = 0, wall_steps = 0, rebuilds = 0; };
ContactRun run_checking_contacts(const nlohmann::json& scene, const std::string& tag,
                                 const std::function<void(const DemSystem&)>& each_step = {}) {
  using namespace arkdem::test;
  Simulator sim(make_scene(scene));
  ContactRun r;
  while (!sim.finished()) {
    const auto bad = sim.step();
    EXPECT_FALSE(bad) << tag << ": " << bad->message();
    if (bad) break;
    if (each_step) each_step(sim.system());
    const State& s = sim.system().state();
    const auto& rad = sim.system().props().radius;
    std::size_t pairs = 0, on_walls = 0;
    for (std::size_t a = 0; a < s.size(); ++a) {
      for (std::size_t b = a + 1; b < s.size(); ++b)
        pairs += norm2(s.x[a] - s.x[b]) < (rad[a] + rad[b]) * (rad[a] + rad[b]);
      for (const PlaneWall& w : sim.system().scene().walls) on_walls += dot(s.x[a] - w.point, w.normal) < rad[a];
    }
    const ForceOutput& f = sim.system().forces();
    EXPECT_EQ(f.touching_pairs, pairs) << tag << ", step " << r.steps;
    EXPECT_EQ(f.touching - f.touching_pairs, on_walls) << tag << ", step " << r.steps;
    if (f.touching_pairs != pairs || f.touching - f.touching_pairs != on_walls) break;
    r.pair_steps += pairs > 0;
    r.wall_steps += on_walls > 0;
    ++r.steps;
  }
  r.rebuilds = sim.system().rebuilds();
  return r;
}
// The gas of the tests below: `walls` adds a plane across its drift 5 mm beyond it and one below it.
nlohmann::json gas_scene(double x0, double drift, double spread, bool walls) {
  using namespace arkdem::test;
  json j{{"materials", {material("m", 2500, 1e8, 0.3)}},
         {"interactions", {hertz("m", "m", 0.9), hertz("m", "rigid", 0.9)}},
         {"particles", gas_particles(x0, drift, spread)}, {"simulator", simulator(2e-6, 1e-3, 4e-3)}};
  if (walls) j["walls"] = {{{"type", "plane"}, {"point", {0.025, 0, 0}}, {"normal", {-1, 0, 0}}}, floor_wall(-2e-3)};
  return j;
}

// Between rebuilds the Verlet list must hold every pair that touches: after every step of a fast polydisperse gas,
// the contacts the force sweep found equal the brute-force count of overlapping pairs. Run near the origin and
// 100 m away from it, where the single-precision positions kept at a build round by ~1e-5 m and the displacement
// test's allowance for that rounding decides the rebuilds.
TEST(Neighbor, VerletListMissesNoContactBetweenRebuilds) {
  for (const double offset : {0.0, 100.0}) {
    const ContactRun r = run_checking_contacts(gas_scene(offset, 0.0, 1.0, false), "offset " + std::to_string(offset));
    EXPECT_GT(r.pair_steps, r.steps / 2) << "the gas must collide";
    EXPECT_GT(r.rebuilds, 5u);
  }
}

// The rebuild test measures the displacements from the particles' common drift (DemSystem::drift_centre), so a gas
// that moves as a whole needs no more rebuilds than the same gas at rest, and still misses no contact: the gas of
// the test above, drifting at 4 m/s (its own speeds are up to 1.7 m/s), against the same gas without the drift; and
// drifting at 2.5 m/s (+-0.05, so that the pairs' bound seldom rebuilds and the walls' must; slower, so that the
// impacts' overlaps stay small) onto walls, where the walls' bound (max|e| <= max|e - u| + |u|) must keep every wall
// contact.
TEST(Neighbor, DriftingGasMissesNoContactAndRebuildsAsAtRest) {
  const ContactRun rest = run_checking_contacts(gas_scene(0.0, 0.0, 1.0, false), "at rest");
  const ContactRun drifting = run_checking_contacts(gas_scene(0.0, 4.0, 1.0, false), "drifting");
  const ContactRun walls = run_checking_contacts(gas_scene(0.0, 2.5, 0.05, true), "onto walls");
  // the same relative motion (up to rounding): the same rebuilds, within a few where a test falls near its limit
  EXPECT_GT(rest.rebuilds, 5u);
  EXPECT_LE(drifting.rebuilds, rest.rebuilds + 3) << "drifting " << drifting.rebuilds << ", at rest " << rest.rebuilds;
  EXPECT_GE(drifting.rebuilds + 3, rest.rebuilds);
  EXPECT_GT(walls.wall_steps, walls.steps / 4) << "the gas must reach the wall";
  EXPECT_GT(walls.rebuilds, rest.rebuilds) << "the walls' bound must rebuild as the gas drifts";
}

// Where parts move in opposite directions the centred measure can exceed the plain one: a heavy sphere at +1 m/s
// carries the mass-weighted centre with it, and 20 light spheres passing it at -1 m/s are then 2 V t from the
// centre after t though only V t from their build positions. The rebuild test then asks the plain test as well
// (DemSystem::update_neighbors_with), so the lists last as long as with it: a rebuild every half skin of travel,
// V T / (s / 2) = 2 mm / 0.05 mm = 40 in 2000 steps (80 from the centred test alone). Nothing touches. Where the
// plain test keeps the lists the centre is 0 until the next build (the kicks then measure the plain test, with no
// pass over the positions at every step): the second half of each interval, about half the steps.
TEST(Neighbor, CounterFlowRebuildsNoMoreThanThePlainTest) {
  using namespace arkdem::test;
  json particles = json::array();
  particles.push_back(particle(0, 0, 0, 1.0, 0, 0, 5e-3, "m"));
  for (int k = 0; k < 20; ++k) particles.push_back(particle(0.03, 0.01 + 2e-3 * k, 0, -1.0, 0, 0, 2e-4, "m"));
  json j{{"materials", {material("m", 2500, 1e8, 0.3)}}, {"interactions", {hertz("m", "m", 0.9)}},
         {"particles", particles}, {"neighbor", {{"skin", 1e-4}}}, {"simulator", simulator(1e-6, 1e-3, 2e-3)}};
  std::size_t plain_steps = 0, last_rebuilds = 0;
  const ContactRun r = run_checking_contacts(j, "counter-flow", [&](const DemSystem& sys) {
    if (sys.rebuilds() == last_rebuilds && norm2(sys.drift_centre()) == 0) ++plain_steps;
    last_rebuilds = sys.rebuilds();
  });
  EXPECT_EQ(r.pair_steps, 0u);
  EXPECT_GT(plain_steps, r.steps / 3);
  EXPECT_LT(plain_steps, 2 * r.steps / 3);
  EXPECT_GE(r.rebuilds, 39u);
  EXPECT_LE(r.rebuilds, 42u);
}
