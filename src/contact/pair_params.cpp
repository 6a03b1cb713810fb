#include "arkdem/contact/pair_params.hpp"

#include <cmath>

#include "arkdem/contact/damping.hpp"

namespace arkdem {

namespace {
// Compliance contributions of one body; a rigid body contributes nothing.
double e_compliance(const Scene& s, int m) {
  if (m == kRigidMaterial) return 0.0;
  const Material& mat = s.materials[m];
  return (1.0 - mat.poisson_ratio * mat.poisson_ratio) / mat.youngs_modulus;
}
double g_compliance(const Scene& s, int m) {
  if (m == kRigidMaterial) return 0.0;
  const Material& mat = s.materials[m];
  return 2.0 * (2.0 - mat.poisson_ratio) * (1.0 + mat.poisson_ratio) / mat.youngs_modulus;
}
}  // namespace

PairTable build_pair_table(const Scene& scene) {
  PairTable t;
  t.n_materials = static_cast<int>(scene.materials.size());
  const int m = t.n_materials + 1;
  t.index.assign(m * m, -1);
  for (const Interaction& in : scene.interactions) {
    PairParams p;
    p.model = in.model;
    p.e_star = 1.0 / (e_compliance(scene, in.material_a) + e_compliance(scene, in.material_b));
    p.g_star = 1.0 / (g_compliance(scene, in.material_a) + g_compliance(scene, in.material_b));
    p.kn = in.normal_stiffness;
    p.kt = in.tangential_stiffness;
    p.mu_s = in.sliding_friction;
    p.mu_r = in.rolling_friction;
    p.restitution = in.restitution;
    if (in.damping == DampingModel::Musen)
      p.gamma = musen_gamma_for_restitution(in.restitution);
    else
      p.gamma = gamma_for_restitution(in.model, in.restitution, in.tensile_cutoff);
    p.tensile_cutoff = in.tensile_cutoff;
    p.tangential_damping = tangential_damping_scale(p);
    const int k = static_cast<int>(t.params.size());
    t.params.push_back(p);
    t.index[t.slot(in.material_a) * m + t.slot(in.material_b)] = k;
    t.index[t.slot(in.material_b) * m + t.slot(in.material_a)] = k;
  }
  return t;
}

double tangential_damping_scale(const PairParams& p) {
  if (p.model == ContactModel::Linear) return p.kn > 0 ? std::sqrt(p.kt / p.kn) : 0.0;
  return p.e_star > 0 ? std::sqrt(4.0 * p.g_star / p.e_star) : 0.0;
}

bool PairTable::any_tangential() const {
  for (const auto& p : params) if (p.tangential()) return true;
  return false;
}
bool PairTable::any_rolling() const {
  for (const auto& p : params) if (p.mu_r > 0) return true;
  return false;
}
bool PairTable::any_model(ContactModel mdl) const {
  for (const auto& p : params) if (p.model == mdl) return true;
  return false;
}

}  // namespace arkdem
