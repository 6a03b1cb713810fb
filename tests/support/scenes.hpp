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

// Two fcc lattices of 2048 particles each (radii 1 mm and 0.8 mm, the lower one pre-compressed by 0.5 %, random
// velocities from the two seeds), friction and rolling resistance, gravity, a floor and a tilted wall, about `steps`
// steps of 0.2 T_Rayleigh: a frictional, walled scene of several sweep blocks (the thread and begun-step tests).
inline json frictional_walled_lattices(int seed1, int seed2, int steps) {
  json gen1{{"type", "lattice"}, {"packing", "fcc"}, {"counts", {8, 8, 8}}, {"spacing", 1.99e-3},
            {"origin", {1.1e-3, 1.1e-3, 1.1e-3}}, {"radius", 1e-3}, {"material", "m"},
            {"random_velocity", {{"amplitude", 0.3}, {"seed", seed1}}}};
  json gen2 = gen1;
  gen2["radius"] = 0.8e-3;
  gen2["origin"] = {1.1e-3, 1.1e-3, 26e-3};
  gen2["random_velocity"]["seed"] = seed2;
  json j{{"materials", {material("m", 2500, 1e7, 0.3)}},
         {"interactions", {hertz("m", "m", 0.5, 0.5, 0.05), hertz("m", "rigid", 0.5, 0.5, 0.05)}},
         {"generators", {gen1, gen2}},
         {"walls", {floor_wall(), {{"type", "plane"}, {"point", {0, 0, 0}}, {"normal", {1, 0, 0.2}}}}},
         {"simulator", simulator(0, 1e-3, 1e-3, {0, 0, -9.81})}};
  j["simulator"]["simulation_step"] = {{"fraction_of_recommended", 0.2}};
  j["simulator"]["end_time"] = steps * 0.2 * 8.6543e-5 * 0.8;
  return j;
}

}  // namespace arkdem::test
