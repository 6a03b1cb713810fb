// The run loop, integrator-agnostic: simulation step, saving step (times from the step count, never drifting),
// end time, simulation domain, instability detection, progress and a correct stop.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "arkdem/integrators/integrator.hpp"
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
};

class Simulator {
 public:
  explicit Simulator(Scene scene);  // by value: pass an rvalue to avoid holding the scene twice

  DemSystem& system() { return sys_; }
  const DemSystem& system() const { return sys_; }
  Integrator& integrator() { return *integrator_; }
  double step_size() const { return dt_; }
  std::uint64_t steps_done() const { return n_; }
  std::uint64_t total_steps() const { return n_total_; }
  double time() const;  // n dt (exactly end_time after the last step)
  bool finished() const { return n_ >= n_total_; }

  // One step with the instability checks; returns the verdict if the step made the run unstable.
  std::optional<Instability> step();
  // Energy balance check (also done inside run() at every save and every 64 steps).
  std::optional<Instability> check_energy() const;

  RunSummary run(ResultWriter* writer, const RunOptions& opts = {});

 private:
  DemSystem sys_;
  double dt_;
  std::unique_ptr<Integrator> integrator_;
  std::uint64_t n_ = 0, n_total_ = 0;
};

}  // namespace arkdem
