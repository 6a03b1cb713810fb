// The run loop, integrator-agnostic: simulation step, saving step (times from the step count, never drifting),
// end time, simulation domain, instability detection, progress and a correct stop.
#pragma once
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "arkdem/checkpoint.hpp"
#include "arkdem/integrators/integrator.hpp"
#include "arkdem/io/collisions.hpp"
#include "arkdem/io/result_writer.hpp"
#include "arkdem/rhs.hpp"

namespace arkdem {

struct Instability {
  double time;
  std::int64_t particle;
  std::string cause;
  std::string message() const;
};

struct RunOptions {
  bool progress = false;                       // live line on stderr
  const std::atomic<bool>* stop = nullptr;     // set asynchronously (SIGINT/SIGTERM) to stop correctly
  // Pause: each change of the counter (SIGUSR1) toggles it; key_pressed (the terminal's 'p', polled ten times a
  // second) toggles it too. A pause writes SNAPSHOT_PREFIX.snapshot-STEP.h5 (+ .xdmf) of the current state.
  const std::atomic<int>* pause_toggles = nullptr;
  std::function<bool()> key_pressed;
  std::string snapshot_prefix;
  std::function<void(const std::string&)> on_snapshot;  // told the snapshot's path (the CLI prints it)
};

class Simulator {
 public:
  explicit Simulator(Scene scene);  // by value: pass an rvalue to avoid holding the scene twice
  // Goes on from a checkpoint of a run of the same scene (its end time may be later): the trajectory is then
  // bitwise the uninterrupted run's (fixed-step integrators; an adaptive controller restarts from its last step).
  Simulator(Scene scene, const RunCheckpoint& from);

  DemSystem& system() { return sys_; }
  const DemSystem& system() const { return sys_; }
  Integrator& integrator() { return *integrator_; }
  double step_size() const { return dt_; }
  std::uint64_t steps_done() const { return n_; }
  std::uint64_t total_steps() const { return n_total_; }
  double time() const;  // n dt (exactly end_time after the last step)
  bool finished() const { return n_ >= n_total_; }
  // The size of the step from n steps done to n + 1 (what step() takes then; the time grid's differences, which may
  // differ from step_size() in the last bits).
  double step_from(std::uint64_t n) const;

  // One step with the instability checks; returns the verdict if the step made the run unstable.
  std::optional<Instability> step();
  // Energy balance check (also done inside run() at every save and every 64 steps).
  std::optional<Instability> check_energy() const;

  RunSummary run(ResultWriter* writer, const RunOptions& opts = {});
  // The run's part of a checkpoint of the current state (step count, time, integrator state, open collisions; the
  // system's arrays are written straight from system()); run() writes it unless the run became unstable.
  RunCheckpoint checkpoint(std::uint64_t collision_rows) const;
  // Writes a one-time-point result file of the current state (with its checkpoint and XDMF sidecar).
  void write_snapshot(const std::string& path, const std::string& status) const;
  const CollisionRecorder* collisions() const { return recorder_.get(); }
  // Records handed to the file per write (default 4096); memory for finished records is bounded by it.
  void set_collision_chunk(std::size_t rows) { if (recorder_) recorder_->set_chunk(rows); }

 private:
  void set_total_steps();
  double time_at(std::uint64_t n) const;    // the time after n steps
  void write_collisions(ResultWriter* writer, bool final);

  DemSystem sys_;
  double dt_;
  std::unique_ptr<Integrator> integrator_;
  std::unique_ptr<CollisionRecorder> recorder_;
  std::uint64_t n_ = 0, n_total_ = 0;
  // time = t0 + (n - n0) dt; t0 = n0 = 0 unless a continued run starts off the n dt grid (after a short last step)
  double t0_ = 0;
  std::uint64_t n0_ = 0;
};

}  // namespace arkdem
