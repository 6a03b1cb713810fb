// Constants of one interaction, derived once at set-up from the two materials and the interaction entry.
// The per-contact quantities (R*, m*, overlap) are supplied by the geometry at run time.
#pragma once
#include <vector>

#include "arkdem/scene.hpp"

namespace arkdem {

struct PairParams {
  ContactModel model = ContactModel::HertzMindlin;
  double e_star = 0;     // effective Young's modulus 1/E* = sum (1-nu^2)/E   (rigid adds nothing)
  double g_star = 0;     // effective shear modulus  1/G* = sum 2(2-nu)(1+nu)/E (Mindlin)
  double kn = 0, kt = 0; // linear spring constants (linear model)
  double gamma = 0;      // damping coefficient: F_d = -gamma sqrt(m* K) v, K the current contact stiffness
  double tangential_damping = 0;  // sqrt(k_t / K_n), the same at every overlap (tangential_damping_scale)
  double mu_s = 0, mu_r = 0;
  double restitution = 1;
  bool tensile_cutoff = false;  // clip the total normal force at 0 (no pull)
  bool tangential() const { return mu_s > 0 && (model == ContactModel::HertzMindlin || kt > 0); }
};

// Square table over material indices 0..M (index M is the rigid wall material) -> PairParams index, -1 if none.
struct PairTable {
  int n_materials = 0;  // ordinary materials; the rigid one is index n_materials
  std::vector<int> index;
  std::vector<PairParams> params;
  int slot(int m) const { return m == kRigidMaterial ? n_materials : m; }
  int lookup(int ma, int mb) const { return index[slot(ma) * (n_materials + 1) + slot(mb)]; }
  const PairParams& at(int ma, int mb) const { return params[lookup(ma, mb)]; }
  bool any_tangential() const;
  bool any_rolling() const;
  bool any_model(ContactModel m) const;
};

PairTable build_pair_table(const Scene& scene);
// sqrt(k_t / K_n) of the interaction's laws: Hertz-Mindlin 8 G* a / (2 E* a) = 4 G*/E*, linear kt / kn (0 without a
// normal stiffness). The tangential damping coefficient is the normal one times this.
double tangential_damping_scale(const PairParams& p);

}  // namespace arkdem
