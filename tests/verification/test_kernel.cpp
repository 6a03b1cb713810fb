// The vectorised contact kernel (2, 4 or 8 contacts per pack, include/arkdem/simd.hpp) against the reference loop (one
// contact at a time through the same law): every lane computes what the scalar code computes and the results are
// added in the same contact order, so the two sweeps must agree bitwise, evaluation after evaluation, on every
// output a run uses (forces, torques, their dissipative parts, histories, their rates, contact forces, totals).
#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <string>

#include "arkdem/simulator.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// A polydisperse gas of `n` particles (two lattices of different radii), randomly moving, under gravity on a floor.
json gas(const json& interactions, const std::string& integrator, bool periodic) {
  json gen1{{"type", "lattice"}, {"packing", "fcc"}, {"counts", {6, 6, 6}}, {"spacing", 1.99e-3},
            {"origin", {1.1e-3, 1.1e-3, 1.1e-3}}, {"radius", 1e-3}, {"material", "m"},
            {"random_velocity", {{"amplitude", 0.4}, {"seed", 5}}}};
  json gen2 = gen1;
  gen2["radius"] = 0.7e-3;
  gen2["origin"] = {1.1e-3, 1.1e-3, 20e-3};  // above the first lattice (6 fcc cells of 2.81 mm)
  gen2["random_velocity"]["seed"] = 6;
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", interactions},
         {"generators", {gen1, gen2}},
         // a floor tilted about both horizontal axes: its distances have three non-zero terms, so that a sum of them
         // in another order would differ
         {"walls", {{{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {0.02, 0.03, 1}}},
                    {{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {1, 0, 0.2}}}}},
         {"simulator", simulator(0, 1e-3, 1e-3, {0, 0, -9.81})}};
  j["simulator"]["simulation_step"] = {{"fraction_of_recommended", 0.2}};
  j["simulator"]["end_time"] = 200 * 0.2 * 8.6543e-5 * 0.7;  // about 200 steps
  j["simulator"]["integrator"] = integrator;
  if (periodic) {
    j["simulator"]["simulation_domain"] = {{"min", {0, 0, -1e-3}}, {"max", {17e-3, 17e-3, 0.1}},
                                           {"periodic", {true, true, false}}};
    j["walls"] = json::array({floor_wall()});
  }
  return j;
}

