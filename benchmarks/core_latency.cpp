// The round trip of one cache line between two cores: two threads pinned to the first two CPUs this process may
// run on hand a counter back and forth; prints the median over trials in nanoseconds. On a virtual machine the
// host decides where the two vCPUs sit, and that decides what a two-thread run pays for the lines its threads share
// (this machine: about 110 ns in some hours, 400 ns in others, and arkdem's two-thread speed-up on the 1e4 lattice
// 1.77 and 1.36 with them: docs/performance.md, fourteenth session). The benchmark script prints it beside its
// two-thread figures. Usage: arkdem_core_latency [round trips per trial, default 100000]
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

namespace {
bool pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}
}  // namespace

int main(int argc, char** argv) {
  const long trips = argc > 1 ? std::atol(argv[1]) : 100000;
  if (trips <= 0) { std::fprintf(stderr, "arkdem_core_latency: round trips must be positive\n"); return 2; }
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) { std::perror("sched_getaffinity"); return 1; }
  int cpus[2], found = 0;
  for (int c = 0; c < CPU_SETSIZE && found < 2; ++c)
    if (CPU_ISSET(c, &allowed)) cpus[found++] = c;
  if (found < 2) { std::printf("core-to-core round trip: n/a (one CPU)\n"); return 0; }
  alignas(64) std::atomic<long> line{0};
  std::vector<double> trials;
  for (int trial = 0; trial < 7; ++trial) {
    line.store(0);
    std::thread other([&] {
      pin(cpus[1]);
      for (long k = 0; k < trips; ++k) {
        while (line.load(std::memory_order_acquire) != 2 * k + 1) {}
        line.store(2 * k + 2, std::memory_order_release);
      }
    });
    pin(cpus[0]);
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < trips; ++k) {
      line.store(2 * k + 1, std::memory_order_release);
      while (line.load(std::memory_order_acquire) != 2 * k + 2) {}
    }
    const auto t1 = std::chrono::steady_clock::now();
    other.join();
    trials.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(trips));
  }
  std::sort(trials.begin(), trials.end());
  std::printf("core-to-core round trip: %.0f ns (median of %zu trials, CPUs %d and %d)\n", trials[trials.size() / 2],
              trials.size(), cpus[0], cpus[1]);
  return 0;
}
