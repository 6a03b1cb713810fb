#include "arkdem/simulator.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace arkdem {

std::string Instability::message() const {
  std::ostringstream o;
  o.precision(6);
  o << "unstable at t = " << time << " s: " << cause;
  if (particle >= 0) o << " (first offending particle " << particle << ")";
  return o.str();
}

Simulator::Simulator(Scene scene_in) : sys_(std::move(scene_in)), dt_(sys_.scene().simulator.simulation_step) {
  integrator_ = make_integrator(sys_.scene().simulator.integrator, sys_, dt_);
  const SimulatorSettings& st = sys_.scene().simulator;
  if (st.save_collisions) recorder_ = std::make_unique<CollisionRecorder>(sys_, st.collisions_from, st.collisions_to);
  set_total_steps();
}

Simulator::Simulator(Scene scene_in, const RunCheckpoint& from)
    : sys_(std::move(scene_in)), dt_(sys_.scene().simulator.simulation_step) {
  const SimulatorSettings& st = sys_.scene().simulator;
  if (from.step != dt_) throw std::runtime_error("checkpoint: its simulation step differs from the scene's");
  if (from.integrator != st.integrator.name)
    throw std::runtime_error("checkpoint: written by integrator '" + from.integrator + "', the scene now asks for '" +
                             st.integrator.name + "'");
  if (!(st.end_time > from.time))
    throw std::runtime_error("the end time must exceed the checkpoint's time");
  integrator_ = make_integrator(st.integrator, sys_, dt_);
  sys_.restore_checkpoint(from.system);
  integrator_->restore_state(sys_, from.integrator_state);
  n_ = from.steps;
  if (from.time != static_cast<double>(n_) * dt_) { t0_ = from.time; n0_ = n_; }  // off the grid: count from here
  if (st.save_collisions) {
    recorder_ = std::make_unique<CollisionRecorder>(sys_, st.collisions_from, st.collisions_to);
    recorder_->restore(from.open_collisions);
  }
  set_total_steps();
}

void Simulator::set_total_steps() {
  const double end = sys_.scene().simulator.end_time;
  const double q = (end - t0_) / dt_;
  n_total_ = n0_ + static_cast<std::uint64_t>(std::ceil(q - 1e-9 * std::max(1.0, q)));
  if (n_total_ <= n_) n_total_ = n_ + 1;
}

double Simulator::time() const { return time_at(n_); }

RunCheckpoint Simulator::checkpoint(std::uint64_t collision_rows) const {
  RunCheckpoint c;
  c.steps = n_;
  c.time = time();
  c.step = dt_;
  c.integrator = sys_.scene().simulator.integrator.name;
  c.integrator_state = integrator_->save_state();
  if (recorder_) c.open_collisions = recorder_->open();
  c.collision_rows = collision_rows;
  return c;
}

void Simulator::write_snapshot(const std::string& path, const std::string& status) const {
  ResultWriter w(path, sys_, sys_.scene().simulator.integrator.name, dt_);
  w.append(time(), sys_);
  RunSummary r;
  r.status = status;
  r.steps = n_;
  r.final_time = time();
  r.neighbor_rebuilds = sys_.rebuilds();
  r.rhs_evaluations = integrator_->force_evaluations();
  RunCheckpoint c = checkpoint(0);
  c.open_collisions.clear();  // a snapshot has no /collisions of its own
  w.finish(r, &c, &sys_);
}

// Finished collision records go to the file in chunks (all of them at the end); records that already have a row
// (open at the end of an earlier part of a continued run) are rewritten in place.
void Simulator::write_collisions(ResultWriter* writer, bool final) {
  if (!recorder_) return;
  auto& done = recorder_->finished();
  auto& rewrites = recorder_->rewrites();
  if (writer) {
    if (final || recorder_->chunk_full()) writer->append_collisions(done);
    for (const OpenCollision& c : rewrites) writer->rewrite_collision(c.row, c.record);
  }
  if (final || recorder_->chunk_full() || !writer) done.clear();
  rewrites.clear();
  if (final && writer) {  // still open: written with time_end = -1; the checkpoint keeps them with their rows
    recorder_->assign_rows(static_cast<std::int64_t>(writer->collision_rows()));
    std::vector<CollisionRecord> fresh;
    for (const OpenCollision& c : recorder_->open()) {
      if (!c.written()) continue;
      if (c.row >= static_cast<std::int64_t>(writer->collision_rows())) fresh.push_back(c.record);
      else writer->rewrite_collision(c.row, c.record);
    }
    writer->append_collisions(fresh);
  }
}

