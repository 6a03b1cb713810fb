// arkdem command line: parse, call the library, report. Exit codes: 0 success, 1 I/O or internal error,
// 2 bad input (nothing is run, no result file), 3 the run became unstable, 130/143 stopped by SIGINT/SIGTERM.
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <nlohmann/json.hpp>
#include <omp.h>

#ifdef ARKDEM_HAVE_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only
#include <mpi.h>
#endif

#include "arkdem/analysis/critical_step.hpp"
#include "arkdem/analysis/eigen.hpp"
#include "arkdem/default_scene.hpp"
#include "arkdem/integrators/methods.hpp"
#include "arkdem/scene_json.hpp"
#include "arkdem/simulator.hpp"
#include "arkdem/timestep.hpp"
#include "arkdem/version.hpp"

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
std::atomic<int> g_pause{0};  // SIGUSR1 count: each one toggles the pause
extern "C" void on_signal(int sig) {
  g_signal.store(sig);
  g_stop.store(true);
}
extern "C" void on_pause_signal(int) { g_pause.fetch_add(1); }

arkdem::Scene load(const std::string& scene_path, const std::string& integrator) {
  if (scene_path == "default") return arkdem::parse_scene(arkdem::kDefaultSceneJson, "<default scene>", integrator);
  return arkdem::load_scene_file(scene_path, integrator);
}

// The terminal's keys without Enter and without echo while a run is live; restored when the run ends.
class TerminalKeys {
 public:
  TerminalKeys() {
    if (!isatty(STDIN_FILENO) || tcgetattr(STDIN_FILENO, &saved_) != 0) return;
    termios raw = saved_;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    active_ = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
  }
  ~TerminalKeys() { if (active_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_); }
  bool active() const { return active_; }
  // True if 'p' was typed since the last call (other keys are ignored).
  bool pause_pressed() const {
    bool p = false;
    pollfd fd{STDIN_FILENO, POLLIN, 0};
    while (poll(&fd, 1, 0) > 0 && (fd.revents & POLLIN)) {
      char c = 0;
      if (read(STDIN_FILENO, &c, 1) != 1) break;
      if (c == 'p' || c == 'P') p = true;
    }
    return p;
  }

 private:
  termios saved_{};
  bool active_ = false;
};

std::string snapshot_prefix(const std::string& out) {
  const std::filesystem::path p(out);
  return p.extension() == ".h5" ? std::filesystem::path(p).replace_extension().string() : out;
}

