#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <tuple>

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

// Integrated with classic RK4 at d tau = 1e-4 (an elastic contact lasts 3.2 units for Hertz, pi for linear); the
// return to s = 0 is located by linear interpolation, accurate to ~1e-7 in e (checked at gamma = 0 in the tests).
// Scalings: Hertz d = L s, t = (L / v0) tau with L^{5/2} = m* v0^2 / k, k = 4/3 E* sqrt(R*); linear d = (v0 / w0) s,
// t = tau / w0. Neither depends on speed or material, so one solve per (model, e, cut-off) serves every contact.
double restitution_for_gamma(ContactModel model, double gamma, bool cutoff) {
  const bool hertz = model == ContactModel::HertzMindlin;
  const double c = hertz ? gamma * std::sqrt(1.5) : gamma;
  auto acc = [c, hertz, cutoff](double s, double u) {
    const double sp = s > 0 ? s : 0.0;
    const double f = hertz ? sp * std::sqrt(sp) + c * std::sqrt(std::sqrt(sp)) * u : sp + c * u;
    return -(cutoff && f < 0 ? 0.0 : f);
  };
  const double h = 1e-4;
  double s = 0, u = 1;
  for (int it = 0; it < 2000000; ++it) {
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
    s = s1;
    u = u1;
  }
  return 0.0;  // never came back within 200 time units: fully damped
}

double gamma_for_restitution(ContactModel model, double e, bool cutoff) {
  if (!(e > 0 && e <= 1)) throw std::invalid_argument("restitution must be in (0, 1]");
  if (e == 1.0) return 0.0;
  if (model == ContactModel::Linear && !cutoff) return linear_gamma_for_restitution(e);
  static std::mutex mu;
  static std::map<std::tuple<int, double, bool>, double> cache;
  const auto key = std::make_tuple(static_cast<int>(model), e, cutoff);
  {
    std::lock_guard<std::mutex> lock(mu);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
  }
  // e(gamma) decreases monotonically; bracket then bisect to 1e-10 relative.
  double lo = 0, hi = 0.5;
  while (restitution_for_gamma(model, hi, cutoff) > e) hi *= 2;
  while (hi - lo > 1e-10 * hi) {
    const double mid = 0.5 * (lo + hi);
    if (restitution_for_gamma(model, mid, cutoff) > e) lo = mid; else hi = mid;
  }
  const double g = 0.5 * (lo + hi);
  std::lock_guard<std::mutex> lock(mu);
  cache[key] = g;
  return g;
}

}  // namespace arkdem
