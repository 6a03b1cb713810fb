// Google Benchmark micro-benchmarks (not tests): the contact kernel (one contact, and a pack of the build's width), the
// list build, one force sweep, the sweep's compaction (plain and dispatched).
//   build/release/benchmarks/arkdem_micro [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <random>

#include "arkdem/contact/contact.hpp"
#include "arkdem/neighbor/cell_grid.hpp"
#include "arkdem/neighbor/compact.hpp"
#include "arkdem/rhs.hpp"
#include "arkdem/scene_json.hpp"

using namespace arkdem;

namespace {

PairParams kernel_params() {  // Hertz-Mindlin constants of the peer scene's order (E* of E = 1e7 Pa, nu = 0.3), friction 0.5
  PairParams p;
  p.e_star = 5.5e6;
  p.g_star = 2.1e6;
  p.gamma = 0.39;
  p.mu_s = 0.5;
  p.tangential_damping = tangential_damping_scale(p);
  return p;
}

void BM_HertzMindlinKernel(benchmark::State& st) {
  const PairParams p = kernel_params();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<ContactGeometry> g(1024);
  for (auto& c : g) {
    c.n = {0, 0, 1};
    c.overlap = 1e-6 * (1.5 + u(rng));
    c.r_eff = 5e-4;
    c.m_eff = 5e-6;
    c.v_t = {0.01 * u(rng), 0.01 * u(rng), 0};
    c.v_n = 0.01 * u(rng);
    c.lever_i = 1e-3;
    c.lever_j = 1e-3;
  }
  Vec3 xi{1e-7, 0, 0};
  for (auto _ : st)
    for (const auto& c : g) {
      ContactResult r = evaluate_contact<HertzNormal, true>(p, c, xi, 1.7e-5);
      benchmark::DoNotOptimize(r);
    }
  st.SetItemsProcessed(st.iterations() * g.size());
}
BENCHMARK(BM_HertzMindlinKernel);

// The same law on packs of the build's register width (what the force sweep runs; each lane = the scalar result).
void BM_HertzMindlinKernelPack(benchmark::State& st) {
  using P = NativePack;
  constexpr int W = lanes_of<P>;
  const PairParams p = kernel_params();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<ContactGeometryT<P>> g(1024 / W);
  auto rnd = [&](double scale, double shift) { P a; for (int l = 0; l < W; ++l) a[l] = scale * (shift + u(rng)); return a; };
  for (auto& c : g) {
    c.n = {P{}, P{}, splat<P>(1.0)};
    c.overlap = rnd(1e-6, 1.5);
    c.r_eff = splat<P>(5e-4);
    c.m_eff = splat<P>(5e-6);
    c.v_t = {rnd(0.01, 0), rnd(0.01, 0), P{}};
    c.v_n = rnd(0.01, 0);
    c.lever_i = splat<P>(1e-3);
    c.lever_j = splat<P>(1e-3);
  }
  const Vec3T<P> xi{splat<P>(1e-7), P{}, P{}};
  for (auto _ : st)
    for (const auto& c : g) {
      ContactResultT<P> r = evaluate_contact<HertzNormal, true>(p, c, xi, 1.7e-5);
      benchmark::DoNotOptimize(r);
    }
  st.SetItemsProcessed(st.iterations() * g.size() * W);
  st.counters["lanes"] = W;
}
BENCHMARK(BM_HertzMindlinKernelPack);

// The peer scene's material and law on a touching lattice; `balance`: simulator.energy_balance.
std::string peer_scene(int nx, int ny, int nz, bool balance = true) {
  return R"({"materials": [{"name": "m", "density": 2500, "youngs_modulus": 1e7, "poisson_ratio": 0.3}],
    "interactions": [{"materials": ["m", "m"], "model": "hertz_mindlin", "restitution": 0.5, "sliding_friction": 0.5}],
    "generators": [{"type": "lattice", "packing": "sc", "counts": [)" +
         std::to_string(nx) + "," + std::to_string(ny) + "," + std::to_string(nz) +
         R"(], "spacing": 1.99e-3, "origin": [1.1e-3, 1.1e-3, 1.1e-3], "radius": 1e-3, "material": "m",
      "random_velocity": {"amplitude": 0.1, "kind": "sin_hash"}}],
    "neighbor": {"skin": 5e-4},
    "simulator": {"simulation_step": 1.7e-5, "saving_step": 1.7e-5, "end_time": 1.7e-5, "energy_balance": )" +
         std::string(balance ? "true" : "false") + "}}";
}

void BM_ListBuild(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  const Scene s = parse_scene(peer_scene(n, n, n), "bench");
  std::vector<Vec3> x;
  std::vector<double> r;
  for (const auto& p : s.particles) { x.push_back(p.position); r.push_back(p.radius); }
  std::vector<std::uint8_t> a(x.size(), 1);
  PairList out;
  CellGridWork work;  // kept between builds, as DemSystem does
  for (auto _ : st) {
    build_pairs_cell_grid(x, r, a, 5e-4, out, {}, &work);
    benchmark::DoNotOptimize(out.first.data());
  }
  st.SetItemsProcessed(st.iterations() * x.size());
}
BENCHMARK(BM_ListBuild)->Arg(22)->Arg(46)->Unit(benchmark::kMillisecond);

// Arguments: the lattice's side, and whether the scene books the energy balance (simulator.energy_balance).
void BM_ForceSweep(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  DemSystem sys(parse_scene(peer_scene(n, n, n, st.range(1) != 0), "bench"));  // lattice at 1.99 mm: every neighbour touches
  for (auto _ : st) sys.compute_forces(1.7e-5);
  st.SetItemsProcessed(st.iterations() * sys.state().size());
  st.counters["contacts/particle"] = 2.0 * sys.forces().touching_pairs / sys.state().size();
}
BENCHMARK(BM_ForceSweep)->Args({22, 1})->Args({22, 0})->Args({46, 1})->Args({46, 0})->Unit(benchmark::kMillisecond);

// The sweep's compaction (neighbor/compact.hpp) over the whole candidate list of a 46^3 lattice: argument 0 the plain
// loop, 1 the dispatched one (8 candidates at a time where the processor has AVX-512).
void BM_Compaction(benchmark::State& st) {
  const Scene s = parse_scene(peer_scene(46, 46, 46), "bench");
  std::vector<Vec3> x;
  std::vector<double> r;
  std::vector<PositionRadius> rec;
  for (const auto& p : s.particles) {
    x.push_back(p.position); r.push_back(p.radius); rec.push_back({p.position.x, p.position.y, p.position.z, p.radius});
  }
  std::vector<std::uint8_t> a(x.size(), 1);
  PairList list;
  build_pairs_cell_grid(x, r, a, 5e-4, list, {});
  const std::size_t np = list.size();
  std::vector<std::uint32_t> contacts(np);
  std::vector<std::uint8_t> touch(np);
  std::vector<Vec3> hist(np);
  const CompactInput in{list.first.data(), list.second.data(), x.data(), r.data(), a.data(), rec.data(), nullptr, {}};
  const CompactOutput out{contacts.data(), touch.data(), hist.data(), nullptr};
  const auto p1 = static_cast<std::uint32_t>(np);
  for (auto _ : st) {
    const std::uint32_t nc = st.range(0) ? compact(in, 0, p1, out) : compact_reference(in, 0, p1, out);
    benchmark::DoNotOptimize(nc);
  }
  st.SetItemsProcessed(st.iterations() * np);  // candidates
  st.counters["vectorised"] = st.range(0) && compact_vectorised();
}
BENCHMARK(BM_Compaction)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
