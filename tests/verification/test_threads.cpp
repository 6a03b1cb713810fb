// 1 and 2 threads give bitwise identical trajectories: the force sweep runs over fixed particle blocks and every
// particle's sum is formed in the same order for any thread count (docs/architecture.md), so the thread count never
// changes the floating-point order.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "arkdem/simulator.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {
Scene frictional_walled_scene(long reorder_every) {
  // 2 x 2048 particles (several blocks of the force sweep, so the parallel sweep and its cross-block queue run;
  // tests/support/scenes.hpp), about 300 steps
  json j = frictional_walled_lattices(3, 4, 300);
  j["neighbor"] = {{"reorder_every", reorder_every}};
  return make_scene(j);
}

// split: the threads' starting block ranges (DemSystem::set_thread_blocks), empty for the balanced ones; begun:
// every step but the last two promised (velocity Verlet begins the next step inside each, and its damping forces
// stay in the sweeping thread's buffer where that thread finishes the block: DemSystem::compute_forces)
State run_with(int threads, long reorder_every = 0, bool release_lists = false, std::vector<std::size_t> split = {},
               bool begun = false, double* dissipated = nullptr) {
  omp_set_num_threads(threads);
  Simulator s(frictional_walled_scene(reorder_every));
  if (release_lists) s.system().release_lists_from(0);
  s.system().set_thread_blocks(split);
  std::size_t most = 0;
  while (!s.finished()) {
    if (begun) s.integrator().promise_next(s.steps_done() + 2 < s.total_steps() ? s.step_from(s.steps_done() + 1) : 0.0);
    EXPECT_FALSE(s.step());
    most = std::max(most, s.system().forces().touching);
  }
  EXPECT_GT(most, 10000u);
  EXPECT_GE(s.system().state().size(), 2 * s.system().block_size());  // two blocks: the parallel sweep and its cross-block queue run
  EXPECT_GT(s.system().rebuilds(), 1u);
  if (reorder_every) EXPECT_GT(s.system().reorders(), 1u);
  if (dissipated) *dissipated = s.system().dissipated();
  return s.system().state();
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}
}  // namespace

// The same with the particles re-ordered by cell at every rebuild (the re-ordering is part of the trajectory).
TEST(Threads, OneAndTwoThreadsBitwiseIdenticalReordering) {
  const int before = omp_get_max_threads();
  const State one = run_with(1, 1), two = run_with(2, 1);
  omp_set_num_threads(before);
  EXPECT_TRUE(same_bits(one.x, two.x));
  EXPECT_TRUE(same_bits(one.v, two.v));
  EXPECT_TRUE(same_bits(one.w, two.w));
}

TEST(Threads, OneAndTwoThreadsBitwiseIdentical) {
  const int before = omp_get_max_threads();
  const State one = run_with(1), two = run_with(2);
  omp_set_num_threads(before);
  EXPECT_TRUE(same_bits(one.x, two.x));
  EXPECT_TRUE(same_bits(one.v, two.v));
  ASSERT_FALSE(one.w.empty());
  EXPECT_TRUE(same_bits(one.w, two.w));
}

// From 65 536 particles on the sweep's blocks are 16 384 particles (sweep_block_size): a 70 304-particle frictional
// lattice against a wall, with and without the energy balance (the two packed layouts of sums and queued pushes,
// push_stride), is bitwise the same at 1 and 2 threads.
TEST(Threads, LargeBlocksOneAndTwoThreadsBitwiseIdentical) {
  const int before = omp_get_max_threads();
  json j = frictional_walled_lattices(5, 6, 30);
  j["generators"] = {j["generators"][0]};
  j["generators"][0]["counts"] = {26, 26, 26};
  for (const bool balance : {true, false}) {
    j["simulator"]["energy_balance"] = balance;
    auto run = [&j](int threads) {
      omp_set_num_threads(threads);
      Simulator s(make_scene(j));
      EXPECT_EQ(s.system().state().size(), 70304u);
      EXPECT_EQ(s.system().block_size(), 16384u);
      std::size_t most = 0;
      while (!s.finished()) {
        EXPECT_FALSE(s.step());
        most = std::max(most, s.system().forces().touching);
      }
      EXPECT_GT(most, 100000u);
      return s.system().state();
    };
    const State one = run(1), two = run(2);
    EXPECT_TRUE(same_bits(one.x, two.x)) << balance;
    EXPECT_TRUE(same_bits(one.v, two.v)) << balance;
    EXPECT_TRUE(same_bits(one.w, two.w)) << balance;
  }
  omp_set_num_threads(before);
}

// A large system releases its old neighbour list and the sweep's position records at every rebuild (peak memory,
// DemSystem::release_lists_from): the trajectory is bitwise the one that keeps them, at 1 and 2 threads.
TEST(Threads, ReleasingTheListsAtRebuildsChangesNothing) {
  const int before = omp_get_max_threads();
  const State kept = run_with(2), released = run_with(2, 0, true), released1 = run_with(1, 0, true);
  omp_set_num_threads(before);
  EXPECT_TRUE(same_bits(kept.x, released.x) && same_bits(kept.x, released1.x));
  EXPECT_TRUE(same_bits(kept.v, released.v) && same_bits(kept.v, released1.v));
  EXPECT_TRUE(same_bits(kept.w, released.w) && same_bits(kept.w, released1.w));
}