// Runs a prepared simulator into its writer and reports; shared by a new run and a continued one.
int execute(arkdem::Simulator& sim, arkdem::ResultWriter& writer, const std::string& out, bool quiet,
            const char* what) {
  const arkdem::Scene& sc = sim.system().scene();
  arkdem::RunOptions opts;
  opts.progress = !quiet && isatty(STDERR_FILENO);
  opts.stop = &g_stop;
  opts.pause_toggles = &g_pause;
  opts.snapshot_prefix = snapshot_prefix(out);
  opts.on_snapshot = [&](const std::string& path) {
    std::fprintf(stderr, "paused at t = %.6e s (step %llu); snapshot %s; %s resumes\n", sim.time(),
                 static_cast<unsigned long long>(sim.steps_done()), path.c_str(),
                 opts.key_pressed ? "p or SIGUSR1" : "SIGUSR1");
  };
  std::optional<TerminalKeys> keys;
  if (opts.progress) {
    keys.emplace();
    if (keys->active()) opts.key_pressed = [&keys] { return keys->pause_pressed(); };
  }
  const auto& sys = sim.system();
  if (!quiet) {
    const std::string order = sys.reorder_every() > 0
                                  ? "re-ordered by cell every " + std::to_string(sys.reorder_every()) + " rebuilds"
                                  : "in scene order";
    std::printf("arkdem %s: %s%zu particles (%s), %zu walls, %s%s, dt = %.4e s, %llu steps to t = %.4e s, skin %.4g m, "
                "%d thread(s), contact kernel %d lane(s)%s\n", arkdem::kVersion, what, sys.state().size(), order.c_str(),
                sc.walls.size(), sc.simulator.integrator.name.c_str(), sc.simulator.integrator.adaptive ? " (adaptive)" : "",
                sim.step_size(), static_cast<unsigned long long>(sim.total_steps() - sim.steps_done()),
                sc.simulator.end_time, sys.skin(), omp_get_max_threads(), sys.kernel_lanes(),
                opts.key_pressed ? "; p pauses" : "");
    std::fflush(stdout);
  }
  const std::uint64_t steps_before = sim.steps_done();
  const arkdem::RunSummary r = sim.run(&writer, opts);
  keys.reset();
  const double steps_now = static_cast<double>(r.steps - steps_before);
  const arkdem::Energies e = sys.energies();
  if (!quiet || r.status != "completed") {
    std::printf("status: %s%s%s\n", r.status.c_str(), r.message.empty() ? "" : ": ", r.message.c_str());
    std::printf("steps: %llu  simulated: %.6e s  loop wall time: %.3f s  (%.3g particle-steps/s)\n",
                static_cast<unsigned long long>(r.steps), r.final_time, r.wall_time,
                r.wall_time > 0 ? steps_now * double(sys.state().size()) / r.wall_time : 0.0);
    std::size_t active = 0;
    for (auto a : sys.state().active) active += a;
    std::printf("active particles: %zu of %zu  contacts at end: %zu (%.4f particle contacts per particle)  neighbour"
                " rebuilds: %llu  force evaluations: %llu  rejected steps: %llu\n", active, sys.state().size(),
                sys.forces().touching, 2.0 * sys.forces().touching_pairs / std::max<std::size_t>(1, active),
                static_cast<unsigned long long>(r.neighbor_rebuilds), static_cast<unsigned long long>(r.rhs_evaluations),
                static_cast<unsigned long long>(r.rejected_steps));
    if (sys.scene().simulator.energy_balance)
      std::printf("energy [J]: kinetic %.6e  rotational %.6e  elastic %.6e  dissipated %.6e  external work %.6e\n",
                  e.kinetic_translational, e.kinetic_rotational, e.elastic, e.dissipated, e.external_work);
    else
      std::printf("energy [J]: kinetic %.6e  rotational %.6e  external work %.6e  (elastic and dissipated not booked:"
                  " energy_balance false)\n", e.kinetic_translational, e.kinetic_rotational, e.external_work);
    if (sim.collisions())
      std::printf("collisions recorded: %llu (%llu rows)\n", static_cast<unsigned long long>(sim.collisions()->recorded()),
                  static_cast<unsigned long long>(writer.collision_rows()));
    std::printf("result: %s (%zu time points; ParaView: %s)\n", out.c_str(), writer.saved(), writer.xdmf_path().c_str());
  }
  if (r.status == "unstable") return 3;
  if (r.status == "stopped") return 128 + g_signal.load();
  return 0;
}

int cmd_run(const std::string& scene_path, const std::string& out, const std::string& integrator, int threads,
            bool quiet, bool overwrite) {
  arkdem::Scene scene = load(scene_path, integrator);
  if (std::filesystem::exists(out) && !overwrite) {
    std::cerr << out << ": the result file exists; pass --overwrite to replace it\n";
    return 2;
  }
  if (threads > 0) omp_set_num_threads(threads);
  arkdem::Simulator sim(std::move(scene));
  const std::string origin = scene_path == "default" ? "" : std::filesystem::absolute(scene_path).string();
  arkdem::ResultWriter writer(out, sim.system(), sim.system().scene().simulator.integrator.name, sim.step_size(),
                              origin);
  return execute(sim, writer, out, quiet, "");
}

