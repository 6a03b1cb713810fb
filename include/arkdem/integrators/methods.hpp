// The method registry: every integrator by name, with its Butcher table (RK methods), order, stages, FSAL property
// and linear stability bounds computed from the method itself (never typed in):
//   RK: the stability polynomial R(z) = 1 + sum_k z^k b^T A^{k-1} 1; the bound on the imaginary axis is the largest
//   Y with |R(iy)| <= 1 on (0, Y] (undamped oscillation, h w <= Y), on the negative real axis the largest X with
//   |R(-x)| <= 1 on (0, X] (pure damping, h lambda <= X).
//   velocity Verlet / leapfrog: the spectral radius of the one-step map of the scheme applied to x'' = -w^2 x and to
//   v' = -lambda v (force from the half-step velocity, as the scheme does).
#pragma once
#include <string>
#include <vector>

namespace arkdem {

struct ButcherTable {
  std::string name;  // e.g. "arkode:RK4"
  int stages = 0, order = 0, embedded_order = 0;  // embedded_order 0: no embedding
  std::vector<double> A, b, c, d;                  // A row-major s x s; d empty without embedding
  bool fsal() const;                               // last row of A equals b and c[s-1] = 1
  bool builtin = false;                            // an ARKODE table (false: a project table)
};

struct StabilityBounds {
  double imaginary = 0;      // h w; 0 means unstable for every step on the imaginary axis
  double negative_real = 0;  // h lambda
};

struct MethodDescription {
  std::string name;
  std::string kind;  // "verlet", "leapfrog", "arkode"
  int stages = 1, order = 2, embedded_order = 0;
  bool fsal = false;
  StabilityBounds bounds;
  std::string note;
};

// All ARKODE method names: the 15 built-in explicit tables of SUNDIALS 6.4.1 and the project tables.
std::vector<std::string> arkode_method_names();
bool is_arkode_method(const std::string& name);
// Throws std::invalid_argument for an unknown name.
ButcherTable load_butcher_table(const std::string& name);
StabilityBounds stability_bounds(const ButcherTable& t);
StabilityBounds verlet_stability_bounds();
// Every method (verlet, leapfrog, all arkode:*), described.
std::vector<MethodDescription> describe_methods();
// Every valid integrator name, for messages.
std::vector<std::string> all_method_names();

}  // namespace arkdem