double Simulator::time_at(std::uint64_t n) const {
  return n >= n_total_ ? sys_.scene().simulator.end_time : t0_ + static_cast<double>(n - n0_) * dt_;
}

double Simulator::step_from(std::uint64_t n) const {
  const double t_next = (n + 1 >= n_total_) ? sys_.scene().simulator.end_time : static_cast<double>(n + 1) * dt_;
  return t_next - time_at(n);
}

std::optional<Instability> Simulator::step() {
  const double h = step_from(n_);
  try {
    integrator_->step(sys_, h);
  } catch (const IntegratorFailure& e) {
    ++n_;
    return Instability{time(), -1, e.what()};
  }
  ++n_;
  // Non-finite values (checked by the force sweep): the first offending particle in memory, reported by its
  // scene number like every particle below.
  const ForceOutput& f = sys_.forces();
  auto user = [this](std::int64_t k) { return k < 0 ? k : static_cast<std::int64_t>(sys_.user_id(static_cast<std::size_t>(k))); };
  if (f.nonfinite_particle >= 0) return Instability{time(), user(f.nonfinite_particle), "non-finite position, velocity or force"};
  const double limit = sys_.scene().simulator.instability.max_overlap_fraction;
  if (f.max_overlap_ratio > limit) {
    std::ostringstream o;
    o << "overlap of " << f.max_overlap_ratio << " of the smaller radius exceeds the limit " << limit;
    return Instability{time(), user(f.max_overlap_particle), o.str()};
  }
  return std::nullopt;
}

std::optional<Instability> Simulator::check_energy() const {
  if (!sys_.scene().simulator.energy_balance) return std::nullopt;  // nothing booked to check
  const Energies e = sys_.energies();
  const double e0 = sys_.initial_energy();
  const double ref = std::max(e0 + std::fabs(e.external_work) + e.dissipated, 1e-300);
  const double growth = sys_.scene().simulator.instability.energy_growth;
  const double excess = e.excess(e0);
  if (!(excess > growth * ref)) return std::nullopt;
  // Name the particle with the largest kinetic energy.
  const State& s = sys_.state();
  std::int64_t who = -1;
  double best = -1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!s.active[i]) continue;
    const double k = sys_.props().mass[i] * norm2(s.v[i]);
    if (k > best) { best = k; who = static_cast<std::int64_t>(sys_.user_id(i)); }
  }
  std::ostringstream o;
  o.precision(4);
  o << "energy grew by " << excess << " J beyond the initial energy plus the work done (" << growth
    << " x reference " << ref << " J allowed)";
  return Instability{time(), who, o.str()};
}

namespace {
std::string format_duration(double s) {
  char buf[32];
  if (s < 120) std::snprintf(buf, sizeof buf, "%.0f s", s);
  else if (s < 7200) std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  else std::snprintf(buf, sizeof buf, "%.1f h", s / 3600);
  return buf;
}
}  // namespace