// `run --continue RESULT --end-time T`: the scene, state and integrator state come from the file's checkpoint.
int cmd_continue(const std::string& result, double end_time, int threads, bool quiet) {
  arkdem::StoredRun stored;
  try {
    stored = arkdem::read_stored_run(result);
  } catch (const std::runtime_error& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
  if (!stored.has_checkpoint) {
    std::cerr << result << ": has no /checkpoint to continue from (status '" << stored.status
              << "': a run that became unstable is not continued)\n";
    return 2;
  }
  if (!(end_time > stored.checkpoint.time)) {
    std::cerr << result << ": --end-time " << end_time << " must exceed the time the run reached ("
              << stored.checkpoint.time << " s)\n";
    return 2;
  }
  const std::string origin = stored.scene_origin.empty() ? result + " (scene_json)" : stored.scene_origin;
  arkdem::Scene scene = arkdem::parse_scene(stored.scene_json, origin, stored.integrator);
  scene.simulator.end_time = end_time;
  if (threads > 0) omp_set_num_threads(threads);
  std::optional<arkdem::Simulator> sim_slot;
  try {
    sim_slot.emplace(std::move(scene), stored.checkpoint);
  } catch (const std::runtime_error& e) {  // the checkpoint does not fit its own scene: a damaged file
    std::cerr << result << ": " << e.what() << "\n";
    return 2;
  }
  arkdem::Simulator& sim = *sim_slot;
  arkdem::ResultWriter writer(arkdem::ResultWriter::Continue{}, result, sim.system(), end_time);
  char what[96];
  std::snprintf(what, sizeof what, "continuing from t = %.6e s, ", stored.checkpoint.time);
  return execute(sim, writer, result, quiet, what);
}

// The eigenvalue estimate and every method's predicted critical step (bound on the imaginary axis / w_max).
nlohmann::json eigen_json(const arkdem::Scene& scene) {
  const arkdem::DemSystem sys{arkdem::Scene(scene)};
  const arkdem::EigenReport e = arkdem::max_frequency(sys);
  nlohmann::json methods = nlohmann::json::array();
  for (const auto& m : arkdem::describe_methods())
    methods.push_back({{"method", m.name}, {"bound_imaginary", m.bounds.imaginary},
                       {"predicted_dt_critical", e.omega_max > 0 ? m.bounds.imaginary / e.omega_max : 0.0}});
  return {{"omega_max", e.omega_max}, {"dofs", e.dofs}, {"contacts", e.contacts}, {"wall_contacts", e.wall_contacts},
          {"bonds", e.bonds}, {"rotation", e.rotation}, {"solver", e.solver}, {"seconds", e.seconds},
          {"methods", methods}};
}

int cmd_timestep(const std::string& scene_path, bool as_json, bool eigen) {
  const arkdem::Scene scene = load(scene_path, "");
  const arkdem::TimestepReport t = arkdem::recommend_timestep(scene);
  const nlohmann::json ej = eigen ? eigen_json(scene) : nlohmann::json();
  const bool bonded = t.bond >= 0;
  const char* rule = bonded ? "0.1 min(T_Rayleigh, T_bond)" : "T_Rayleigh over active particles (no bonds)";
  if (as_json) {
    nlohmann::json j{{"t_rayleigh", t.t_rayleigh},
                     {"rayleigh_particle", t.rayleigh_particle},
                     {"recommended", t.recommended},
                     {"rule", rule},
                     {"scene_step", t.scene_step},
                     {"scene_step_over_t_rayleigh", t.scene_step / t.t_rayleigh},
                     {"scene_step_over_recommended", t.scene_step / t.recommended}};
    if (bonded) {
      j["t_bond"] = t.t_bond;
      j["bond"] = t.bond;
      j["bond_particles"] = {scene.bonds[t.bond].i, scene.bonds[t.bond].j};
      j["bond_m_min"] = t.bond_m_min;
      j["bond_k_max"] = t.bond_k_max;
      j["scene_step_over_t_bond"] = t.scene_step / t.t_bond;
    }
    if (eigen) j["eigen"] = ej;
    std::cout << j.dump(2) << "\n";
  } else {
    const auto& p = scene.particles[t.rayleigh_particle];
    std::printf("T_Rayleigh      %.6e s  (set by particle %lld: radius %.4g m, material '%s')\n", t.t_rayleigh,
                static_cast<long long>(t.rayleigh_particle), p.radius, scene.materials[p.material].name.c_str());
    if (bonded) {
      const auto& b = scene.bonds[t.bond];
      std::printf("T_bond          %.6e s  (set by bond %lld between particles %u and %u: m_min %.4e kg, K_b,max %.4e N/m)\n",
                  t.t_bond, static_cast<long long>(t.bond), b.i, b.j, t.bond_m_min, t.bond_k_max);
    }
    std::printf("recommended     %.6e s  (seed rule: %s)\n", t.recommended, rule);
    std::printf("scene step      %.6e s  = %.4f T_Rayleigh = %.4f x recommended\n", t.scene_step,
                t.scene_step / t.t_rayleigh, t.scene_step / t.recommended);
    if (eigen) {
      std::printf("\nlargest natural frequency of the initial contact and bond network (O'Sullivan & Bray):\n");
      std::printf("w_max           %.6e rad/s  (%zu degrees of freedom%s, %zu contacts, %zu wall contacts, %zu bonds;"
                  " %s, %.2f s)\n",
                  ej["omega_max"].get<double>(), ej["dofs"].get<std::size_t>(),
                  ej["rotation"].get<bool>() ? " with rotation" : "", ej["contacts"].get<std::size_t>(),
                  ej["wall_contacts"].get<std::size_t>(), ej["bonds"].get<std::size_t>(),
                  ej["solver"].get<std::string>().c_str(), ej["seconds"].get<double>());
      if (ej["omega_max"].get<double>() <= 0) {
        std::printf("no stiffness in the initial state (no closed contact or intact bond): no eigenvalue prediction\n");
        return 0;
      }
      std::printf("%-32s %10s %14s %12s\n", "method", "bound h*w", "dt_crit [s]", "/T_Rayleigh");
      for (const auto& m : ej["methods"]) {
        if (m["bound_imaginary"].get<double>() <= 0) continue;
        std::printf("%-32s %10.4f %14.6e %12.4f\n", m["method"].get<std::string>().c_str(),
                    m["bound_imaginary"].get<double>(), m["predicted_dt_critical"].get<double>(),
                    m["predicted_dt_critical"].get<double>() / t.t_rayleigh);
      }
    }
  }
  return 0;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a <= s.size()) {
    const std::size_t b = std::min(s.find(',', a), s.size());
    if (b > a) out.push_back(s.substr(a, b - a));
    a = b + 1;
  }
  return out;
}

