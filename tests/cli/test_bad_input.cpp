// The command line end to end: every bad-input rule of docs/scene-format.md gives exit code 2, a message naming the
// file, the JSON path and the rule, and no result file; unstable runs exit 3; results are never half-written.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_support.hpp"

using namespace arkdem::cli_test;

TEST_F(Cli, ValidSceneRunsAndWritesResult) {
  const fs::path out = dir / "ok.h5";
  const Result r = run("run " + write("ok.json", valid().dump()) + " -o " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_NE(r.output.find("status: completed"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(out.string()), std::string::npos) << r.output;
  const Result q = run("run " + write("ok.json", valid().dump()) + " -o " + (dir / "q.h5").string() + " --quiet");
  EXPECT_EQ(q.code, 0);
  EXPECT_TRUE(q.output.empty()) << q.output;
}

TEST_F(Cli, MalformedJsonNamesLineAndColumn) {
  expect_rejected(std::string("{\n  \"materials\": [\n    {\"name\": \"g\",, }\n  ]\n}\n"), {"line 3", "malformed JSON"});
  expect_rejected(std::string("{\"materials\": ["), {"line 1", "malformed JSON"});
  expect_rejected(std::string("{\"materials\": [{\"density\": NaN}]}"), {"malformed JSON"});  // JSON has no NaN
}

TEST_F(Cli, UnknownKeySuggestsNearest) {
  json j = valid();
  j["materials"][0]["densty"] = 1;
  expect_rejected(j, {"materials[0].densty", "unknown key", "did you mean 'density'"});
  j = valid();
  j["simulator"]["end_tme"] = 1;
  expect_rejected(j, {"simulator.end_tme", "did you mean 'end_time'"});
}

TEST_F(Cli, MissingRequiredKey) {
  json j = valid();
  j["particles"][1].erase("radius");
  expect_rejected(j, {"particles[1].radius", "is required"});
  j = valid();
  j["simulator"].erase("end_time");
  expect_rejected(j, {"simulator.end_time", "is required"});
}

TEST_F(Cli, WrongTypes) {
  json j = valid();
  j["particles"][0]["radius"] = "big";
  expect_rejected(j, {"particles[0].radius", "must be a number"});
  j = valid();
  j["particles"][0]["position"] = {0, 0};
  expect_rejected(j, {"particles[0].position", "array of 3 numbers"});
  j = valid();
  j["materials"] = json::object();
  expect_rejected(j, {"materials", "must be an array"});
}

TEST_F(Cli, NonPositiveQuantities) {
  for (double bad : {0.0, -1e-3}) {
    json j = valid();
    j["particles"][1]["radius"] = bad;
    expect_rejected(j, {"particles[1].radius", "must be > 0"});
  }
  json j = valid();
  j["materials"][0]["density"] = -5;
  expect_rejected(j, {"materials[0].density", "must be > 0"});
  j = valid();
  j["materials"][0]["youngs_modulus"] = 0;
  expect_rejected(j, {"materials[0].youngs_modulus", "must be > 0"});
  j = valid();
  j["simulator"]["simulation_step"] = 0;
  expect_rejected(j, {"simulator.simulation_step", "must be > 0"});
  j = valid();
  j["simulator"]["simulation_step"] = {{"fraction_of_recommended", -0.2}};
  expect_rejected(j, {"simulator.simulation_step.fraction_of_recommended", "must be > 0"});
}

TEST_F(Cli, NonFiniteNumber) {
  // 1e999 overflows a double: rejected while reading the JSON, naming the number.
  std::string text = valid().dump();
  const std::string e = "10000000.0";
  ASSERT_NE(text.find(e), std::string::npos) << text;
  text.replace(text.find(e), e.size(), "1e999");
  expect_rejected(text, {"number overflow", "1e999", "finite"});
}

TEST_F(Cli, PoissonRatioOutsideRange) {
  for (double bad : {0.5, -1.0, 0.7}) {
    json j = valid();
    j["materials"][0]["poisson_ratio"] = bad;
    expect_rejected(j, {"materials[0].poisson_ratio", "must lie in (-1, 0.5)"});
  }
}

TEST_F(Cli, RestitutionOutsideRange) {
  for (double bad : {0.0, 1.5, -0.2}) {
    json j = valid();
    j["interactions"][0]["restitution"] = bad;
    expect_rejected(j, {"interactions[0].restitution", "must lie in (0, 1]"});
  }
}

TEST_F(Cli, NegativeFriction) {
  json j = valid();
  j["interactions"][0]["sliding_friction"] = -0.1;
  expect_rejected(j, {"interactions[0].sliding_friction", "must be >= 0"});
  j = valid();
  j["interactions"][0]["rolling_friction"] = -0.1;
  expect_rejected(j, {"interactions[0].rolling_friction", "must be >= 0"});
}

TEST_F(Cli, NeighborSettings) {
  json j = valid();
  j["neighbor"] = {{"reorder_every", -1}};
  expect_rejected(j, {"neighbor.reorder_every", "must be >= 0"});
  j["neighbor"] = {{"reorder_every", 2.5}};
  expect_rejected(j, {"neighbor.reorder_every", "must be an integer"});
  j["neighbor"] = {{"skin", 0}};
  expect_rejected(j, {"neighbor.skin", "must be > 0"});
}

TEST_F(Cli, MaterialPairThatCanMeetWithoutInteraction) {
  json j = valid();
  j["walls"] = {{{"type", "plane"}, {"point", {0, 0, -0.5}}, {"normal", {0, 0, 1}}}};
  expect_rejected(j, {"interactions", "no interaction for materials ('glass', 'rigid')", "walls[0]"});
  j = valid();
  j["materials"].push_back({{"name", "steel"}, {"density", 7800}, {"youngs_modulus", 2e11}, {"poisson_ratio", 0.3}});
  j["particles"][1]["material"] = "steel";
  expect_rejected(j, {"no interaction for materials ('glass', 'steel')", "particles[0]", "particles[1]"});
  j = valid();
  j["particles"][1]["material"] = "glas";
  expect_rejected(j, {"particles[1].material", "unknown material 'glas'", "did you mean 'glass'"});
}

TEST_F(Cli, SavingStepSmallerThanSimulationStep) {
  json j = valid();
  j["simulator"]["saving_step"] = 1e-7;
  expect_rejected(j, {"simulator.saving_step", "must be >= the simulation step"});
}

TEST_F(Cli, ParticleOutsideDomainAtStart) {
  json j = valid();
  j["particles"][1]["position"] = {3, 0, 0};
  expect_rejected(j, {"particles[1]", "outside simulator.simulation_domain"});
  j = valid();
  j["generators"] = {{{"type", "lattice"}, {"packing", "sc"}, {"counts", {3, 1, 1}}, {"spacing", 0.8},
                      {"origin", {0, 0.5, 0.5}}, {"radius", 1e-3}, {"material", "glass"}}};
  expect_rejected(j, {"generators[0] (generated particle 2)", "outside simulator.simulation_domain"});
}

TEST_F(Cli, PeriodicAxisTooShort) {
  json j = valid();
  j["simulator"]["simulation_domain"] = {{"min", {-1, -1, -1}}, {"max", {1, 1, 1}}, {"periodic", {true, false, true}}};
  EXPECT_EQ(run("run " + write("ok.json", j.dump()) + " -o " + (dir / "p.h5").string() + " --quiet").code, 0);
  j["simulator"]["simulation_domain"]["min"] = {-1, -1, -0.002};
  j["simulator"]["simulation_domain"]["max"] = {1, 1, 0.003};
  expect_rejected(j, {"simulator.simulation_domain.periodic", "periodic axis z", "twice the largest interaction distance"});
  j["simulator"]["simulation_domain"]["periodic"] = {true, false};
  expect_rejected(j, {"simulator.simulation_domain.periodic", "3 booleans"});
}

TEST_F(Cli, BadEnumerations) {
  json j = valid();
  j["simulator"]["integrator"] = "verlett";
  expect_rejected(j, {"simulator.integrator", "did you mean 'verlet'"});
  j = valid();
  j["interactions"][0]["model"] = "hertz";
  expect_rejected(j, {"interactions[0].model", "not one of"});
  const Result r = run("run " + write("ok.json", valid().dump()) + " -o " + (dir / "x.h5").string() + " --integrator rk99");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--integrator"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "x.h5"));
}

TEST_F(Cli, IntegratorObjectRules) {
  json j = valid();
  j["simulator"]["integrator"] = {{"name", "arkode:RK4"}, {"adaptive", {{"rtol", 1e-6}}}};
  expect_rejected(j, {"simulator.integrator.adaptive", "embedded"});
  j["simulator"]["integrator"] = {{"name", "verlet"}, {"nvector", "serial"}};
  expect_rejected(j, {"simulator.integrator.nvector", "arkode:* methods only"});
  j["simulator"]["integrator"] = {{"name", "arkode:DORMAND_PRINCE_7_4_5"}, {"max_step", 1e-6}};
  expect_rejected(j, {"simulator.integrator.max_step", "adaptive mode only"});
  j["simulator"]["integrator"] = {{"name", "arkode:DORMAND_PRINCE_7_4_5"}, {"adaptive", {{"rtol", -1}}}};
  expect_rejected(j, {"simulator.integrator.adaptive.rtol", "must be > 0"});
  j["simulator"]["integrator"] = "arkode:RK5";
  expect_rejected(j, {"simulator.integrator", "not one of"});
}

TEST_F(Cli, ArkodeRunRecordsEvaluations) {
  const std::string out = (dir / "rk.h5").string();
  json j = valid();
  j["simulator"]["integrator"] = {{"name", "arkode:DORMAND_PRINCE_7_4_5"}, {"adaptive", {{"rtol", 1e-7}, {"atol", 1e-12}}}};
  Result r = run("run " + write("rk.json", j.dump()) + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("arkode:DORMAND_PRINCE_7_4_5 (adaptive)"), std::string::npos) << r.output;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  long long evals = 0, rejected = -1;
  hid_t d = H5Dopen2(f, "run/rhs_evaluations", H5P_DEFAULT);
  H5Dread(d, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, &evals);
  H5Dclose(d);
  d = H5Dopen2(f, "run/rejected_steps", H5P_DEFAULT);
  H5Dread(d, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, &rejected);
  H5Dclose(d);
  H5Fclose(f);
  EXPECT_GT(evals, 1000);  // 1000 simulator steps of at least one 7-stage internal step
  EXPECT_GE(rejected, 0);
  // The same scene through the --integrator override, fixed step.
  r = run("run " + write("ok.json", valid().dump()) + " -o " + (dir / "rk4.h5").string() + " --integrator arkode:RK4 --quiet");
  EXPECT_EQ(r.code, 0) << r.output;
}

TEST_F(Cli, MissingSceneFile) {
  const Result r = run("run " + (dir / "nope.json").string() + " -o " + (dir / "x.h5").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("cannot open"), std::string::npos) << r.output;
}

TEST_F(Cli, ExistingResultIsNeverLost) {
  const std::string out = (dir / "keep.h5").string();
  std::ofstream(out) << "precious";
  const std::string ok = write("ok.json", valid().dump());
  Result r = run("run " + ok + " -o " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--overwrite"), std::string::npos) << r.output;
  // A bad scene with --overwrite leaves the old result in place.
  json bad = valid();
  bad["particles"][0]["radius"] = -1;
  r = run("run " + write("bad.json", bad.dump()) + " -o " + out + " --overwrite");
  EXPECT_EQ(r.code, 2);
  std::ifstream in(out);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");
  // A good one replaces it.
  r = run("run " + ok + " -o " + out + " --overwrite --quiet");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_GT(fs::file_size(out), 1000u);
}

TEST_F(Cli, UnstableRunExitsThreeAndKeepsAReadableVerdict) {
  const json j = unstable();
  const std::string out = (dir / "unstable.h5").string();
  const Result r = run("run " + write("u.json", j.dump()) + " -o " + out);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("unstable at t = "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("first offending particle"), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(out));
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t d = H5Dopen2(f, "run/status", H5P_DEFAULT);
  const hid_t t = H5Dget_type(d);
  char* p = nullptr;
  H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p);
  EXPECT_STREQ(p, "unstable");
  H5free_memory(p);
  H5Tclose(t); H5Dclose(d); H5Fclose(f);
}

TEST_F(Cli, TimestepJsonAndHelp) {
  const Result r = run("timestep " + write("ok.json", valid().dump()) + " --json");
  ASSERT_EQ(r.code, 0) << r.output;
  const json j = json::parse(r.output);
  EXPECT_NEAR(j["t_rayleigh"].get<double>(), 8.6543e-5, 1e-9);  // physics-references.md: 0.2 T_R = 1.7308e-5 s
  EXPECT_EQ(j["rayleigh_particle"], 0);
  EXPECT_NEAR(j["scene_step_over_t_rayleigh"].get<double>(), 1e-6 / 8.6543e-5, 1e-6);
  for (const char* sub : {"", "run ", "timestep ", "methods "}) {
    const Result h = run(std::string(sub) + "--help");
    EXPECT_EQ(h.code, 0) << sub;
    EXPECT_NE(h.output.find("Usage"), std::string::npos) << sub;
  }
  const Result m = run("methods");
  EXPECT_EQ(m.code, 0);
  EXPECT_NE(m.output.find("verlet"), std::string::npos);
  EXPECT_NE(m.output.find("leapfrog"), std::string::npos);
  EXPECT_NE(m.output.find("arkode:FEHLBERG_13_7_8"), std::string::npos);
  const Result mj = run("methods --json");
  ASSERT_EQ(mj.code, 0);
  const json methods = json::parse(mj.output);
  EXPECT_EQ(methods.size(), 23u);
}

TEST_F(Cli, DefaultSceneRuns) {
  const Result r = run("timestep default");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("T_Rayleigh"), std::string::npos);
}

namespace {
json bonded() {
  json j = json::parse(R"({
    "materials": [{"name": "glass", "density": 2500, "youngs_modulus": 1e7, "poisson_ratio": 0.3},
                  {"name": "binder", "density": 1000, "youngs_modulus": 1e8, "poisson_ratio": 0.25}],
    "interactions": [{"materials": ["glass", "glass"], "model": "hertz_mindlin", "restitution": 0.5}],
    "particles": [{"position": [0, 0, 0], "velocity": [0, 0, 0.1], "radius": 1e-3, "material": "glass"},
                  {"position": [2e-3, 0, 0], "radius": 1e-3, "material": "glass"},
                  {"position": [4e-3, 0, 0], "radius": 1e-3, "material": "glass"}],
    "bonds": [{"particles": [0, 1], "material": "binder", "diameter": 1e-3},
              {"particles": [1, 2], "material": "binder", "diameter": 1e-3, "tensile_strength": 1e9,
               "shear_strength": 1e9}],
    "simulator": {"simulation_step": 1e-7, "saving_step": 1e-5, "end_time": 5e-5}
  })");
  return j;
}
}  // namespace

