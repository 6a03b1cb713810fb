// Contact laws: elastic force = -dU/d(overlap) by finite differences; damping calibration.
#include <gtest/gtest.h>

#include <cmath>

#include "arkdem/contact/contact.hpp"
#include "arkdem/contact/damping.hpp"

using namespace arkdem;

namespace {
template <class Law>
void check_force_is_energy_gradient(const PairParams& p, double r_eff, double d_lo, double d_hi) {
  for (int k = 0; k <= 20; ++k) {
    const double d = d_lo * std::pow(d_hi / d_lo, k / 20.0);
    const double h = 1e-5 * d;
    const double du = (Law::eval(p, d + h, r_eff).energy - Law::eval(p, d - h, r_eff).energy) / (2 * h);
    const double f = Law::eval(p, d, r_eff).force;
    EXPECT_NEAR(du, f, 1e-7 * f) << "overlap " << d;
    // The stiffness handed to the damping law is dF/dd.
    const double df = (Law::eval(p, d + h, r_eff).force - Law::eval(p, d - h, r_eff).force) / (2 * h);
    EXPECT_NEAR(df, Law::eval(p, d, r_eff).stiffness, 1e-6 * df) << "overlap " << d;
  }
}
}  // namespace

TEST(ContactLaws, HertzForceIsMinusEnergyGradient) {
  PairParams p;
  p.e_star = 2.6e10;
  check_force_is_energy_gradient<HertzNormal>(p, 5e-3, 1e-9, 1e-4);
}

TEST(ContactLaws, HertzMatchesClosedForm) {
  // F = 4/3 E* sqrt(R*) d^{3/2} (Johnson, Contact Mechanics, 1985, eq. 4.23).
  PairParams p;
  p.e_star = 1e9;
  const double r = 0.01, d = 1e-5;
  EXPECT_NEAR(HertzNormal::eval(p, d, r).force, 4.0 / 3.0 * 1e9 * std::sqrt(r) * std::pow(d, 1.5), 1e-9);
}

TEST(ContactLaws, LinearForceIsMinusEnergyGradient) {
  PairParams p;
  p.model = ContactModel::Linear;
  p.kn = 1e5;
  check_force_is_energy_gradient<LinearNormal>(p, 1e-3, 1e-9, 1e-4);
}

TEST(DampingCalibration, ElasticImpactRestitutionIsOne) {
  // Zero damping: the dimensionless impact returns with the impact speed; this bounds the solver error.
  for (auto m : {ContactModel::HertzMindlin, ContactModel::Linear})
    for (bool cut : {false, true}) EXPECT_NEAR(restitution_for_gamma(m, 0.0, cut), 1.0, 1e-7);
}

TEST(DampingCalibration, InverseReproducesRequestedRestitution) {
  for (auto m : {ContactModel::HertzMindlin, ContactModel::Linear})
    for (bool cut : {false, true})
      for (double e : {0.05, 0.2, 0.4, 0.6, 0.8, 0.95, 0.999}) {
        const double g = gamma_for_restitution(m, e, cut);
        EXPECT_GT(g, 0);
        EXPECT_NEAR(restitution_for_gamma(m, g, cut), e, 1e-7) << e;
      }
  EXPECT_EQ(gamma_for_restitution(ContactModel::HertzMindlin, 1.0, true), 0.0);
}

TEST(DampingCalibration, RootAgreesWithPlainBisection) {
  // The calibration's regula falsi against bisection of the same impact from [0, 0.5] (doubled until it brackets)
  // to 1e-12 relative: the same root of the same function, to the calibration's own tolerance (1e-10).
  for (auto m : {ContactModel::HertzMindlin, ContactModel::Linear})
    for (bool cut : {false, true})
      for (double e : {0.1, 0.5, 0.9}) {
        if (m == ContactModel::Linear && !cut) continue;  // (the closed form)
        double lo = 0, hi = 0.5;
        while (restitution_for_gamma(m, hi, cut) > e) hi *= 2;
        while (hi - lo > 1e-12 * hi) {
          const double mid = 0.5 * (lo + hi);
          (restitution_for_gamma(m, mid, cut) > e ? lo : hi) = mid;
        }
        const double bisected = 0.5 * (lo + hi);
        EXPECT_NEAR(gamma_for_restitution(m, e, cut), bisected, 2e-10 * bisected) << e << " " << cut;
      }
}

TEST(DampingCalibration, LinearWithoutCutoffMatchesClosedForm) {
  // The numerical impact against e = exp(-zeta pi / sqrt(1 - zeta^2)) for gamma = 2 zeta.
  for (double e : {0.2, 0.5, 0.9})
    EXPECT_NEAR(restitution_for_gamma(ContactModel::Linear, linear_gamma_for_restitution(e), false), e, 1e-7);
}