int cmd_critical_step(const std::string& scene_path, const std::string& methods_arg, double horizon, double precision,
                      double growth, bool as_json) {
  const arkdem::Scene scene = load(scene_path, "");
  const std::vector<std::string> methods = split(methods_arg);
  const auto known = arkdem::all_method_names();
  for (const auto& m : methods)
    if (std::find(known.begin(), known.end(), m) == known.end())
      throw arkdem::SceneError("--methods: unknown method '" + m + "' (see 'arkdem methods')");
  if (methods.empty()) throw arkdem::SceneError("--methods: give at least one method");
  arkdem::CriticalStepOptions o;
  o.horizon = horizon;
  o.precision = precision;
  o.growth = growth;
  // Under mpirun the methods are dealt out over the ranks (method k to rank k mod size); rank 0 gathers and prints.
  int rank = 0, size = 1;
#ifdef ARKDEM_HAVE_MPI
  int mpi_on = 0;
  MPI_Initialized(&mpi_on);
  if (mpi_on) { MPI_Comm_rank(MPI_COMM_WORLD, &rank); MPI_Comm_size(MPI_COMM_WORLD, &size); }
#endif
  const auto mine = [&](std::size_t k) { return static_cast<int>(k % static_cast<std::size_t>(size)) == rank; };
  const arkdem::CriticalStepStudy st = arkdem::critical_step_study(scene, methods, o, mine);
  const double h = horizon > 0 ? horizon : scene.simulator.end_time;
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t k = 0; k < st.rows.size(); ++k) {
    const auto& r = st.rows[k];
    if (!mine(k)) { rows.push_back(nullptr); continue; }
    nlohmann::json j{{"method", r.measured.method}, {"dt_critical", r.measured.dt_critical},
                     {"dt_unstable", r.measured.dt_unstable}, {"runs", r.measured.runs},
                     {"verdict", r.measured.verdict}, {"bound_imaginary", r.bound}, {"predicted", r.predicted},
                     {"over_t_rayleigh", r.measured.dt_critical / r.t_rayleigh}};
    j["over_t_bond"] = std::isfinite(r.t_bond) ? nlohmann::json(r.measured.dt_critical / r.t_bond) : nlohmann::json();
    j["over_sqrt_m_over_k"] = r.sqrt_m_over_k > 0 ? nlohmann::json(r.measured.dt_critical / r.sqrt_m_over_k) : nlohmann::json();
    j["measured_over_predicted"] = r.predicted > 0 ? nlohmann::json(r.measured.dt_critical / r.predicted) : nlohmann::json();
    rows.push_back(j);
  }