TEST_F(Cli, CollisionWindowRules) {
  json j = valid();
  j["simulator"]["collisions_window"] = {0, 1e-3};
  expect_rejected(j, {"simulator.collisions_window", "needs \"save_collisions\": true"});
  j["simulator"]["save_collisions"] = true;
  j["simulator"]["collisions_window"] = {1e-3};
  expect_rejected(j, {"simulator.collisions_window", "array [t0, t1]"});
  j["simulator"]["collisions_window"] = {-1, 1e-3};
  expect_rejected(j, {"simulator.collisions_window[0]", "must be >= 0"});
  j["simulator"]["collisions_window"] = {1e-3, 1e-3};
  expect_rejected(j, {"simulator.collisions_window[1]", "must exceed collisions_window[0]"});
  j["simulator"]["save_collisions"] = "yes";
  j["simulator"].erase("collisions_window");
  expect_rejected(j, {"simulator.save_collisions"});
}

TEST_F(Cli, BondRules) {
  json j = bonded();
  j["bonds"][0]["particles"] = {0, 3};
  expect_rejected(j, {"bonds[0].particles[1]", "out of range", "indices 0..2"});
  j = bonded();
  j["bonds"][0]["particles"] = {1, 1};
  expect_rejected(j, {"bonds[0].particles", "two different particles"});
  j = bonded();
  j["bonds"][1]["particles"] = {1, 0};
  expect_rejected(j, {"bonds", "bonded twice"});
  j = bonded();
  j["bonds"][0]["material"] = "bindr";
  expect_rejected(j, {"bonds[0].material", "unknown material 'bindr'", "binder"});
  j = bonded();
  j["bonds"][0]["diameter"] = -1;
  expect_rejected(j, {"bonds[0].diameter", "must be > 0"});
  j = bonded();
  j["bonds"][0]["tensile_strength"] = 0;
  expect_rejected(j, {"bonds[0].tensile_strength", "must be > 0"});
  j = bonded();
  j["bonds"][0]["damping_ratio"] = 1.5;
  expect_rejected(j, {"bonds[0].damping_ratio", "must be < 1"});
  j = bonded();
  j["particles"][0]["fixed"] = true;
  expect_rejected(j, {"particles[0].fixed", "cannot have a velocity"});
  j = bonded();
  j["generators"] = {{{"type", "beam"}, {"count", 3}, {"start", {0, 1e-2, 0}}, {"spacing", 3e-3}, {"radius", 1e-3},
                      {"material", "glass"}, {"bond", {{"material", "binder"}, {"diameter_ratio", 0.5}}}}};
  expect_rejected(j, {"generators[0].bond", "no two particles", "max_gap"});
}

