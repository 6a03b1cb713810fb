// Run control through a child process: SIGINT and SIGTERM stop correctly (exit 130 / 143, status "stopped", the
// state at the stop saved as the last time point, a checkpoint to continue from); SIGUSR1 pauses with a snapshot
// and resumes; after kill -9 the .partial file is readable up to its last save; `run --continue` end to end and
// its bad input; every XDMF reference points at an existing dataset of the right shape.
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "cli_support.hpp"
#include "support/h5.hpp"

using namespace arkdem::cli_test;
using namespace arkdem::test;

namespace {

using namespace std::chrono_literals;

// arkdem run SCENE -o OUT --quiet in a child process, output to LOG, stdin from /dev/null.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = open("/dev/null", O_RDONLY);
    dup2(fd, 1); dup2(fd, 2); dup2(in, 0);
    std::vector<char*> argv{const_cast<char*>(ARKDEM_EXE)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(ARKDEM_EXE, argv.data());
    _exit(127);
  }
  return pid;
}

// Exit code of the child (128 + signal if it was killed), or -1 after the timeout (the child is then killed).
int wait_exit(pid_t pid, std::chrono::seconds timeout = 60s) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (std::chrono::steady_clock::now() < until) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(20ms);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

bool alive(pid_t pid) { int st = 0; return waitpid(pid, &st, WNOHANG) == 0; }

template <class Pred>
bool wait_for(Pred pred, std::chrono::seconds timeout = 30s) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The long settling scene (1000 spheres, 100 s of simulated time, collisions saved): always interrupted.
std::string long_scene() { return std::string(ARKDEM_TEST_DATA) + "/long_settling.json"; }

struct Stored {
  std::string status;
  long long steps = 0;
  double final_time = 0;
  std::vector<double> time;
  bool checkpoint = false;
};
Stored read_stored(const std::string& path) {
  Stored s;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << path;
  if (f < 0) return s;
  s.status = read_string(f, "run/status");
  s.steps = static_cast<long long>(read_all<long long>(f, "run/steps", H5T_NATIVE_LLONG).at(0));
  s.final_time = read_doubles(f, "run/final_time").at(0);
  s.time = read_doubles(f, "time");
  s.checkpoint = H5Lexists(f, "checkpoint", H5P_DEFAULT) > 0;
  H5Fclose(f);
  return s;
}

class RunControl : public Cli {
 protected:
  void SetUp() override {
    Cli::SetUp();
    setenv("HDF5_USE_FILE_LOCKING", "FALSE", 1);  // read files another process may still hold
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  std::string out() const { return (dir / "run.h5").string(); }
  std::string log() const { return (dir / "run.log").string(); }
  pid_t start_long() { return spawn({"run", long_scene(), "-o", out(), "--quiet", "--threads", "1"}, log()); }
  void wait_running() {
    ASSERT_TRUE(wait_for([&] { return fs::exists(out() + ".partial"); })) << slurp(log());
    std::this_thread::sleep_for(700ms);
  }
  std::vector<fs::path> snapshots() const {
    std::vector<fs::path> v;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().filename().string().rfind("run.snapshot-", 0) == 0 && e.path().extension() == ".h5") v.push_back(e.path());
    return v;
  }
  void expect_stopped(int code, int expected) {
    EXPECT_EQ(code, expected) << slurp(log());
    ASSERT_TRUE(fs::exists(out())) << slurp(log());
    EXPECT_FALSE(fs::exists(out() + ".partial"));
    const Stored s = read_stored(out());
    EXPECT_EQ(s.status, "stopped");
    EXPECT_GT(s.steps, 0);
    ASSERT_FALSE(s.time.empty());
    EXPECT_EQ(s.time.back(), s.final_time) << "the state at the stop is the last time point";
    EXPECT_TRUE(s.checkpoint);
    EXPECT_TRUE(fs::exists(dir / "run.xdmf"));
  }
};

}  // namespace