#ifdef ARKDEM_HAVE_MPI
  if (size > 1) {  // gather every rank's rows (as JSON text) on rank 0
    const std::string mine_text = rows.dump();
    const int len = static_cast<int>(mine_text.size());
    std::vector<int> lens(size), offs(size);
    MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::string all;
    if (rank == 0) {
      int total = 0;
      for (int q = 0; q < size; ++q) { offs[q] = total; total += lens[q]; }
      all.resize(total);
    }
    MPI_Gatherv(mine_text.data(), len, MPI_CHAR, all.data(), lens.data(), offs.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
    if (rank != 0) return 0;
    for (int q = 1; q < size; ++q) {
      const nlohmann::json theirs = nlohmann::json::parse(all.substr(offs[q], lens[q]));
      for (std::size_t k = 0; k < rows.size(); ++k)
        if (static_cast<int>(k % size) == q) rows[k] = theirs[k];
    }
  }
#endif
  if (as_json) {
    nlohmann::json j{{"scene", scene_path}, {"horizon", h}, {"precision", precision}, {"omega_max", st.omega_max},
                     {"eigen_solver", st.eigen_solver}, {"dofs", st.dofs}, {"methods", rows}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("critical steps over a horizon of %.4e s (precision %.3g), w_max = %.6e rad/s (%zu dofs, %s)\n", h,
              precision, st.omega_max, st.dofs, st.eigen_solver.c_str());
  std::printf("%-30s %13s %11s %10s %10s %13s %10s %5s\n", "method", "dt_crit [s]", "/T_Rayleigh", "/T_bond",
              "/sqrt(m/k)", "predicted [s]", "meas/pred", "runs");
  auto num = [](const nlohmann::json& v, const char* f) {
    char b[32];
    if (v.is_null()) std::snprintf(b, sizeof b, "%s", "-"); else std::snprintf(b, sizeof b, f, v.get<double>());
    return std::string(b);
  };
  for (const auto& r : rows)
    std::printf("%-30s %13.6e %11.4f %10s %10s %13.6e %10s %5d\n", r["method"].get<std::string>().c_str(),
                r["dt_critical"].get<double>(), r["over_t_rayleigh"].get<double>(), num(r["over_t_bond"], "%.4f").c_str(),
                num(r["over_sqrt_m_over_k"], "%.4f").c_str(), r["predicted"].get<double>(),
                num(r["measured_over_predicted"], "%.4f").c_str(), r["runs"].get<int>());
  return 0;
}

int cmd_methods(bool as_json) {
  const auto all = arkdem::describe_methods();
  if (as_json) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& m : all)
      j.push_back({{"name", m.name}, {"stages", m.stages}, {"order", m.order}, {"embedded_order", m.embedded_order},
                   {"fsal", m.fsal}, {"imaginary_axis_bound", m.bounds.imaginary},
                   {"negative_real_axis_bound", m.bounds.negative_real}, {"note", m.note}});
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("%-30s %6s %5s %5s %5s %10s %10s %10s  %s\n", "method", "stages", "order", "emb.", "FSAL",
              "imag.axis", "real.axis", "imag/stage", "note");
  for (const auto& m : all)
    std::printf("%-30s %6d %5d %5s %5s %10.4f %10.4f %10.4f  %s\n", m.name.c_str(), m.stages, m.order,
                m.embedded_order ? std::to_string(m.embedded_order).c_str() : "-", m.fsal ? "yes" : "no",
                m.bounds.imaginary, m.bounds.negative_real, m.bounds.imaginary / m.stages, m.note.c_str());
  std::printf("\nBounds: largest h*w (undamped oscillation, imaginary axis) and h*lambda (pure damping, negative real\n"
              "axis) with |R| <= 1, computed from each method's stability polynomial (Verlet: its one-step map).\n"
              "imag/stage: the imaginary bound per force evaluation. 0 = unstable for every step.\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"arkdem: discrete element method for spheres, for time-integration research"};
  app.set_version_flag("--version", std::string(arkdem::kVersion));
  app.require_subcommand(1);

  std::string scene_path, out, integrator;
  int threads = 0;
  bool quiet = false, overwrite = false, as_json = false;

  std::string continue_path;
  double end_time = 0;
  auto* run = app.add_subcommand("run", "Run a scene and write an HDF5 result file (or continue one)");
  run->add_option("scene", scene_path, "Scene file (JSON), or 'default' for the embedded default scene");
  run->add_option("-o,--output", out, "Result file (HDF5)");
  run->add_option("--continue", continue_path, "Continue this result file from its checkpoint (needs --end-time)");
  run->add_option("--end-time", end_time, "With --continue: the new end time, s")->check(CLI::PositiveNumber);
  run->add_option("--integrator", integrator, "Override simulator.integrator (verlet, leapfrog, arkode:TABLE; see 'methods')");
  run->add_option("--threads", threads, "OpenMP threads (default: OMP_NUM_THREADS or all cores)")->check(CLI::PositiveNumber);
  run->add_flag("--quiet", quiet, "Print nothing unless the run fails");
  run->add_flag("--overwrite", overwrite, "Replace an existing result file");

  bool eigen = false;
  auto* ts = app.add_subcommand("timestep", "Rayleigh time and the recommended step of a scene");
  ts->add_option("scene", scene_path, "Scene file (JSON), or 'default'")->required();
  ts->add_flag("--json", as_json, "Print one JSON object");
  ts->add_flag("--eigen", eigen, "Also the largest natural frequency and every method's predicted critical step");

  std::string methods_arg = "verlet,arkode:RK4";
  double horizon = 0, precision = 0.01;
  auto* study = app.add_subcommand("study", "Studies on a scene");
  study->require_subcommand(1);
  auto* cs = study->add_subcommand("critical-step", "Measured critical step per method (bracketing and bisection)");
  cs->add_option("scene", scene_path, "Scene file (JSON), or 'default'")->required();
  cs->add_option("--methods", methods_arg, "Comma-separated methods (default verlet,arkode:RK4; see 'methods')");
  cs->add_option("--horizon", horizon, "Physical time of each trial run, s (default: the scene's end time)")
      ->check(CLI::PositiveNumber);
  cs->add_option("--precision", precision, "Relative width of the final bracket (default 0.01)")
      ->check(CLI::Range(1e-6, 0.5));
  double growth = 1e3;
  cs->add_option("--growth", growth, "Energy growth, in units of the perturbation energy, that counts as unstable "
                                     "(default 1000)")->check(CLI::PositiveNumber);
  cs->add_option("--threads", threads, "OpenMP threads across methods")->check(CLI::PositiveNumber);
  cs->add_flag("--json", as_json, "Print one JSON object");

  auto* me = app.add_subcommand("methods", "List the integrators with order, stages and stability bounds");
  me->add_flag("--json", as_json, "Print one JSON array");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (*run) {
      // Installed before anything is loaded: a signal that comes early is acted on at the first step.
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      std::signal(SIGUSR1, on_pause_signal);
      if (!continue_path.empty()) {
        if (!scene_path.empty() || !out.empty() || !integrator.empty()) {
          std::cerr << "run --continue RESULT: takes no scene, --output or --integrator (the result file has them)\n";
          return 2;
        }
        if (end_time <= 0) { std::cerr << "run --continue RESULT: needs --end-time T\n"; return 2; }
        return cmd_continue(continue_path, end_time, threads, quiet);
      }
      if (scene_path.empty() || out.empty()) {
        std::cerr << "run: needs a scene and -o RESULT (or --continue RESULT --end-time T)\n";
        return 2;
      }
      if (end_time > 0) { std::cerr << "run: --end-time goes with --continue (a scene sets its own end time)\n"; return 2; }
      return cmd_run(scene_path, out, integrator, threads, quiet, overwrite);
    }
    if (*ts) return cmd_timestep(scene_path, as_json, eigen);
    if (*cs) {
      if (threads > 0) omp_set_num_threads(threads);
#ifdef ARKDEM_HAVE_MPI
      // Only when started by mpirun (Open MPI sets OMPI_COMM_WORLD_SIZE): a plain run never touches MPI.
      const bool under_mpirun = std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr;
      if (under_mpirun) MPI_Init(&argc, &argv);
      int code = 0;
      try {
        code = cmd_critical_step(scene_path, methods_arg, horizon, precision, growth, as_json);
      } catch (...) {
        if (under_mpirun) MPI_Abort(MPI_COMM_WORLD, 1);
        throw;
      }
      if (under_mpirun) MPI_Finalize();
      return code;
#else
      return cmd_critical_step(scene_path, methods_arg, horizon, precision, growth, as_json);
#endif
    }
    if (*me) return cmd_methods(as_json);
  } catch (const arkdem::SceneError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
