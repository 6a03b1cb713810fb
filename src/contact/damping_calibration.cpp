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
  // e(gamma) decreases monotonically. A bracket around the closed form (exact for Hertz without the cut-off, near
  // it with; the linear one likewise), then regula falsi with the Illinois modification to 1e-10 relative: about
  // ten impacts in all, where bisecting from [0, 0.5] took about forty (some 50 ms at every start of a run).
  auto excess = [&](double g) { return restitution_for_gamma(model, g, cutoff) - e; };
  const double guess = model == ContactModel::HertzMindlin ? musen_gamma_for_restitution(e) : linear_gamma_for_restitution(e);
  double lo = 0.98 * guess, hi = 1.02 * guess;
  double f_lo = excess(lo), f_hi = excess(hi);
  while (f_hi > 0) { lo = hi; f_lo = f_hi; hi *= 2; f_hi = excess(hi); }
  if (!(f_lo > 0)) { hi = lo; f_hi = f_lo; lo = 0; f_lo = excess(0.0); }  // (1 - e > 0 at gamma = 0)
  if (f_hi == 0) lo = hi;  // (an end on the root)
  int moved = 0;  // the end the last step moved: -1 the lower, +1 the upper (twice the same: halve the other f)
  for (int it = 0; it < 200 && hi - lo > 1e-10 * hi && f_lo > 0 && f_hi < 0; ++it) {
    double g = hi - f_hi * (hi - lo) / (f_hi - f_lo);
    if (!(g > lo && g < hi)) g = 0.5 * (lo + hi);
    const double f = excess(g);
    if (f > 0) { lo = g; f_lo = f; if (moved == -1) f_hi *= 0.5; moved = -1; }
    else if (f < 0) { hi = g; f_hi = f; if (moved == 1) f_lo *= 0.5; moved = 1; }
    else { lo = hi = g; }
  }
  const double g = 0.5 * (lo + hi);
  std::lock_guard<std::mutex> lock(mu);
  cache[key] = g;
  return g;
}

}  // namespace arkdem
