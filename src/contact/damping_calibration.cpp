#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <stdexcept>

#include "arkdem/contact/damping.hpp"

namespace arkdem {

double linear_gamma_for_restitution(double e) {
  if (e >= 1.0) return 0.0;
  const double l = std::log(e);
  const double zeta = -l / std::sqrt(std::numbers::pi * std::numbers::pi + l * l);
  return 2.0 * zeta;
}

double musen_gamma_for_restitution(double e) {
  if (e >= 1.0) return 0.0;
  const double l = std::log(e);
  const double beta = l / std::sqrt(std::numbers::pi * std::numbers::pi + l * l);
  return -2.0 * std::sqrt(5.0 / 6.0) * beta;
}

// Dimensionless Hertz impact with damping F_d = -gamma sqrt(m* K_n) v_n, K_n = 3/2 k d^{1/2}:
// with d = L s, t = T tau, L^{5/2} = m v0^2 / k, T = L / v0 the impact becomes
//   s'' = -s^{3/2} - gamma sqrt(3/2) s^{1/4} s',  s(0) = 0, s'(0) = 1,
// independent of m*, R*, E* and v0; the restitution is -s'(tau_end) at the first return to s = 0.
// Integrated with classic RK4 at d tau = 1e-4 (the elastic contact lasts 3.2 units); the return is located by
// linear interpolation, accurate to ~1e-7 in e (checked against e = 1 at gamma = 0 in the tests).
double hertz_restitution_for_gamma(double gamma) {
  const double c = gamma * std::sqrt(1.5);
  auto acc = [c](double s, double u) {
    const double sp = s > 0 ? s : 0.0;
    return -sp * std::sqrt(sp) - c * std::sqrt(std::sqrt(sp)) * u;
  };
  const double h = 1e-4;
  double s = 0, u = 1;
  for (int it = 0; it < 10000000; ++it) {
    const double k1s = u, k1u = acc(s, u);
    const double k2s = u + 0.5 * h * k1u, k2u = acc(s + 0.5 * h * k1s, u + 0.5 * h * k1u);
    const double k3s = u + 0.5 * h * k2u, k3u = acc(s + 0.5 * h * k2s, u + 0.5 * h * k2u);
    const double k4s = u + h * k3u, k4u = acc(s + h * k3s, u + h * k3u);
    const double s1 = s + h / 6 * (k1s + 2 * k2s + 2 * k3s + k4s);
    const double u1 = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    if (it > 0 && s1 <= 0) {
      const double f = s / (s - s1);
      return -(u + f * (u1 - u));
    }
    if (u1 >= 0 && u1 < 1e-12 && s1 > 0 && it > 10) return 0.0;  // stopped inside: no rebound
    s = s1;
    u = u1;
  }
  return 0.0;
}

double hertz_gamma_for_restitution(double e) {
  if (!(e > 0 && e <= 1)) throw std::invalid_argument("restitution must be in (0, 1]");
  if (e == 1.0) return 0.0;
  static std::mutex mu;
  static std::map<double, double> cache;
  {
    std::lock_guard<std::mutex> lock(mu);
    if (auto it = cache.find(e); it != cache.end()) return it->second;
  }
  // e(gamma) decreases monotonically; bracket then bisect to 1e-10 relative.
  double lo = 0, hi = 0.5;
  while (hertz_restitution_for_gamma(hi) > e) hi *= 2;
  while (hi - lo > 1e-10 * hi) {
    const double mid = 0.5 * (lo + hi);
    if (hertz_restitution_for_gamma(mid) > e) lo = mid; else hi = mid;
  }
  const double g = 0.5 * (lo + hi);
  std::lock_guard<std::mutex> lock(mu);
  cache[e] = g;
  return g;
}

}  // namespace arkdem