TEST(DampingCalibration, MusenCoefficientExactForHertzOnlyWithoutCutoff) {
  // Antypov & Elliott (2011, EPL 94:50004): for the damped Hertzian spring with damping ~ d^{1/4}, the ln(e)
  // formula with the sqrt(5/6) factor is exact when the contact ends at zero overlap. Our solver confirms it...
  for (double e : {0.2, 0.5, 0.8})
    EXPECT_NEAR(restitution_for_gamma(ContactModel::HertzMindlin, musen_gamma_for_restitution(e), false), e, 1e-5);
  // ...and with a tensile cut-off the same coefficient gives a clearly different restitution.
  const double e_cut = restitution_for_gamma(ContactModel::HertzMindlin, musen_gamma_for_restitution(0.5), true);
  EXPECT_GT(std::fabs(e_cut - 0.5), 0.02) << e_cut;
}

TEST(DampingCalibration, LinearGammaIsTwiceTheClosedFormDampingRatio) {
  // zeta = -ln e / sqrt(pi^2 + ln^2 e) (e.g. Ting & Corkum 1992; physics-references.md).
  const double e = 0.5, l = std::log(e);
  EXPECT_DOUBLE_EQ(linear_gamma_for_restitution(e), 2 * -l / std::sqrt(M_PI * M_PI + l * l));
  // MUSEN's coefficient: -2 sqrt(5/6) beta, beta = ln e / sqrt(pi^2 + ln^2 e).
  EXPECT_DOUBLE_EQ(musen_gamma_for_restitution(e), -2 * std::sqrt(5.0 / 6.0) * l / std::sqrt(M_PI * M_PI + l * l));
}

TEST(TangentialLaw, StickingIsASpringAndSlidingIsCoulomb) {
  ContactGeometry g{};
  g.n = {0, 0, 1};
  g.m_eff = 1;
  g.v_t = {1, 0, 0};
  // Sticking: xi' = xi + v_t h, F = -k xi'.
  TangentialResult r = tangential_force(g, {0, 0, 0}, 1e-3, 100.0, 0.0, 0.5, 10.0);
  EXPECT_DOUBLE_EQ(r.history.x, 1e-3);
  EXPECT_DOUBLE_EQ(r.force.x, -0.1);
  EXPECT_NEAR(r.slip_loss, 0.0, 1e-18);
  // Sliding: |F| = mu F_n, spring at the limit, the slip loss is F dx at steady sliding.
  const Vec3 xi_limit{5.0 / 100.0, 0, 0};
  r = tangential_force(g, xi_limit, 1e-3, 100.0, 0.0, 0.5, 10.0);
  EXPECT_DOUBLE_EQ(r.force.x, -5.0);
  EXPECT_DOUBLE_EQ(r.history.x, 0.05);
  EXPECT_NEAR(r.slip_loss, 5.0 * 1e-3, 1e-15);
  // The history is rotated into the new tangent plane with its length kept.
  g.v_t = {0, 0, 0};
  r = tangential_force(g, {3e-3, 0, 4e-3}, 0.0, 100.0, 0.0, 0.5, 10.0);
  EXPECT_NEAR(r.history.z, 0.0, 1e-18);
  EXPECT_NEAR(norm(r.history), 5e-3, 1e-15);
}

TEST(ContactLaws, TangentialDampingFromTheNormalCoefficient) {
  // The tangential viscous coefficient gamma sqrt(m* k_t) is computed as the normal one gamma sqrt(m* K_n) times
  // PairParams::tangential_damping = sqrt(k_t / K_n), which must hold at every overlap: Mindlin's k_t = 8 G* a against
  // Hertz's K_n = 2 E* a (Johnson 1985, eqs. 4.23 and 7.36), so k_t / K_n = 4 G*/E*; constant springs kt / kn.
  PairParams hertz;
  hertz.e_star = 5.5e6;
  hertz.g_star = 2.1e6;
  hertz.gamma = 0.39;
  hertz.tangential_damping = tangential_damping_scale(hertz);
  EXPECT_DOUBLE_EQ(hertz.tangential_damping, 2.0 * std::sqrt(2.1e6 / 5.5e6));
  const double m_eff = 2.6e-6, r_eff = 5e-4;
  for (double d : {1e-8, 3e-6, 2e-5}) {
    const NormalResult nr = HertzNormal::eval(hertz, d, r_eff);
    const double c_t = damping_coefficient(hertz.gamma, m_eff, nr.stiffness) * hertz.tangential_damping;
    EXPECT_NEAR(c_t, hertz.gamma * std::sqrt(m_eff * nr.k_t), 1e-13 * c_t) << "overlap " << d;
  }
  PairParams lin;
  lin.model = ContactModel::Linear;
  lin.kn = 1e5;
  lin.kt = 8e4;
  lin.gamma = 0.4;
  lin.tangential_damping = tangential_damping_scale(lin);
  const NormalResult nl = LinearNormal::eval(lin, 1e-4, r_eff);
  const double c_l = damping_coefficient(lin.gamma, m_eff, nl.stiffness) * lin.tangential_damping;
  EXPECT_NEAR(c_l, lin.gamma * std::sqrt(m_eff * 8e4), 1e-13 * c_l);
  lin.kn = 0;
  EXPECT_EQ(tangential_damping_scale(lin), 0.0);  // no normal spring: no scale (and no division by zero)
}
