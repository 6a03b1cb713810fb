#include "arkdem/integrators/methods.hpp"

#include <arkode/arkode_butcher_erk.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <stdexcept>

namespace arkdem {

namespace {

const std::vector<std::string>& builtin_names() {
  static const std::vector<std::string> n{
      "HEUN_EULER_2_1_2",     "BOGACKI_SHAMPINE_4_2_3", "ARK324L2SA_ERK_4_2_3", "ZONNEVELD_5_3_4",
      "ARK436L2SA_ERK_6_3_4", "SAYFY_ABURUB_6_3_4",     "CASH_KARP_6_4_5",      "FEHLBERG_6_4_5",
      "DORMAND_PRINCE_7_4_5", "ARK548L2SA_ERK_8_4_5",   "VERNER_8_5_6",         "FEHLBERG_13_7_8",
      "KNOTH_WOLKE_3_3",      "ARK437L2SA_ERK_7_3_4",   "ARK548L2SAb_ERK_8_4_5"};
  return n;
}

// Tables SUNDIALS 6.4.1 lacks (Hairer, Norsett & Wanner, Solving ODEs I; Shu & Osher 1988 for SSP-RK3).
ButcherTable project_table(const std::string& key) {
  ButcherTable t;
  t.name = "arkode:" + key;
  auto set = [&t](int s, int q, std::vector<double> c, std::vector<double> A, std::vector<double> b) {
    t.stages = s; t.order = q; t.c = std::move(c); t.A = std::move(A); t.b = std::move(b);
  };
  if (key == "FORWARD_EULER") set(1, 1, {0}, {0}, {1});
  else if (key == "HEUN") set(2, 2, {0, 1}, {0, 0, 1, 0}, {0.5, 0.5});
  else if (key == "MIDPOINT") set(2, 2, {0, 0.5}, {0, 0, 0.5, 0}, {0, 1});
  else if (key == "SSPRK3") set(3, 3, {0, 1, 0.5}, {0, 0, 0, 1, 0, 0, 0.25, 0.25, 0}, {1.0 / 6, 1.0 / 6, 2.0 / 3});
  else if (key == "RK4")
    set(4, 4, {0, 0.5, 0.5, 1}, {0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 1, 0}, {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6});
  else if (key == "RK4_38")
    set(4, 4, {0, 1.0 / 3, 2.0 / 3, 1}, {0, 0, 0, 0, 1.0 / 3, 0, 0, 0, -1.0 / 3, 1, 0, 0, 1, -1, 1, 0},
        {0.125, 0.375, 0.375, 0.125});
  else throw std::invalid_argument("unknown method");
  return t;
}

const std::vector<std::string>& project_names() {
  static const std::vector<std::string> n{"FORWARD_EULER", "HEUN", "MIDPOINT", "SSPRK3", "RK4", "RK4_38"};
  return n;
}

// Largest y such that g(y') <= 1 for all y' in (0, y], scanned then refined by bisection; 0 if the method is
// unstable arbitrarily close to 0 (amplification above 1 + 1e-9 before y = 0.01).
double stable_extent(const std::function<double(double)>& g) {
  const double tol = 1e-9, dy = 1e-3, y_max = 50;
  double last = 0;
  for (double y = dy; y <= y_max; y += dy) {
    if (g(y) > 1 + tol) {
      double lo = last, hi = y;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (g(mid) > 1 + tol ? hi : lo) = mid;
      }
      return lo < 0.01 ? 0.0 : lo;
    }
    last = y;
  }
  return y_max;
}

double spectral_radius_2x2(double a, double b, double c, double d) {
  const std::complex<double> tr = a + d, det = a * d - b * c;
  const std::complex<double> disc = std::sqrt(tr * tr - 4.0 * det);
  return std::max(std::abs((tr + disc) / 2.0), std::abs((tr - disc) / 2.0));
}

}  // namespace

bool ButcherTable::fsal() const {
  if (stages < 2 || c[stages - 1] != 1.0) return false;
  for (int j = 0; j < stages; ++j)
    if (A[(stages - 1) * stages + j] != b[j]) return false;
  return true;
}

std::vector<std::string> arkode_method_names() {
  std::vector<std::string> all;
  for (const auto& n : builtin_names()) all.push_back("arkode:" + n);
  for (const auto& n : project_names()) all.push_back("arkode:" + n);
  return all;
}

bool is_arkode_method(const std::string& name) {
  const auto all = arkode_method_names();
  return std::find(all.begin(), all.end(), name) != all.end();
}

std::vector<std::string> all_method_names() {
  std::vector<std::string> all{"verlet", "leapfrog"};
  for (const auto& n : arkode_method_names()) all.push_back(n);
  return all;
}

ButcherTable load_butcher_table(const std::string& name) {
  if (!is_arkode_method(name)) throw std::invalid_argument("unknown ARKODE method '" + name + "'");
  const std::string key = name.substr(7);
  if (std::find(project_names().begin(), project_names().end(), key) != project_names().end()) return project_table(key);
  ARKodeButcherTable B = ARKodeButcherTable_LoadERKByName(("ARKODE_" + key).c_str());
  if (!B) throw std::invalid_argument("SUNDIALS has no table ARKODE_" + key);
  ButcherTable t;
  t.name = name;
  t.builtin = true;
  t.stages = B->stages;
  t.order = B->q;
  t.embedded_order = B->d ? B->p : 0;
  const int s = B->stages;
  t.A.resize(s * s);
  for (int i = 0; i < s; ++i)
    for (int j = 0; j < s; ++j) t.A[i * s + j] = B->A[i][j];
  t.b.assign(B->b, B->b + s);
  t.c.assign(B->c, B->c + s);
  if (B->d) t.d.assign(B->d, B->d + s);
  ARKodeButcherTable_Free(B);
  return t;
}