TEST_F(RunControl, SigintStopsCorrectlyAndTheRunContinues) {
  const pid_t pid = start_long();
  wait_running();
  kill(pid, SIGINT);
  expect_stopped(wait_exit(pid), 130);
  const Stored s = read_stored(out());
  char end[32];
  std::snprintf(end, sizeof end, "%.17g", s.final_time + 0.01);
  const Result r = run("run --continue " + out() + " --end-time " + end);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("continuing from t = "), std::string::npos) << r.output;
  const Stored c = read_stored(out());
  EXPECT_EQ(c.status, "completed");
  EXPECT_DOUBLE_EQ(c.final_time, std::stod(end));
  EXPECT_GT(c.steps, s.steps);
  EXPECT_EQ(c.time.back(), c.final_time);
  EXPECT_GT(c.time.size(), s.time.size());
  for (std::size_t k = 1; k < c.time.size(); ++k) EXPECT_GT(c.time[k], c.time[k - 1]) << k;
}

TEST_F(RunControl, SigtermStopsCorrectly) {
  const pid_t pid = start_long();
  wait_running();
  kill(pid, SIGTERM);
  expect_stopped(wait_exit(pid), 143);
}

TEST_F(RunControl, SigusrOnePausesWithASnapshot) {
  const pid_t pid = start_long();
  wait_running();
  kill(pid, SIGUSR1);
  ASSERT_TRUE(wait_for([&] { return !snapshots().empty(); })) << slurp(log());
  const fs::path snap = snapshots().front();
  EXPECT_TRUE(fs::exists(fs::path(snap).replace_extension(".xdmf")));
  const Stored sn = read_stored(snap.string());
  EXPECT_EQ(sn.status, "paused");
  EXPECT_EQ(sn.time.size(), 1u);
  EXPECT_TRUE(sn.checkpoint);
  std::this_thread::sleep_for(800ms);
  EXPECT_TRUE(alive(pid)) << "paused, not finished";
  kill(pid, SIGINT);  // a stop while paused: nothing was stepped since the snapshot
  expect_stopped(wait_exit(pid), 130);
  EXPECT_EQ(read_stored(out()).steps, sn.steps);
  EXPECT_NE(slurp(log()).find("paused at t = "), std::string::npos) << slurp(log());
}

TEST_F(RunControl, SigusrOneAgainResumes) {
  const pid_t pid = start_long();
  wait_running();
  kill(pid, SIGUSR1);
  ASSERT_TRUE(wait_for([&] { return !snapshots().empty(); })) << slurp(log());
  const Stored sn = read_stored(snapshots().front().string());
  kill(pid, SIGUSR1);
  std::this_thread::sleep_for(700ms);
  kill(pid, SIGINT);
  expect_stopped(wait_exit(pid), 130);
  EXPECT_GT(read_stored(out()).steps, sn.steps) << "stepping went on after the second SIGUSR1";
}

TEST_F(RunControl, KeyPTogglesThePauseOnATerminal) {
  // The run on a pseudo-terminal (so stdin and stderr are terminals and the live line is on): p pauses with a
  // snapshot, p again resumes.
  int master = -1;
  const pid_t pid = forkpty(&master, nullptr, nullptr, nullptr);
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl(ARKDEM_EXE, ARKDEM_EXE, "run", long_scene().c_str(), "-o", out().c_str(), "--threads", "1", nullptr);
    _exit(127);
  }
  std::string screen;
  auto drain = [&] {
    char buf[4096];
    pollfd fd{master, POLLIN, 0};
    while (poll(&fd, 1, 0) > 0 && (fd.revents & POLLIN)) {
      const ssize_t n = read(master, buf, sizeof buf);
      if (n <= 0) break;
      screen.append(buf, static_cast<std::size_t>(n));
    }
  };
  ASSERT_TRUE(wait_for([&] { drain(); return screen.find("p pauses") != std::string::npos; })) << screen;
  std::this_thread::sleep_for(500ms);
  ASSERT_EQ(::write(master, "p", 1), 1);
  ASSERT_TRUE(wait_for([&] { drain(); return !snapshots().empty(); })) << screen;
  const Stored sn = read_stored(snapshots().front().string());
  EXPECT_EQ(sn.status, "paused");
  ASSERT_TRUE(wait_for([&] { drain(); return screen.find("p or SIGUSR1 resumes") != std::string::npos; })) << screen;
  ASSERT_EQ(::write(master, "p", 1), 1);
  for (int k = 0; k < 35; ++k) { drain(); std::this_thread::sleep_for(20ms); }
  kill(pid, SIGINT);
  int code = -1;
  ASSERT_TRUE(wait_for([&] { drain(); int st = 0; if (waitpid(pid, &st, WNOHANG) != pid) return false;
                             code = WIFEXITED(st) ? WEXITSTATUS(st) : -1; return true; })) << screen;
  close(master);
  EXPECT_EQ(code, 130) << screen;
  EXPECT_GT(read_stored(out()).steps, sn.steps) << "stepping went on after the second p";
}