// Runs the scene twice, vector kernel and reference loop, comparing the last evaluation's outputs after every step.
void expect_kernel_agrees(const json& scene, int lanes) {
  Simulator fast(make_scene(scene)), ref(make_scene(scene));
  ref.system().use_reference_kernel(true);
  fast.system().limit_kernel_lanes(lanes);
  ASSERT_TRUE(fast.system().uses_vector_kernel());
  ASSERT_EQ(fast.system().kernel_lanes(), lanes);
  ASSERT_EQ(ref.system().kernel_lanes(), 1);
  std::size_t steps = 0, most = 0, most_walls = 0;
  while (!fast.finished()) {
    const auto bad_fast = fast.step(), bad_ref = ref.step();
    ASSERT_FALSE(bad_fast) << bad_fast->message();
    ASSERT_FALSE(bad_ref) << bad_ref->message();
    const ForceOutput& a = fast.system().forces();
    const ForceOutput& b = ref.system().forces();
    ASSERT_TRUE(same_bits(a.force, b.force)) << "step " << steps;
    ASSERT_TRUE(same_bits(a.torque, b.torque)) << "step " << steps;
    ASSERT_TRUE(same_bits(a.damping_force, b.damping_force)) << "step " << steps;
    ASSERT_TRUE(same_bits(a.damping_torque, b.damping_torque)) << "step " << steps;
    ASSERT_TRUE(same_bits(fast.system().pair_history(), ref.system().pair_history())) << "step " << steps;
    ASSERT_TRUE(same_bits(a.pair_rate, b.pair_rate)) << "step " << steps;
    ASSERT_TRUE(same_bits(a.pair_fn, b.pair_fn)) << "step " << steps;
    ASSERT_TRUE(same_bits(a.pair_ft, b.pair_ft)) << "step " << steps;
    ASSERT_EQ(a.elastic, b.elastic);
    ASSERT_EQ(a.slip, b.slip);
    ASSERT_EQ(a.power, b.power);
    ASSERT_EQ(a.max_overlap_ratio, b.max_overlap_ratio);
    ASSERT_EQ(a.max_overlap_particle, b.max_overlap_particle);
    ASSERT_EQ(a.touching, b.touching);
    ASSERT_EQ(a.shortened, b.shortened);
    most = std::max(most, a.touching_pairs);
    most_walls = std::max(most_walls, a.touching - a.touching_pairs);
    ASSERT_TRUE(same_bits(fast.system().wall_history(), ref.system().wall_history())) << "step " << steps;
    ASSERT_TRUE(same_bits(a.wall_rate, b.wall_rate)) << "step " << steps;
    ASSERT_TRUE(same_bits(a.wall_fn, b.wall_fn)) << "step " << steps;
    ASSERT_TRUE(same_bits(a.wall_touch, b.wall_touch)) << "step " << steps;
    ++steps;
  }
  EXPECT_GT(steps, 100u);
  EXPECT_GT(most, 200u);  // many packs, short last packs included
  EXPECT_GT(most_walls, 8u);  // the scene has wall contacts, so their outputs above were compared too
  EXPECT_TRUE(same_bits(fast.system().state().x, ref.system().state().x));
  EXPECT_TRUE(same_bits(fast.system().state().v, ref.system().state().v));
  EXPECT_EQ(fast.system().energies().dissipated, ref.system().energies().dissipated);
}

// Every width this machine runs: the build's own, and the 4-lane AVX2 and 8-lane AVX-512 code a portable build
// dispatches to where the processor has them.
void expect_kernels_agree(const json& scene) {
  Simulator probe(make_scene(scene));
  std::set<int> widths;
  for (int limit : {2, 4, 8}) {
    probe.system().limit_kernel_lanes(limit);
    widths.insert(probe.system().kernel_lanes());
  }
  probe.system().limit_kernel_lanes(0);
  EXPECT_EQ(probe.system().kernel_lanes(), *widths.rbegin());  // without a limit: the widest
  for (int lanes : widths) {
    SCOPED_TRACE("lanes " + std::to_string(lanes));
    expect_kernel_agrees(scene, lanes);
  }
}

}  // namespace

TEST(VectorKernel, HertzMindlinFrictionRollingWallsIsTheReferenceBitwise) {
  expect_kernels_agree(gas({hertz("m", "m", 0.5, 0.5, 0.05), hertz("m", "rigid", 0.5, 0.5, 0.05)}, "verlet", false));
}

TEST(VectorKernel, FrictionlessHertzIsTheReferenceBitwise) {  // no rotation: x and v only
  expect_kernels_agree(gas({hertz("m", "m", 0.3), hertz("m", "rigid", 0.3)}, "verlet", false));
}

TEST(VectorKernel, LinearWithCutoffPeriodicIsTheReferenceBitwise) {
  json pp = linear("m", "m", 2e3, 1e3, 0.4, 0.3);
  pp["tensile_cutoff"] = true;
  expect_kernels_agree(gas({pp, linear("m", "rigid", 2e3, 1e3, 0.4, 0.3)}, "verlet", true));
}

TEST(VectorKernel, RungeKuttaStagesAreTheReferenceBitwise) {  // h = 0 evaluations, history rates, dissipation rate
  expect_kernels_agree(gas({hertz("m", "m", 0.5, 0.5, 0.05), hertz("m", "rigid", 0.5, 0.5, 0.05)}, "arkode:RK4", false));
}