TEST_F(Cli, BondedRunWritesBondsAndTimestepNamesTheBond) {
  const std::string scene = write("b.json", bonded().dump());
  Result t = run("timestep " + scene + " --json");
  ASSERT_EQ(t.code, 0) << t.output;
  const json tj = json::parse(t.output);
  EXPECT_EQ(tj["rule"], "0.1 min(T_Rayleigh, T_bond)");
  // Hand value: T_bond = 2 sqrt(m_min / (E A / L0)), m = 4/3 pi (1e-3)^3 2500, A = pi (1e-3)^2 / 4, L0 = 2e-3.
  const double m = 4.0 / 3.0 * M_PI * 1e-9 * 2500, k = 1e8 * M_PI * 1e-6 / 4 / 2e-3;
  EXPECT_NEAR(tj["t_bond"].get<double>(), 2 * std::sqrt(m / k), 1e-12);
  EXPECT_NEAR(tj["recommended"].get<double>(), 0.1 * std::min(tj["t_bond"].get<double>(), tj["t_rayleigh"].get<double>()),
              1e-15);
  const Result human = run("timestep " + scene);
  EXPECT_NE(human.output.find("T_bond"), std::string::npos) << human.output;
  EXPECT_NE(human.output.find("set by bond 0 between particles 0 and 1"), std::string::npos) << human.output;

  const std::string out = (dir / "b.h5").string();
  for (const char* integ : {"verlet", "arkode:RK4"}) {
    const Result r = run("run " + scene + " -o " + out + " --overwrite --quiet --integrator " + integ);
    ASSERT_EQ(r.code, 0) << integ << r.output;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    const hid_t f = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    auto dims = [&](const char* name) {
      std::vector<hsize_t> d(3, 0);
      const hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
      if (ds < 0) return std::vector<hsize_t>{};
      const hid_t sp = H5Dget_space(ds);
      const int rank = H5Sget_simple_extent_ndims(sp);
      d.resize(rank);
      H5Sget_simple_extent_dims(sp, d.data(), nullptr);
      H5Sclose(sp);
      H5Dclose(ds);
      return d;
    };
    EXPECT_EQ(dims("bonds/pairs"), (std::vector<hsize_t>{2, 2}));
    EXPECT_EQ(dims("bonds/active"), (std::vector<hsize_t>{6, 2}));
    EXPECT_EQ(dims("bonds/broken"), (std::vector<hsize_t>{6, 2}));
    EXPECT_EQ(dims("bonds/force"), (std::vector<hsize_t>{6, 2, 3}));
    EXPECT_EQ(dims("bonds/moment"), (std::vector<hsize_t>{6, 2, 3}));
    EXPECT_EQ(dims("energy/elastic_bond"), (std::vector<hsize_t>{6}));
    std::vector<double> eb(6, -1);
    const hid_t ds = H5Dopen2(f, "energy/elastic_bond", H5P_DEFAULT);
    H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, eb.data());
    H5Dclose(ds);
    H5Fclose(f);
    EXPECT_EQ(eb[0], 0.0);
    EXPECT_GT(eb[5], 0.0) << integ;  // the moving particle loads its bond
  }
}

