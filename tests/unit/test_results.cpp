// The HDF5 result file: attributes, shapes, save times from the step count, run status.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <unistd.h>

#include <chrono>
#include <filesystem>

#include "arkdem/simulator.hpp"
#include "support/h5.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {
// Runs the simulator into a fresh result file at `path`.
RunSummary run_into(Simulator& sim, const std::string& path) {
  std::filesystem::remove(path);
  ResultWriter w(path, sim.system(), "verlet", sim.step_size());
  return sim.run(&w);
}

Scene two_particles(double dt, double save, double end) {
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 0.5, 0.3)}},
         {"particles", {particle(0, 0, 0, 0.1, 0, 0, 1e-3, "m"), particle(3e-3, 0, 0, -0.1, 0, 0, 1e-3, "m"),
                        particle(0, 5e-3, 0, 0, 0, 0, 1e-3, "m")}},
         {"simulator", simulator(dt, save, end)}};
  return make_scene(j);
}
}  // namespace

TEST(Results, LayoutAndSaveTimes) {
  const auto path = temp_file("arkdem_test_results.h5");
  Simulator sim(two_particles(1e-6, 1e-4, 1e-2));
  const RunSummary r = run_into(sim, path);
  EXPECT_EQ(r.status, "completed");
  EXPECT_EQ(r.steps, 10000u);
  ASSERT_TRUE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(read_string_attr(f, "format"), "arkdem-result");
  EXPECT_EQ(read_string_attr(f, "integrator"), "verlet");
  EXPECT_FALSE(read_string_attr(f, "scene_json").empty());
  // t = 0, every multiple of the saving step, the end time: 101 points, exact multiples of the step.
  const std::vector<double> t = read_doubles(f, "time");
  ASSERT_EQ(t.size(), 101u);
  for (std::size_t k = 0; k < t.size(); ++k) EXPECT_NEAR(t[k], k * 1e-4, 1e-15) << k;
  EXPECT_EQ(dims_of(f, "particles/position"), (std::vector<hsize_t>{101, 3, 3}));
  EXPECT_EQ(dims_of(f, "particles/angular_velocity"), (std::vector<hsize_t>{101, 3, 3}));
  EXPECT_EQ(dims_of(f, "particles/active"), (std::vector<hsize_t>{101, 3}));
  EXPECT_EQ(dims_of(f, "particles/radius"), (std::vector<hsize_t>{3}));
  for (const char* e : {"energy/kinetic_translational", "energy/kinetic_rotational", "energy/elastic",
                        "energy/dissipated", "energy/external_work"})
    EXPECT_EQ(dims_of(f, e), (std::vector<hsize_t>{101})) << e;
  EXPECT_EQ(read_string(f, "run/status"), "completed");
  EXPECT_GT(read_doubles(f, "run/wall_time")[0], 0.0);
  // The stored positions are those of the state at the end.
  const std::vector<double> x = read_doubles(f, "particles/position");
  EXPECT_EQ(x[100 * 9 + 3], sim.system().state().x[1].x);
  H5Fclose(f);
  std::filesystem::remove(path);
}

TEST(Results, SavingStepNotAMultipleOfTheStep) {
  // Saves fall on the first step at or after each multiple of the saving step, and always at the end time.
  const auto path = temp_file("arkdem_test_results2.h5");
  Simulator sim(two_particles(3e-6, 1e-4, 1.05e-3));
  run_into(sim, path);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const std::vector<double> t = read_doubles(f, "time");
  ASSERT_EQ(t.size(), 12u);  // 0, 1e-4 ... 1e-3, 1.05e-3
  for (std::size_t k = 1; k + 1 < t.size(); ++k) {
    EXPECT_GE(t[k], k * 1e-4 - 1e-15);
    EXPECT_LT(t[k], k * 1e-4 + 3e-6);
  }
  EXPECT_DOUBLE_EQ(t.back(), 1.05e-3);
  H5Fclose(f);
  std::filesystem::remove(path);
}

TEST(Results, AbandonedWriterLeavesNoFile) {
  const auto path = temp_file("arkdem_test_results3.h5");
  std::filesystem::remove(path);
  Simulator sim(two_particles(1e-6, 1e-4, 1e-3));
  {
    ResultWriter w(path, sim.system(), "verlet", sim.step_size());
    w.append(0, sim.system());
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
}

TEST(Results, WallTimeIsTheLoopsAlone) {
  // Two steps: the loop takes microseconds, writing the initial state far longer; the loop time must stay positive
  // (it once subtracted the initial save, which comes before the loop's clock starts) and below the whole call.
  const auto path = temp_file("arkdem_test_results4.h5");
  Simulator sim(two_particles(1e-6, 1e-6, 2e-6));
  const auto t0 = std::chrono::steady_clock::now();
  const RunSummary r = run_into(sim, path);
  const double whole = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.steps, 2u);
  EXPECT_GT(r.wall_time, 0.0);
  EXPECT_LT(r.wall_time, whole);
  std::filesystem::remove(path);
  std::filesystem::remove(std::filesystem::path(path).replace_extension(".xdmf"));
}