TEST_F(RunControl, KillNineLeavesAPartialFileReadableUpToItsLastSave) {
  // Durability by a flush after every saved time point (not SWMR: docs/results-format.md): killed at three moments,
  // the .partial file opens and every series holds the saved points, the last one finite.
  for (int k = 0; k < 3; ++k) {
    const pid_t pid = start_long();
    ASSERT_TRUE(wait_for([&] { return fs::exists(out() + ".partial"); })) << slurp(log());
    std::this_thread::sleep_for(std::chrono::milliseconds(400 + 450 * k));
    kill(pid, SIGKILL);
    EXPECT_EQ(wait_exit(pid), 128 + SIGKILL);
    EXPECT_FALSE(fs::exists(out()));
    const std::string partial = out() + ".partial";
    const hid_t f = H5Fopen(partial.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0) << "kill " << k;
    const std::vector<double> t = read_doubles(f, "time");
    ASSERT_GE(t.size(), 1u) << "kill " << k;
    const auto pos = dims_of(f, "particles/position");
    ASSERT_EQ(pos.size(), 3u);
    EXPECT_GE(pos[0], t.size());
    EXPECT_LE(pos[0], t.size() + 1) << "at most the point being written when the kill came";
    const std::vector<double> x = read_doubles(f, "particles/position");
    for (std::size_t i = (t.size() - 1) * 3000; i < t.size() * 3000; ++i) ASSERT_TRUE(std::isfinite(x[i])) << i;
    EXPECT_GE(read_int64s(f, "collisions/particle_a").size(), 0u);
    H5Fclose(f);
    fs::remove(partial);
  }
}

