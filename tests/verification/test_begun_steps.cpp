// Velocity Verlet begins a promised next step inside the current one (Integrator::promise_next: the opening kick
// and drift run in the force sweep, block by block). Nothing in the trajectory or the energies may change: the same
// IEEE operations per particle and the same chunked sums as separate passes. The suite runs this at 1 and 2 threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>

#include "arkdem/simulator.hpp"
#include "support/h5.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {
// 4096 particles in two radii (four blocks of the force sweep, so blocks are finished early, deferred and reached
// by a cross-block queue), friction and rolling resistance, gravity, a floor, a tilted wall, and a simulation domain
// that some particles leave (the domain's deactivation runs between the begun step's drift and its forces).
Scene begun_scene() {
  json j = frictional_walled_lattices(5, 6, 250);
  j["simulator"]["simulation_domain"] = {{"min", {-1, -1, -1}}, {"max", {22.5e-3, 1, 1}}};
  return make_scene(j);
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

void expect_same(Simulator& a, Simulator& b) {
  const State &sa = a.system().state(), &sb = b.system().state();
  EXPECT_TRUE(same_bits(sa.x, sb.x));
  EXPECT_TRUE(same_bits(sa.v, sb.v));
  ASSERT_FALSE(sa.w.empty());
  EXPECT_TRUE(same_bits(sa.w, sb.w));
  EXPECT_EQ(sa.active, sb.active);
  const Energies ea = a.system().energies(), eb = b.system().energies();
  EXPECT_EQ(ea.dissipated, eb.dissipated);
  EXPECT_EQ(ea.external_work, eb.external_work);
  EXPECT_EQ(ea.removed, eb.removed);
  EXPECT_EQ(ea.elastic, eb.elastic);
  EXPECT_EQ(a.integrator().force_evaluations(), b.integrator().force_evaluations());
}

void run_plain(Simulator& s) {
  while (!s.finished()) ASSERT_FALSE(s.step());
}
}  // namespace

// Every step but the last two promised: each begins the next (in_step), and the end is bitwise the plain run's.
TEST(BegunSteps, PromisedStepsBitwiseThePlainOnes) {
  Simulator plain(begun_scene()), begun(begun_scene());
  run_plain(plain);
  std::size_t begun_count = 0;
  while (!begun.finished()) {
    const bool promise = begun.steps_done() + 2 < begun.total_steps();  // the step after it is a full one
    begun.integrator().promise_next(promise ? begun.step_from(begun.steps_done() + 1) : 0.0);
    ASSERT_FALSE(begun.step());
    EXPECT_EQ(begun.integrator().in_step(), promise);
    begun_count += promise;
  }
  EXPECT_GT(begun_count, 200u);
  const std::vector<std::uint8_t>& active = plain.system().state().active;
  EXPECT_LT(std::count(active.begin(), active.end(), 1), static_cast<long>(active.size()));  // some left the domain
  EXPECT_GT(plain.system().rebuilds(), 1u);
  EXPECT_GE(plain.system().state().size(), 4 * plain.system().block_size());
  expect_same(plain, begun);
}