TEST_F(Cli, StudyCriticalStepAndEigenTimestep) {
  // A sphere squeezed between two walls (linear springs, both contacts closed): w = sqrt(2 k / m).
  const std::string scene = ARKDEM_TEST_DATA "/squeezed_sphere.json";
  const double m = 4.0 / 3.0 * M_PI * 1e-9 * 2500, w = std::sqrt(2000 / m);
  Result t = run("timestep " + scene + " --eigen --json");
  ASSERT_EQ(t.code, 0) << t.output;
  const json tj = json::parse(t.output);
  EXPECT_NEAR(tj["eigen"]["omega_max"].get<double>(), w, 1e-6 * w);
  Result s = run("study critical-step " + scene + " --methods verlet,arkode:RK4 --precision 0.005 --json");
  ASSERT_EQ(s.code, 0) << s.output;
  const json sj = json::parse(s.output);
  ASSERT_EQ(sj["methods"].size(), 2u);
  EXPECT_EQ(sj["methods"][0]["method"], "verlet");
  EXPECT_NEAR(sj["methods"][0]["dt_critical"].get<double>() * w / 2, 1.0, 0.006);
  EXPECT_NEAR(sj["methods"][1]["measured_over_predicted"].get<double>(), 1.0, 0.02);
  EXPECT_NEAR(sj["methods"][0]["over_sqrt_m_over_k"].get<double>(), 2 / std::sqrt(2.0), 0.01);  // C = 2/sqrt(2)
  const Result table = run("study critical-step " + scene + " --methods verlet");
  EXPECT_EQ(table.code, 0);
  EXPECT_NE(table.output.find("meas/pred"), std::string::npos) << table.output;
  const Result bad = run("study critical-step " + scene + " --methods verlet,arkode:RK5");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("unknown method 'arkode:RK5'"), std::string::npos) << bad.output;
}
