// Shared by the command-line tests: running the arkdem executable and a per-test scratch folder.
#pragma once
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace arkdem::cli_test {

using nlohmann::json;
namespace fs = std::filesystem;

struct Result {
  int code;
  std::string output;  // stdout and stderr
};

inline Result run(const std::string& args) {
  const std::string cmd = std::string(ARKDEM_EXE) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

class Cli : public ::testing::Test {
 protected:
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("arkdem_cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }

  static json valid() {
    return json::parse(R"({
      "materials": [{"name": "glass", "density": 2500, "youngs_modulus": 1e7, "poisson_ratio": 0.3}],
      "interactions": [{"materials": ["glass", "glass"], "model": "hertz_mindlin", "restitution": 0.5,
                        "sliding_friction": 0.3, "rolling_friction": 0.0}],
      "particles": [{"position": [0, 0, 0], "velocity": [0.1, 0, 0], "radius": 1e-3, "material": "glass"},
                    {"position": [3e-3, 0, 0], "velocity": [-0.1, 0, 0], "radius": 1e-3, "material": "glass"}],
      "simulator": {"simulation_step": 1e-6, "saving_step": 1e-4, "end_time": 1e-3,
                    "simulation_domain": {"min": [-1, -1, -1], "max": [1, 1, 1]}}
    })");
  }
  // valid() made unstable: five times the recommended step and two spheres driven into each other.
  static json unstable() {
    json j = valid();
    j["simulator"]["simulation_step"] = {{"fraction_of_recommended", 5.0}};
    j["simulator"]["saving_step"] = 1e-2;
    j["simulator"]["end_time"] = 1.0;
    j["particles"][1]["position"] = {2.05e-3, 0, 0};
    j["particles"][1]["velocity"] = {-1, 0, 0};
    return j;
  }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path f = dir / name;
    std::ofstream(f) << text;
    return f.string();
  }
  // Runs a bad scene; expects exit 2, every fragment in the message, and no result file.
  void expect_rejected(const std::string& text, const std::vector<std::string>& fragments) {
    const std::string scene = write("bad.json", text);
    const fs::path out = dir / "out.h5";
    const Result r = run("run " + scene + " -o " + out.string());
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(scene), std::string::npos) << "message must name the file: " << r.output;
    for (const auto& f : fragments) EXPECT_NE(r.output.find(f), std::string::npos) << "missing '" << f << "' in: " << r.output;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  }
  void expect_rejected(const json& j, const std::vector<std::string>& fragments) { expect_rejected(j.dump(2), fragments); }
};


}  // namespace arkdem::cli_test