// The run loop promises only what it does not read: a run saving every 29 steps (a save, the energy check every 64
// steps and the end are read) against the same scene stepped one step at a time, which promises nothing. The saved
// energies are those of the stepped run at the same times, bitwise (a save of a begun step would show the half
// kick in the kinetic energy), and so is the final state.
TEST(BegunSteps, RunLoopSavesBitwiseTheSteppedRun) {
  Scene scene = begun_scene();
  const double dt = Simulator(begun_scene()).step_size();
  scene.simulator.saving_step = 29 * dt;
  Simulator stepped{Scene(scene)}, looped{std::move(scene)};
  std::map<double, Energies> at;
  while (!stepped.finished()) {
    ASSERT_FALSE(stepped.step());
    at[stepped.time()] = stepped.system().energies();
  }
  const std::string path = temp_file("begun_steps.h5");
  std::filesystem::remove(path);
  {
    ResultWriter w(path, looped.system(), "verlet", looped.step_size());
    const RunSummary r = looped.run(&w);
    EXPECT_EQ(r.status, "completed") << r.message;
  }
  EXPECT_FALSE(looped.integrator().in_step());
  expect_same(stepped, looped);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const std::vector<double> t = read_doubles(f, "time"), kin = read_doubles(f, "energy/kinetic_translational"),
                            rot = read_doubles(f, "energy/kinetic_rotational"),
                            diss = read_doubles(f, "energy/dissipated"), ext = read_doubles(f, "energy/external_work");
  H5Fclose(f);
  ASSERT_GE(t.size(), 8u);  // t = 0, seven saves in the run, the end
  for (std::size_t k = 1; k < t.size(); ++k) {
    ASSERT_TRUE(at.count(t[k])) << t[k];
    const Energies& e = at[t[k]];
    EXPECT_EQ(kin[k], e.kinetic_translational) << "save " << k;
    EXPECT_EQ(rot[k], e.kinetic_rotational) << "save " << k;
    EXPECT_EQ(diss[k], e.dissipated) << "save " << k;
    EXPECT_EQ(ext[k], e.external_work) << "save " << k;
  }
}

// settle() undoes the begun opening kick and drift (to rounding); no checkpoint is taken in between, and a step of
// another size than promised is refused.
TEST(BegunSteps, SettleUndoesTheBegunStep) {
  Simulator plain(begun_scene()), begun(begun_scene());
  for (int k = 0; k < 40; ++k) {
    ASSERT_FALSE(plain.step());
    begun.integrator().promise_next(k == 39 ? begun.step_from(begun.steps_done() + 1) : 0.0);
    ASSERT_FALSE(begun.step());
  }
  ASSERT_TRUE(begun.integrator().in_step());
  EXPECT_THROW(begun.integrator().save_state(), std::logic_error);
  const State& p = plain.system().state();
  EXPECT_FALSE(same_bits(p.x, begun.system().state().x));  // it had moved on
  begun.integrator().settle(begun.system());
  EXPECT_FALSE(begun.integrator().in_step());
  const State& b = begun.system().state();
  double dx = 0, dv = 0, vmax = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    dx = std::max(dx, norm(p.x[i] - b.x[i]));
    dv = std::max(dv, norm(p.v[i] - b.v[i]));
    vmax = std::max(vmax, norm(p.v[i]));
  }
  EXPECT_LT(dx, 1e-15);           // positions of order 1e-2 m: a few ulps
  EXPECT_LT(dv, 1e-13 * vmax);
  EXPECT_NO_THROW(begun.integrator().save_state());
  // A promise of one size and a step of another: refused.
  Simulator other(begun_scene());
  other.integrator().promise_next(0.5 * other.step_size());
  ASSERT_FALSE(other.step());
  EXPECT_THROW(other.step(), std::logic_error);
}

// In a promised step the kicks vouch for the finiteness of the new state and the sweep skips its own check: a NaN
// put into a position, a velocity or an angular velocity between two promised steps is still found by the next.
TEST(BegunSteps, NonFiniteValueFoundByAPromisedStep) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int array = 0; array < 3; ++array) {
    Simulator s(begun_scene());
    auto promised_step = [&s] {
      s.integrator().promise_next(s.step_from(s.steps_done() + 1));
      return s.step();
    };
    for (int k = 0; k < 5; ++k) ASSERT_FALSE(promised_step());
    ASSERT_TRUE(s.integrator().in_step());
    State& st = s.system().state();
    const std::size_t i = 2500;  // in the third of four sweep blocks
    ASSERT_TRUE(st.active[i]);
    (array == 0 ? st.x : array == 1 ? st.v : st.w)[i].y = nan;
    const std::optional<Instability> bad = promised_step();
    ASSERT_TRUE(bad) << "array " << array;
    EXPECT_NE(bad->cause.find("non-finite"), std::string::npos) << bad->cause;
    EXPECT_GE(bad->particle, 0);
  }
}