RunSummary Simulator::run(ResultWriter* writer, const RunOptions& opts) {
  using clock = std::chrono::steady_clock;
  const SimulatorSettings& st = sys_.scene().simulator;
  const double end = st.end_time;
  // Save times k * saving_step, k = 0..K, plus the end time if it is not one of them; a continued run starts
  // with the first save time after its start (that state is already in the file).
  const double qs = end / st.saving_step;
  const std::uint64_t k_last = static_cast<std::uint64_t>(std::floor(qs + 1e-9 * std::max(1.0, qs)));
  std::uint64_t k_next = 0;
  const double eps = 1e-9 * dt_;
  double write_seconds = 0, paused_seconds = 0;
  const bool resumed = n_ > 0;
  std::uint64_t last_saved_step = resumed ? n_ : std::numeric_limits<std::uint64_t>::max();
  auto save = [&] {
    if (!writer || last_saved_step == n_) return;
    last_saved_step = n_;
    const auto t0 = clock::now();
    writer->append(time(), sys_);
    write_seconds += std::chrono::duration<double>(clock::now() - t0).count();
  };
  auto due = [&] {
    bool any = false;
    while (k_next <= k_last && time() >= static_cast<double>(k_next) * st.saving_step - eps) { ++k_next; any = true; }
    return any;
  };
  // whether a save will be due after step n (due() without its bookkeeping)
  auto due_at = [&](std::uint64_t n) {
    return k_next <= k_last && time_at(n) >= static_cast<double>(k_next) * st.saving_step - eps;
  };
  RunSummary r;
  r.status = "completed";
  if (due() && !resumed) save();
  if (recorder_ && !resumed) recorder_->observe(sys_, time());  // contacts closed at the start
  write_seconds = 0;  // the initial save came before the loop's clock starts: not to be subtracted from it
  const auto start = clock::now();
  const std::uint64_t n_start = n_;  // a continued run's rate counts its own steps
  auto last_print = start, last_key = start, last_poll = start;
  const bool interactive = opts.pause_toggles || opts.key_pressed || opts.progress;
  bool printed = false;
  int toggles_seen = opts.pause_toggles ? opts.pause_toggles->load() : 0;
  auto toggle_requested = [&](clock::time_point now) {
    bool t = false;
    if (opts.pause_toggles) {
      const int v = opts.pause_toggles->load();
      if (v != toggles_seen) { toggles_seen = v; t = true; }
    }
    if (opts.key_pressed && now - last_key > std::chrono::milliseconds(100)) {
      last_key = now;
      t = opts.key_pressed() || t;
    }
    return t;
  };
  auto stopping = [&] { return opts.stop && opts.stop->load(); };
  // Paused: a snapshot of the current state, then wait for the next toggle (or a stop).
  auto pause = [&] {
    const auto p0 = clock::now();
    if (printed) { std::fprintf(stderr, "\r%100s\r", ""); printed = false; }
    std::string snap;
    if (!opts.snapshot_prefix.empty()) {
      snap = opts.snapshot_prefix + ".snapshot-" + std::to_string(n_) + ".h5";
      write_snapshot(snap, "paused");
    }
    if (opts.on_snapshot) opts.on_snapshot(snap);
    while (!stopping() && !toggle_requested(clock::now())) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    paused_seconds += std::chrono::duration<double>(clock::now() - p0).count();
  };
  // A step whose end nothing reads (no save, energy check or collision record is due after it, no stop was asked
  // for, and the terminal was polled less than 100 ms ago) is promised to the integrator, which may then begin the
  // next step inside it (Integrator::promise_next): the state is read after the steps that are not promised. A stop
  // asked for during a promised step is taken after the next one (which is not promised); an instability found by a
  // promised step's checks is reported from the settled state.
  bool mid_step = false;
  while (!finished()) {
    if (!mid_step && stopping()) { r.status = "stopped"; save(); break; }
    bool promise = n_ + 1 < n_total_ && !recorder_ && !stopping() && (n_ + 1) % 64 != 0 && !due_at(n_ + 1);
    if (promise && interactive) promise = clock::now() - last_poll < std::chrono::milliseconds(100);
    integrator_->promise_next(promise ? step_from(n_ + 1) : 0.0);
    std::optional<Instability> bad = step();
    mid_step = integrator_->in_step();
    if (mid_step) {
      if (!bad) continue;
      integrator_->settle(sys_);
      mid_step = false;
    }
    const bool saving = due() || finished();
    if (!bad && (saving || n_ % 64 == 0)) bad = check_energy();
    if (bad) { r.status = "unstable"; r.message = bad->message(); break; }
    if (saving) save();
    if (recorder_) {
      recorder_->observe(sys_, time());
      write_collisions(writer, false);
    }
    if (interactive) {
      const auto now = clock::now();
      last_poll = now;
      if (toggle_requested(now) && !finished()) pause();
      if (opts.progress && now - last_print > std::chrono::milliseconds(500)) {
        last_print = now;
        const double el = std::chrono::duration<double>(now - start).count() - paused_seconds;
        const double rate = el > 0 ? (n_ - n_start) / el : 0;
        const double eta = rate > 0 ? (n_total_ - n_) / rate : 0;
        std::fprintf(stderr, "\r  t = %.4e / %.4e s  (%5.1f %%)  %.3g steps/s  ETA %s     ", time(), end,
                     100.0 * time() / end, rate, format_duration(eta).c_str());
        printed = true;
      }
    }
  }
  if (printed) std::fprintf(stderr, "\r%100s\r", "");
  r.wall_time = std::chrono::duration<double>(clock::now() - start).count() - write_seconds - paused_seconds;
  r.steps = n_;
  r.final_time = time();
  r.neighbor_rebuilds = sys_.rebuilds();
  r.rhs_evaluations = integrator_->force_evaluations();
  r.rejected_steps = integrator_->rejected_steps();
  if (writer) {
    write_collisions(writer, true);
    if (r.status == "unstable") writer->finish(r);
    else {
      const RunCheckpoint c = checkpoint(writer->collision_rows());
      writer->finish(r, &c, &sys_);
    }
  }
  return r;
}

}  // namespace arkdem
