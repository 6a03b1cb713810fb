#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "arkdem/default_scene.hpp"
#include "support/scenes.hpp"

using namespace arkdem;
using namespace arkdem::test;

namespace {
json lattice_scene(const std::string& packing, double spacing) {
  return json{{"materials", {material("m", 2500, 1e7, 0.3)}},
              {"interactions", {hertz("m", "m", 1.0)}},
              {"generators", {{{"type", "lattice"}, {"packing", packing}, {"counts", {3, 3, 3}}, {"spacing", spacing},
                               {"radius", 1e-3}, {"material", "m"}}}},
              {"simulator", simulator(1e-6, 1e-5, 1e-4)}};
}
double nearest_distance(const Scene& s) {
  double best = 1e300;
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    for (std::size_t j = i + 1; j < s.particles.size(); ++j)
      best = std::min(best, norm(s.particles[i].position - s.particles[j].position));
  return best;
}
}  // namespace

TEST(SceneJson, LatticePackingsHaveTheRightCountAndSpacing) {
  const std::map<std::string, std::size_t> per_cell{{"sc", 1}, {"bcc", 2}, {"fcc", 4}, {"hcp", 4}};
  for (const auto& [packing, n] : per_cell) {
    const Scene s = make_scene(lattice_scene(packing, 2.2e-3));
    EXPECT_EQ(s.particles.size(), 27 * n) << packing;
    EXPECT_NEAR(nearest_distance(s), 2.2e-3, 1e-12) << packing;  // `spacing` is the nearest-neighbour distance
  }
}

TEST(SceneJson, RandomVelocityIsDeterministicAndBounded) {
  json j = lattice_scene("sc", 2.2e-3);
  j["generators"][0]["random_velocity"] = {{"amplitude", 0.1}, {"seed", 5}};
  const Scene a = make_scene(j), b = make_scene(j);
  double vmax = 0;
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    EXPECT_EQ(a.particles[i].velocity.x, b.particles[i].velocity.x);
    for (int c = 0; c < 3; ++c) vmax = std::max(vmax, std::fabs(a.particles[i].velocity[c]));
  }
  EXPECT_LE(vmax, 0.1);
  EXPECT_GT(vmax, 0.05);
}

TEST(SceneJson, ParticlesThenGeneratorsInFileOrder) {
  json j = lattice_scene("sc", 2.2e-3);
  j["particles"] = {particle(-1, 0, 0, 0, 0, 0, 2e-3, "m")};
  const Scene s = make_scene(j);
  EXPECT_EQ(s.particles.size(), 28u);
  EXPECT_EQ(s.particles[0].radius, 2e-3);
  EXPECT_EQ(s.particles[1].position.x, 0.0);
}

TEST(SceneJson, WallNormalIsNormalisedAndRigidIsDefault) {
  json j = lattice_scene("sc", 2.2e-3);
  j["interactions"].push_back(hertz("m", "rigid", 1.0));
  j["walls"] = {{{"type", "plane"}, {"point", {0, 0, -1}}, {"normal", {0, 3, 4}}}};
  const Scene s = make_scene(j);
  EXPECT_DOUBLE_EQ(s.walls[0].normal.y, 0.6);
  EXPECT_DOUBLE_EQ(s.walls[0].normal.z, 0.8);
  EXPECT_EQ(s.walls[0].material, kRigidMaterial);
}

TEST(SceneJson, EmbeddedDefaultSceneAndShippedExamplesParse) {
  EXPECT_NO_THROW(parse_scene(kDefaultSceneJson, "<default scene>"));
  const std::filesystem::path dir = std::filesystem::path(ARKDEM_SOURCE_DIR) / "scenes";
  std::size_t n = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    if (f.path().extension() != ".json") continue;
    EXPECT_NO_THROW(load_scene_file(f.path().string())) << f.path();
    ++n;
  }
  EXPECT_GE(n, 3u);
}

TEST(SceneJson, IntegratorOverrideIsRecordedInTheSceneAsRun) {
  const Scene s = parse_scene(lattice_scene("sc", 2.2e-3).dump(), "x", "leapfrog");
  EXPECT_EQ(s.simulator.integrator.name, "leapfrog");
  EXPECT_EQ(json::parse(s.source_json)["simulator"]["integrator"], "leapfrog");
  EXPECT_THROW(parse_scene(lattice_scene("sc", 2.2e-3).dump(), "x", "rk4"), SceneError);
}

TEST(SceneJson, FileGeneratorReadsTheDenseBedFormat) {
  const auto dir = std::filesystem::temp_directory_path() / ("arkdem_csv_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "bed.csv") << "# comment\nid,x,y,z,vx,vy,vz,omegax,omegay,omegaz,radius\n"
                                    "1,0.001,0.002,0.003,0.1,0,0,0,0,5,0.001\n2,0.004,0.002,0.003,0,0,0,0,0,0,0.0005\n";
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}}, {"interactions", {hertz("m", "m", 1.0)}},
         {"generators", {{{"type", "file"}, {"path", "bed.csv"}, {"material", "m"}}}},
         {"simulator", simulator(1e-6, 1e-5, 1e-4)}};
  std::ofstream(dir / "scene.json") << j.dump();
  const Scene s = load_scene_file((dir / "scene.json").string());
  ASSERT_EQ(s.particles.size(), 2u);
  EXPECT_DOUBLE_EQ(s.particles[0].position.z, 0.003);
  EXPECT_DOUBLE_EQ(s.particles[0].angular_velocity.z, 5.0);
  EXPECT_DOUBLE_EQ(s.particles[1].radius, 0.0005);
  std::ofstream(dir / "bed.csv") << "1,0.001,0.002\n";
  try {
    load_scene_file((dir / "scene.json").string());
    ADD_FAILURE() << "a short row must be rejected";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("generators[0].path"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("line 1"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// simulator.energy_balance: a boolean, default true; the energy-growth limit needs it.
TEST(SceneJson, EnergyBalanceSwitchAndItsRules) {
  json j = lattice_scene("sc", 2.2e-3);
  EXPECT_TRUE(parse_scene(j.dump(), "x").simulator.energy_balance);
  j["simulator"]["energy_balance"] = false;
  EXPECT_FALSE(parse_scene(j.dump(), "x").simulator.energy_balance);
  auto message = [](const json& scene) {
    try {
      parse_scene(scene.dump(), "scene.json");
    } catch (const SceneError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  json bad = j;
  bad["simulator"]["energy_balance"] = 1;
  EXPECT_NE(message(bad).find("scene.json: simulator.energy_balance: must be true or false"), std::string::npos)
      << message(bad);
  json growth = j;
  growth["simulator"]["instability"] = {{"energy_growth", 0.2}};
  EXPECT_NE(message(growth).find("simulator.instability.energy_growth: needs the energy balance"), std::string::npos)
      << message(growth);
  growth["simulator"]["energy_balance"] = true;
  EXPECT_DOUBLE_EQ(parse_scene(growth.dump(), "x").simulator.instability.energy_growth, 0.2);
}