TEST_F(RunControl, ContinueBadInput) {
  Result r = run("run --continue " + (dir / "none.h5").string() + " --end-time 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("none.h5: no such result file"), std::string::npos) << r.output;
  r = run("run --continue " + out());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("needs --end-time"), std::string::npos) << r.output;
  const std::string scene = write("ok.json", valid().dump());
  r = run("run " + scene + " -o " + out() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run("run --continue " + out() + " --end-time 5e-4");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("must exceed the time the run reached"), std::string::npos) << r.output;
  r = run("run " + scene + " --continue " + out() + " --end-time 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("takes no scene"), std::string::npos) << r.output;
  r = run("run " + scene + " -o " + out() + " --overwrite --end-time 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--end-time goes with --continue"), std::string::npos) << r.output;
  // A checkpoint that does not fit its scene (here: its integrator renamed): refused, the file untouched.
  {
    const hid_t f = H5Fopen(out().c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t g = H5Gopen2(f, "checkpoint", H5P_DEFAULT);
    H5Adelete(g, "integrator");
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    const hid_t sp = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(g, "integrator", t, sp, H5P_DEFAULT, H5P_DEFAULT);
    const char* other = "arkode:RK4";
    H5Awrite(a, t, &other);
    H5Aclose(a); H5Sclose(sp); H5Tclose(t); H5Gclose(g); H5Fclose(f);
  }
  const auto before = fs::file_size(out());
  r = run("run --continue " + out() + " --end-time 1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("run.h5: checkpoint: written by integrator 'arkode:RK4'"), std::string::npos) << r.output;
  EXPECT_EQ(fs::file_size(out()), before);
  EXPECT_FALSE(fs::exists(out() + ".partial"));
  // Not a result file, and a run that became unstable (no checkpoint): refused, the file untouched.
  r = run("run --continue " + scene + " --end-time 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("not a readable HDF5 file"), std::string::npos) << r.output;
  const json j = unstable();
  const std::string bad = (dir / "unstable.h5").string();
  ASSERT_EQ(run("run " + write("u.json", j.dump()) + " -o " + bad).code, 3);
  const auto size = fs::file_size(bad);
  r = run("run --continue " + bad + " --end-time 2");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("unstable"), std::string::npos) << r.output;
  EXPECT_EQ(fs::file_size(bad), size);
  EXPECT_FALSE(fs::exists(bad + ".partial"));
}

TEST_F(RunControl, XdmfReferencesPointAtDatasetsOfTheRightShape) {
  json j = valid();
  j["simulator"]["save_collisions"] = true;
  const Result r = run("run " + write("ok.json", j.dump()) + " -o " + out() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string xdmf = slurp((dir / "run.xdmf").string());
  const hid_t f = H5Fopen(out().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const std::vector<double> t = read_doubles(f, "time");
  const std::size_t n = 2;
  // One grid per saved time, with its time value.
  const std::regex time_re("<Time Value=\"([^\"]+)\"/>");
  std::vector<double> times;
  for (std::sregex_iterator it(xdmf.begin(), xdmf.end(), time_re), e; it != e; ++it) times.push_back(std::stod((*it)[1]));
  EXPECT_EQ(times, t);
  EXPECT_NE(xdmf.find("NumberOfElements=\"" + std::to_string(n) + "\""), std::string::npos);
  // Every HDF reference: the file beside the sidecar, an existing dataset, the declared dimensions.
  const std::regex hdf_re("<DataItem Dimensions=\"([0-9 ]+)\"[^>]*Format=\"HDF\">([^:<]+):([^<]+)</DataItem>");
  std::size_t refs = 0;
  std::set<std::string> names;
  for (std::sregex_iterator it(xdmf.begin(), xdmf.end(), hdf_re), e; it != e; ++it, ++refs) {
    EXPECT_EQ((*it)[2].str(), "run.h5");
    const std::string ds = (*it)[3];
    names.insert(ds);
    std::vector<hsize_t> declared;
    std::istringstream dims((*it)[1].str());
    for (hsize_t d; dims >> d;) declared.push_back(d);
    EXPECT_EQ(dims_of(f, ds.c_str()), declared) << ds;
  }
  EXPECT_EQ(refs, t.size() * 5);  // position, radius, velocity, angular velocity, active per grid
  EXPECT_EQ(names, (std::set<std::string>{"/particles/position", "/particles/radius", "/particles/velocity",
                                          "/particles/angular_velocity", "/particles/active"}));
  // Every hyperslab selects one existing time row of the full extent: start k 0 (0), stride 1.., count 1 N (3).
  const std::regex slab_re("<DataItem Dimensions=\"3 ([23])\" Format=\"XML\">([0-9 ]+)</DataItem>");
  std::size_t slabs = 0;
  for (std::sregex_iterator it(xdmf.begin(), xdmf.end(), slab_re), e; it != e; ++it, ++slabs) {
    std::istringstream in((*it)[2].str());
    std::vector<std::size_t> v;
    for (std::size_t x; in >> x;) v.push_back(x);
    const std::size_t rank = std::stoul((*it)[1]);
    ASSERT_EQ(v.size(), 3 * rank);
    EXPECT_EQ(v[0], (slabs / 4)) << "grid k reads time row k";
    EXPECT_LT(v[0], t.size());
    EXPECT_EQ(v[2 * rank], 1u);
    EXPECT_EQ(v[2 * rank + 1], n);
    if (rank == 3) EXPECT_EQ(v[2 * rank + 2], 3u);
  }
  EXPECT_EQ(slabs, t.size() * 4);
  H5Fclose(f);
}
