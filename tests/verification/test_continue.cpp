// Checkpoint and continue: a run to T/2 continued to T equals the uninterrupted run to T bitwise (every saved time
// point, the energy account, the collision records and the final checkpoint), for velocity Verlet and for a
// fixed-step ARKODE method, on a frictional periodic gas with walls and on a shattering bonded agglomerate.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include "arkdem/scene_json.hpp"
#include "arkdem/simulator.hpp"
#include "support/h5.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {

void run_to(const json& j, double end, const std::string& path) {
  std::filesystem::remove(path);
  Scene scene = make_scene(j);
  scene.simulator.end_time = end;
  Simulator sim(std::move(scene));
  ResultWriter w(path, sim.system(), sim.system().scene().simulator.integrator.name, sim.step_size());
  const RunSummary r = sim.run(&w);
  ASSERT_EQ(r.status, "completed") << r.message;
}

void continue_to(const std::string& path, double end) {
  const StoredRun stored = read_stored_run(path);
  ASSERT_TRUE(stored.has_checkpoint);
  Scene scene = parse_scene(stored.scene_json, path, stored.integrator);
  scene.simulator.end_time = end;
  Simulator sim(std::move(scene), stored.checkpoint);
  ResultWriter w(ResultWriter::Continue{}, path, sim.system(), end);
  const RunSummary r = sim.run(&w);
  ASSERT_EQ(r.status, "completed") << r.message;
}

// Rows of a [T, ...] dataset by saved time.
std::map<double, std::vector<double>> rows_by_time(hid_t f, const char* name, const std::vector<double>& t) {
  const std::vector<double> all = read_doubles(f, name);
  std::map<double, std::vector<double>> m;
  const std::size_t per = t.empty() ? 0 : all.size() / t.size();
  for (std::size_t k = 0; k < t.size(); ++k) m[t[k]].assign(all.begin() + k * per, all.begin() + (k + 1) * per);
  return m;
}

using Row = std::tuple<std::int64_t, std::int64_t, double, double, double, double, double, double, double>;
std::vector<Row> collision_rows(hid_t f) {
  const auto a = read_int64s(f, "collisions/particle_a"), b = read_int64s(f, "collisions/particle_b");
  const auto t0 = read_doubles(f, "collisions/time_start"), t1 = read_doubles(f, "collisions/time_end");
  const auto ft = read_doubles(f, "collisions/max_total_force"), fn = read_doubles(f, "collisions/max_normal_force");
  const auto fs = read_doubles(f, "collisions/max_tangential_force"), vn = read_doubles(f, "collisions/normal_velocity");
  const auto vt = read_doubles(f, "collisions/tangential_velocity");
  std::vector<Row> rows;
  for (std::size_t k = 0; k < a.size(); ++k) rows.emplace_back(a[k], b[k], t0[k], t1[k], ft[k], fn[k], fs[k], vn[k], vt[k]);
  std::sort(rows.begin(), rows.end());
  return rows;
}

