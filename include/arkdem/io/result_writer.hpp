// HDF5 result file (docs/results-format.md). The file is written as PATH.partial and renamed to PATH only when the
// run ends (completed, unstable or stopped), so an existing result is never replaced by a half-written one.
// Every saved time point is flushed, so the .partial file of a killed run is readable up to its last save.
// A finished file gets an XDMF sidecar (io/xdmf.hpp) and, unless the run became unstable, a /checkpoint from which
// `arkdem run --continue` goes on bit-exactly; a continued run works on a copy (PATH.partial) of the file and moves
// it over PATH when it ends, so the original stays whole until then.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "arkdem/checkpoint.hpp"
#include "arkdem/io/collisions.hpp"
#include "arkdem/rhs.hpp"

namespace arkdem {

struct RunSummary {
  std::string status;   // "completed", "unstable", "stopped" ("paused" for a snapshot)
  std::string message;  // the instability verdict, or empty
  std::uint64_t steps = 0;
  double wall_time = 0;   // seconds in the stepping loop, set-up and writing excluded
  double final_time = 0;  // simulated time reached
  std::uint64_t neighbor_rebuilds = 0;
  std::uint64_t rhs_evaluations = 0;  // force evaluations actually computed (the cost)
  std::uint64_t rejected_steps = 0;   // adaptive ARKODE
};

// What `--continue` needs from a finished result file.
struct StoredRun {
  std::string scene_json, scene_origin, integrator, status;
  double end_time = 0;
  bool has_checkpoint = false;
  RunCheckpoint checkpoint;
};
// Reads a result file's scene, status and checkpoint; throws std::runtime_error naming the file and what is wrong.
StoredRun read_stored_run(const std::string& path);

class ResultWriter {
 public:
  // A new result file for `sys` (scene_origin: the scene file, so that a continued run resolves its relative paths).
  ResultWriter(const std::string& path, const DemSystem& sys, const std::string& integrator, double step,
               const std::string& scene_origin = "");
  // Continues an existing result file (see the header comment); the new end time is recorded.
  struct Continue {};
  ResultWriter(Continue, const std::string& path, const DemSystem& sys, double end_time);
  ~ResultWriter();
  ResultWriter(const ResultWriter&) = delete;
  ResultWriter& operator=(const ResultWriter&) = delete;

  void append(double t, const DemSystem& sys);
  // Collision rows (/collisions; only when the scene saves collisions): appended, or rewritten in place.
  void append_collisions(const std::vector<CollisionRecord>& records);
  void rewrite_collision(std::int64_t row, const CollisionRecord& record);
  std::uint64_t collision_rows() const { return collision_rows_; }
  // Writes /run (and /checkpoint if given: the run's part from `checkpoint`, its `system` part straight from
  // `sys`), closes the file, moves it to its final name and writes the sidecar.
  void finish(const RunSummary& summary, const RunCheckpoint* checkpoint = nullptr, const DemSystem* sys = nullptr);
  std::size_t saved() const { return saved_; }
  const std::string& path() const { return path_; }
  std::string xdmf_path() const;

  struct Impl;  // the open file and its series (io/result_writer.cpp)

 private:
  Impl* impl_;
  std::string path_, partial_;
  std::size_t saved_ = 0;
  std::uint64_t collision_rows_ = 0;
  bool finished_ = false;
};

}  // namespace arkdem