StabilityBounds stability_bounds(const ButcherTable& t) {
  // gamma_k = b^T A^{k-1} 1, k = 1..s (an explicit method's stability function is this polynomial).
  const int s = t.stages;
  std::vector<double> gamma(s + 1, 0.0), v(s, 1.0), w(s);
  gamma[0] = 1;
  for (int k = 1; k <= s; ++k) {
    double g = 0;
    for (int i = 0; i < s; ++i) g += t.b[i] * v[i];
    gamma[k] = g;
    for (int i = 0; i < s; ++i) {
      double acc = 0;
      for (int j = 0; j < s; ++j) acc += t.A[i * s + j] * v[j];
      w[i] = acc;
    }
    std::swap(v, w);
  }
  auto R = [&gamma](std::complex<double> z) {
    std::complex<double> r = 0;
    for (int k = static_cast<int>(gamma.size()) - 1; k >= 0; --k) r = r * z + gamma[k];
    return std::abs(r);
  };
  StabilityBounds b;
  // Imaginary axis: |R(iy)|^2 - 1 = sum_m q_m y^m exactly (R(iy) = P_even(y) + i P_odd(y)); evaluating the
  // polynomial instead of |R| - 1 avoids the cancellation that makes a weakly unstable method look stable near 0.
  const int deg = 2 * s;
  std::vector<double> re(s + 1, 0.0), im(s + 1, 0.0), q(deg + 1, 0.0), scale(deg + 1, 0.0);
  for (int k = 0; k <= s; ++k) {
    const double sign = (k / 2) % 2 == 0 ? 1.0 : -1.0;  // i^k = (+1, i, -1, -i, ...)
    (k % 2 == 0 ? re : im)[k] = sign * gamma[k];
  }
  for (int i = 0; i <= s; ++i)
    for (int j = 0; j <= s; ++j) {
      q[i + j] += re[i] * re[j] + im[i] * im[j];
      scale[i + j] += std::fabs(re[i] * re[j]) + std::fabs(im[i] * im[j]);
    }
  q[0] -= 1.0;
  // Coefficients that vanish for the method's order come out at round-off of the table (~1e-15 relative to the
  // terms that cancel in them): treat those as the exact zeros they are.
  for (int m = 0; m <= deg; ++m) if (std::fabs(q[m]) < 1e-11 * scale[m]) q[m] = 0.0;
  int lowest = 1;
  while (lowest <= deg && q[lowest] == 0.0) ++lowest;
  if (lowest > deg || q[lowest] > 0) {
    b.imaginary = 0.0;  // amplification above 1 arbitrarily close to 0
  } else {
    b.imaginary = stable_extent([&q](double y) {
      double p = 0;
      for (int m = static_cast<int>(q.size()) - 1; m >= 0; --m) p = p * y + q[m];
      return 1.0 + p;  // > 1 exactly when |R(iy)| > 1
    });
  }
  b.negative_real = stable_extent([&](double x) { return R({-x, 0}); });
  return b;
}

StabilityBounds verlet_stability_bounds() {
  StabilityBounds b;
  // x'' = -w^2 x, y = h w: v1/2 = v - y^2/2 x; x1 = x + v1/2; v1 = v1/2 - y^2/2 x1 (units h = 1, w = y).
  b.imaginary = stable_extent([](double y) {
    const double k = 0.5 * y * y;
    // columns: images of (x, v) = (1, 0) and (0, 1)
    const double x1a = 1 - k, v1a = -k - k * x1a;
    const double x1b = 1, v1b = 1 - k * x1b;
    return spectral_radius_2x2(x1a, x1b, v1a, v1b);
  });
  // v' = -lambda v with the force from the half-step velocity: v1/2 = (1 - y/2) v; v1 = v1/2 - y/2 v1/2.
  b.negative_real = stable_extent([](double y) { return std::fabs((1 - 0.5 * y) * (1 - 0.5 * y)); });
  return b;
}

std::vector<MethodDescription> describe_methods() {
  std::vector<MethodDescription> all;
  const StabilityBounds vb = verlet_stability_bounds();
  all.push_back({"verlet", "verlet", 1, 2, 0, false, vb, "velocity Verlet (kick-drift-kick), the default"});
  all.push_back({"leapfrog", "leapfrog", 1, 2, 0, false, vb, "MUSEN: initial half kick, v += a dt; x += v dt"});
  for (const auto& n : arkode_method_names()) {
    const ButcherTable t = load_butcher_table(n);
    all.push_back({n, "arkode", t.stages, t.order, t.embedded_order, t.fsal(), stability_bounds(t),
                   t.builtin ? "SUNDIALS 6.4.1 table" : "project table"});
  }
  return all;
}

}  // namespace arkdem