// Half (at a whole number of steps) + continue == whole, bitwise.
void expect_continue_equals_whole(const json& j, double end, const std::string& tag) {
  const Scene probe = make_scene(j);
  const double dt = probe.simulator.simulation_step;
  const double half = static_cast<double>(static_cast<long long>(0.5 * end / dt)) * dt;
  const std::string whole_path = temp_file("continue_whole_" + tag + ".h5"), part_path = temp_file("continue_part_" + tag + ".h5");
  run_to(j, end, whole_path);
  run_to(j, half, part_path);
  continue_to(part_path, end);
  const hid_t fw = H5Fopen(whole_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t fp = H5Fopen(part_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(fw, 0);
  ASSERT_GE(fp, 0);
  const std::vector<double> tw = read_doubles(fw, "time"), tp = read_doubles(fp, "time");
  std::vector<const char*> series = {"particles/position", "particles/velocity", "particles/angular_velocity",
                                     "energy/kinetic_translational", "energy/kinetic_rotational", "energy/elastic",
                                     "energy/dissipated", "energy/external_work", "energy/elastic_bond",
                                     "energy/released_by_breakage"};
  if (H5Lexists(fw, "bonds", H5P_DEFAULT) > 0) { series.push_back("bonds/force"); series.push_back("bonds/moment"); }
  for (const char* name : series) {
    const auto w = rows_by_time(fw, name, tw), p = rows_by_time(fp, name, tp);
    for (const auto& [t, row] : w) {
      ASSERT_TRUE(p.count(t)) << tag << ": the continued file lacks t = " << t;
      EXPECT_TRUE(p.at(t) == row) << tag << ": " << name << " differs at t = " << t;
    }
  }
  EXPECT_EQ(tp.size(), tw.size() + (std::find(tw.begin(), tw.end(), half) == tw.end() ? 1 : 0)) << tag;
  for (const char* name : {"checkpoint/x", "checkpoint/v", "checkpoint/w", "checkpoint/pair_history",
                           "checkpoint/wall_history", "checkpoint/bond_state", "checkpoint/force"})
    EXPECT_TRUE(read_doubles(fw, name) == read_doubles(fp, name)) << tag << ": " << name;
  if (H5Lexists(fw, "collisions", H5P_DEFAULT) > 0) {
    const auto cw = collision_rows(fw), cp = collision_rows(fp);
    EXPECT_GT(cw.size(), 10u) << tag;
    EXPECT_TRUE(cw == cp) << tag << ": collision records differ (" << cw.size() << " vs " << cp.size() << ")";
  }
  H5Fclose(fw);
  H5Fclose(fp);
  for (const auto& p : {whole_path, part_path}) {
    std::filesystem::remove(p);
    std::filesystem::remove(std::filesystem::path(p).replace_extension(".xdmf"));
  }
}

json periodic_gas(const std::string& integrator) {
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 0.5, 0.4, 0.02), hertz("m", "rigid", 0.5, 0.4)}},
         {"generators", {{{"type", "lattice"}, {"packing", "sc"}, {"counts", {8, 8, 6}}, {"origin", {1.1e-3, 1.1e-3, 1.1e-3}},
                          {"spacing", 2.1e-3}, {"radius", 1e-3}, {"material", "m"},
                          {"random_velocity", {{"amplitude", 0.3}, {"seed", 5}}}}}},
         {"walls", {floor_wall()}},
         {"simulator", simulator(2e-6, 1e-3, 0.01, {0, 0, -9.81})}};
  j["simulator"]["simulation_domain"] = {{"min", {0, 0, -1}}, {"max", {0.0168, 0.0168, 1}}, {"periodic", {true, true, false}}};
  j["simulator"]["save_collisions"] = true;
  j["simulator"]["integrator"] = integrator;
  return j;
}

json agglomerate(const std::string& integrator) {
  std::ifstream in(std::string(ARKDEM_SOURCE_DIR) + "/scenes/agglomerate_impact.json");
  std::stringstream ss;
  ss << in.rdbuf();
  json j = json::parse(ss.str());
  j["simulator"]["integrator"] = integrator;
  return j;
}

}  // namespace

TEST(Continue, PeriodicFrictionalGasVerlet) { expect_continue_equals_whole(periodic_gas("verlet"), 0.01, "gas_verlet"); }
TEST(Continue, PeriodicFrictionalGasRk4) { expect_continue_equals_whole(periodic_gas("arkode:RK4"), 0.004, "gas_rk4"); }
// Particles re-ordered by cell at every rebuild: the checkpoint keeps the memory order.
TEST(Continue, PeriodicFrictionalGasVerletReordering) {
  json j = periodic_gas("verlet");
  j["neighbor"] = {{"reorder_every", 1}};
  expect_continue_equals_whole(j, 0.01, "gas_verlet_reorder");
}
TEST(Continue, ShatteringAgglomerateRk4Reordering) {
  json j = agglomerate("arkode:RK4");
  j["neighbor"]["reorder_every"] = 1;
  expect_continue_equals_whole(j, 0.004, "agg_rk4_reorder");
}
TEST(Continue, ShatteringAgglomerateVerlet) { expect_continue_equals_whole(agglomerate("verlet"), 0.006, "agg_verlet"); }
TEST(Continue, ShatteringAgglomerateRk4) { expect_continue_equals_whole(agglomerate("arkode:RK4"), 0.004, "agg_rk4"); }

TEST(Continue, RefusesAnEarlierEndTimeAndAnotherIntegrator) {
  const std::string path = temp_file("continue_refuse.h5");
  json j = periodic_gas("verlet");
  run_to(j, 2e-4, path);
  const StoredRun s = read_stored_run(path);
  Scene scene = parse_scene(s.scene_json, path, s.integrator);
  scene.simulator.end_time = 1e-4;  // before the checkpoint
  EXPECT_THROW(Simulator(std::move(scene), s.checkpoint), std::runtime_error);
  Scene other = parse_scene(s.scene_json, path, "arkode:RK4");
  other.simulator.end_time = 1e-3;
  EXPECT_THROW(Simulator(std::move(other), s.checkpoint), std::runtime_error);  // another integrator
  std::filesystem::remove(path);
  std::filesystem::remove(std::filesystem::path(path).replace_extension(".xdmf"));
}