// The sweep's blocks go to whichever thread is free: a thread whose range is empty takes blocks from the end of the
// other's, and a block is finished (its queued pushes, the closing and next opening kick) by whoever finds it ready,
// possibly before a block of the other thread that it does not depend on. Every way gives the one-thread trajectory:
// all blocks started by thread 1 (thread 0 takes from the end of its range), all by thread 0, and four threads on
// (usually) two cores, one block each.
TEST(Threads, BlocksTakenFromAnotherThreadChangeNothing) {
  const int before = omp_get_max_threads();
  const State one = run_with(1);
  omp_set_num_threads(2);
  const std::size_t nb = Simulator(frictional_walled_scene(0)).system().state().size() / 1024;
  ASSERT_EQ(nb, 4u);  // (2 x 2048 particles in blocks of 1024)
  const State to_second = run_with(2, 0, false, {0, 0, nb}), to_first = run_with(2, 0, false, {0, nb, nb});
  const State four = run_with(4, 0, false, {0, 1, 2, 3, 4});
  omp_set_num_threads(before);
  for (const State* s : {&to_second, &to_first, &four}) {
    EXPECT_TRUE(same_bits(one.x, s->x));
    EXPECT_TRUE(same_bits(one.v, s->v));
    EXPECT_TRUE(same_bits(one.w, s->w));
  }
}

// The same with begun steps: a block finished by the thread that swept it, right after its sweep, keeps its damping
// forces in that thread's buffer, the others have them in the force arrays; where the blocks go does not change
// the trajectory, which is also the plain one-thread run's, nor the dissipated energy (the damping forces' work,
// which the kicks sum: the velocities alone do not show a damping force gone missing).
TEST(Threads, BegunStepsBitwiseIdenticalWhereverBlocksAreFinished) {
  const int before = omp_get_max_threads();
  const std::size_t nb = 4;  // (2 x 2048 particles in blocks of 1024: BlocksTakenFromAnotherThreadChangeNothing)
  const std::vector<std::pair<int, std::vector<std::size_t>>> ways = {
      {1, {}}, {2, {}}, {2, {0, 0, nb}}, {2, {0, nb, nb}}, {4, {0, 1, 2, 3, 4}}};
  double e_one = 0;
  const State one = run_with(1, 0, false, {}, false, &e_one);
  for (const auto& [threads, split] : ways) {
    double e = 0;
    const State s = run_with(threads, 0, false, split, true, &e);
    EXPECT_TRUE(same_bits(one.x, s.x)) << threads;
    EXPECT_TRUE(same_bits(one.v, s.v)) << threads;
    EXPECT_TRUE(same_bits(one.w, s.w)) << threads;
    EXPECT_EQ(e_one, e) << threads;
    EXPECT_GT(e, 0.0);
  }
  omp_set_num_threads(before);
}

// What a block pass is handed (DemSystem::BlockForces) is bitwise the forces a plain evaluation leaves in forces(),
// damping ones included, whether the sweep keeps them (keep_damping) or not, on 1 and 2 threads and with the
// blocks started by one thread only (the other takes blocks from the back, which may then wait for their sources
// and be finished from the arrays).
TEST(Threads, BlockPassSeesTheForcesOfAPlainEvaluation) {
  const int before = omp_get_max_threads();
  const std::vector<std::pair<int, std::vector<std::size_t>>> ways = {{1, {}}, {2, {}}, {2, {0, 0, 4}}, {2, {0, 4, 4}}};
  for (const auto& [threads, split] : ways) {
    omp_set_num_threads(threads);
    Simulator s(frictional_walled_scene(0));
    for (int k = 0; k < 150; ++k) ASSERT_FALSE(s.step());
    DemSystem& sys = s.system();
    sys.set_thread_blocks(split);
    const double h = s.step_size();
    sys.compute_forces(h);
    const ForceOutput plain = sys.forces();
    ASSERT_GT(plain.touching, 1000u);
    for (bool keep : {true, false}) {
      const std::size_t n = sys.state().size();
      std::vector<Vec3> f(n), t(n), fd(n), td(n);
      std::vector<int> passes(n, 0);
      sys.compute_forces(h, [&](std::size_t k0, std::size_t k1, const DemSystem::BlockForces& b) {
        for (std::size_t k = k0; k < k1; ++k) {
          f[k] = b.force[k - k0]; t[k] = b.torque[k - k0];
          fd[k] = b.damping_force[k - k0]; td[k] = b.damping_torque[k - k0];
          ++passes[k];
        }
        return DemSystem::BlockPassResult{};
      }, keep);
      const std::string where = std::to_string(threads) + " thread(s), keep " + std::to_string(keep);
      EXPECT_EQ(std::count(passes.begin(), passes.end(), 1), static_cast<long>(n)) << where;
      EXPECT_TRUE(same_bits(f, plain.force)) << where;
      EXPECT_TRUE(same_bits(t, plain.torque)) << where;
      EXPECT_TRUE(same_bits(fd, plain.damping_force)) << where;
      EXPECT_TRUE(same_bits(td, plain.damping_torque)) << where;
      EXPECT_TRUE(same_bits(sys.forces().force, plain.force)) << where;  // kept either way
      EXPECT_TRUE(same_bits(sys.forces().torque, plain.torque)) << where;
    }
  }
  omp_set_num_threads(before);
}
