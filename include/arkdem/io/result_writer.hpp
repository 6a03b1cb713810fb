// HDF5 result file (docs/results-format.md). The file is written as PATH.partial and renamed to PATH only when the
// run ends (completed, unstable or stopped), so an existing result is never replaced by a half-written one.
// Every saved time point is flushed, so the .partial file of a killed run is readable up to its last save.
#pragma once
#include <cstdint>
#include <string>

#include "arkdem/rhs.hpp"

namespace arkdem {

struct RunSummary {
  std::string status;   // "completed", "unstable", "stopped"
  std::string message;  // the instability verdict, or empty
  std::uint64_t steps = 0;
  double wall_time = 0;   // seconds in the stepping loop, set-up and writing excluded
  double final_time = 0;  // simulated time reached
  std::uint64_t neighbor_rebuilds = 0;
  std::uint64_t rhs_evaluations = 0;  // force evaluations actually computed (the cost)
  std::uint64_t rejected_steps = 0;   // adaptive ARKODE
};

class ResultWriter {
 public:
  ResultWriter(const std::string& path, const DemSystem& sys, const std::string& integrator, double step);
  ~ResultWriter();
  ResultWriter(const ResultWriter&) = delete;
  ResultWriter& operator=(const ResultWriter&) = delete;

  void append(double t, const DemSystem& sys);
  // Writes /run, closes the file and moves it to its final name.
  void finish(const RunSummary& summary);
  std::size_t saved() const { return saved_; }
  const std::string& path() const { return path_; }

 private:
  struct Impl;
  Impl* impl_;
  std::string path_, partial_;
  std::size_t saved_ = 0;
  bool finished_ = false;
};

}  // namespace arkdem