TEST(VectorKernel, TwoMaterialsUseTheReferenceLoop) {
  json j = gas({hertz("m", "m", 0.5, 0.5), hertz("m", "rigid", 0.5, 0.5)}, "verlet", false);
  j["materials"].push_back(material("q", 2000, 2e7, 0.25));
  j["interactions"].push_back(hertz("q", "q", 0.5, 0.5));
  j["interactions"].push_back(hertz("m", "q", 0.5, 0.5));
  j["interactions"].push_back(hertz("q", "rigid", 0.5, 0.5));
  j["generators"][1]["material"] = "q";
  Simulator s(make_scene(j));
  EXPECT_FALSE(s.system().uses_vector_kernel());
}

// Velocity Verlet updates the committed tangential histories in place (DemSystem::compute_forces' history_in_place:
// the compaction zeroes only the histories of candidates that touched at the last evaluation and touch no more,
// and after a rebuild every candidate whose carried-over history is not +0 counts as one that touched). That must
// be bitwise the evaluation into a second buffer that the commit swaps in: two systems of the frictional gas, the
// particles moved through each other at their initial velocities and back (contacts close and open, the lists are
// rebuilt, the walls are reached and left), one evaluated in place, the other not, compared after every commit.
TEST(VectorKernel, HistoriesUpdatedInPlaceAreTheSwappedOnesBitwise) {
  const json scene = gas({hertz("m", "m", 0.5, 0.5, 0.05), hertz("m", "rigid", 0.5, 0.5, 0.05)}, "verlet", false);
  DemSystem in_place(make_scene(scene)), swapped(make_scene(scene));
  const auto no_pass = [](std::size_t, std::size_t, const DemSystem::BlockForces&) { return DemSystem::BlockPassResult{}; };
  const double h = 1e-5;
  std::size_t opened = 0, wall_opened = 0;
  for (int step = 0; step < 300; ++step) {
    for (DemSystem* s : {&in_place, &swapped}) {
      State& st = s->state();
      const double dir = step < 150 ? 1.0 : -1.0;  // and back: the contacts made open again
      for (std::size_t i = 0; i < st.size(); ++i) st.x[i] += (dir * h) * st.v[i];
      s->update_neighbors();
    }
    const std::vector<std::uint8_t> touch_before = in_place.forces().pair_touch;
    const std::vector<std::uint8_t> wall_touch_before = in_place.forces().wall_touch;
    in_place.compute_forces(h, no_pass, true, true);
    swapped.compute_forces(h, no_pass, true, false);
    in_place.commit_history();
    swapped.commit_history();
    ASSERT_EQ(in_place.rebuilds(), swapped.rebuilds());
    const ForceOutput& a = in_place.forces();
    const ForceOutput& b = swapped.forces();
    ASSERT_TRUE(same_bits(a.force, b.force)) << "step " << step;
    ASSERT_TRUE(same_bits(a.torque, b.torque)) << "step " << step;
    ASSERT_TRUE(same_bits(a.pair_touch, b.pair_touch)) << "step " << step;
    ASSERT_TRUE(same_bits(in_place.pair_history(), swapped.pair_history())) << "step " << step;
    ASSERT_TRUE(same_bits(in_place.wall_history(), swapped.wall_history())) << "step " << step;
    if (touch_before.size() == a.pair_touch.size())
      for (std::size_t p = 0; p < a.pair_touch.size(); ++p) opened += touch_before[p] && !a.pair_touch[p];
    if (wall_touch_before.size() == a.wall_touch.size())
      for (std::size_t q = 0; q < a.wall_touch.size(); ++q) wall_opened += wall_touch_before[q] && !a.wall_touch[q];
  }
  EXPECT_GT(in_place.rebuilds(), 3u);  // histories carried over by rebuilds, flagged from their bits
  EXPECT_GT(opened, 100u);             // contacts that opened: their histories zeroed in place
  EXPECT_GT(wall_opened, 5u);
}
