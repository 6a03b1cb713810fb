// Scene files (JSON) -> Scene. Every rule of docs/scene-format.md is checked here, before anything runs.
// Errors are SceneError with a message "FILE: JSON.PATH: rule", e.g. "box.json: particles[3].radius: must be > 0".
#pragma once
#include <stdexcept>
#include <string>

#include "arkdem/scene.hpp"

namespace arkdem {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses and validates; `origin` names the source in messages (a file name, or "<default scene>").
// If `integrator_override` is non-empty it replaces simulator.integrator (validated like the file's value).
Scene parse_scene(const std::string& json_text, const std::string& origin,
                  const std::string& integrator_override = "");
Scene load_scene_file(const std::string& path, const std::string& integrator_override = "");

}  // namespace arkdem
