// Helpers for building small scenes in tests through the real scene parser.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "arkdem/scene_json.hpp"

namespace arkdem::test {

using nlohmann::json;

inline json material(const std::string& name, double rho, double e, double nu) {
  return {{"name", name}, {"density", rho}, {"youngs_modulus", e}, {"poisson_ratio", nu}};
}

inline json hertz(const std::string& a, const std::string& b, double restitution, double mu = 0.0, double mu_r = 0.0) {
  return {{"materials", {a, b}}, {"model", "hertz_mindlin"}, {"restitution", restitution},
          {"sliding_friction", mu}, {"rolling_friction", mu_r}};
}

inline json linear(const std::string& a, const std::string& b, double kn, double kt, double restitution, double mu = 0.0) {
  return {{"materials", {a, b}}, {"model", "linear"}, {"normal_stiffness", kn}, {"tangential_stiffness", kt},
          {"restitution", restitution}, {"sliding_friction", mu}};
}

inline json particle(double x, double y, double z, double vx, double vy, double vz, double r, const std::string& mat) {
  return {{"position", {x, y, z}}, {"velocity", {vx, vy, vz}}, {"radius", r}, {"material", mat}};
}

inline json floor_wall(double z = 0.0, const std::string& mat = "rigid") {
  return {{"type", "plane"}, {"point", {0, 0, z}}, {"normal", {0, 0, 1}}, {"material", mat}};
}

inline json simulator(double dt, double save, double end, json g = {0, 0, 0}) {
  return {{"simulation_step", dt}, {"saving_step", save}, {"end_time", end}, {"external_acceleration", g}};
}

inline Scene make_scene(const json& j) { return parse_scene(j.dump(), "<test scene>"); }

}  // namespace arkdem::test
