// Velocity Verlet's kick and drift over a range of particles: v += c F/m, w += c M/I, then (with a drift) x += drift v.
// Two implementations of the same arithmetic: a plain loop (the reference) and a 4-particle AVX2 loop that a
// portable build calls where the processor has AVX2. Each particle's new x, v and w are bitwise the reference's (the
// same IEEE operations, element by element); the three sums below are added in another order (lanes), so they agree
// with the reference to rounding.
#pragma once
#include <cstddef>
#include <cstdint>

#include "arkdem/vec3.hpp"

namespace arkdem {

// The arrays a kick reads and writes, as plain doubles (Vec3 arrays are x0 y0 z0 x1 ...). w, t, td null without
// rotation; fd and td null where no work of the damping forces is wanted (KickSums::work is then 0).
struct KickArrays {
  double* x; double* v; double* w;
  const double* f; const double* t; const double* fd; const double* td;
  const double* inv_mass; const double* inv_inertia; const double* mass;
  const float* x_build;  // positions at the last neighbour build
  const std::uint8_t* active;
  Vec3 field;  // the external acceleration (its work over the drift: field_work(), arkdem/field.hpp)
  // The displacement measure's centre u (KickSums::max_d2): any vector; the system's own drift since the last build
  // (DemSystem::drift_centre()) keeps the measure small where the particles move together.
  Vec3 centre{};
};

struct KickSums {
  // The work of the dissipative forces over the kick, c F_d . (v_old + v_new) / 2 without the factor c / 2 (and the
  // same for the dissipative torques): exactly the kinetic energy they removed.
  double work = 0;
  // With a drift: the displacements' measure since the last neighbour build, the largest |e - u|^2 over the
  // particles, e = x - x_build, u = KickArrays::centre, as ((0 + d_x^2) + d_y^2) + d_z^2 (d = e - u). With u = 0 the
  // largest squared displacement; the rebuild test (DemSystem::displacement2_limit) allows for u.
  double max_d2 = 0;
  double field = 0;   // with a drift: the work of the external field over it
  Vec3 mass_dx{};     // with a drift: the sum of m dx over it (the system's drift since the build: DemSystem)
  // kick_twice only: whether every active particle's new x and w are finite (a non-finite x, v, w, force or torque
  // before it gives a non-finite new x or w)
  bool finite = true;
};

// The active particles of [k0, k1); drift = 0: the kick alone.
KickSums kick_reference(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1);
// The same, four particles at a time where the processor has AVX2.
KickSums kick(const KickArrays& a, double c, double drift, std::size_t k0, std::size_t k1);
// Whether kick() runs the 4-particle loop on this processor.
bool kick_vectorised();

// The numbers kick_twice keeps per chunk of its opening kick and drift: work, max_d2, field, mass_dx (3).
inline constexpr std::size_t kKickParts = 6;

// Two kicks in one pass over [k0, k1): kick(a, c1, 0, k0, k1) (a step's closing half kick, whose sums it returns),
// then kick(a, c2, drift, ...) over each chunk of `chunk` particles from k0 (the next step's opening half kick and
// drift; chunk j's sums into parts[kKickParts j ..]: work, max_d2, field, mass_dx). The same numbers, bitwise, as those calls
// one after the other (the particles are independent, and each sum keeps its lanes and order); the arrays are read
// once instead of twice. `chunk` a multiple of 4. Its `finite` covers the whole range.
// d2_limit: a chunk's max_d2 is exact where it exceeds d2_limit; where it does not, parts[kKickParts j + 1] may be any number
// from the exact one up to d2_limit (a bound that is cheaper to form). A neighbour list's rebuild test, which asks
// only whether the displacements exceed its limit, is then decided as by the exact numbers; d2_limit < 0: exact.
KickSums kick_twice(const KickArrays& a, double c1, double c2, double drift, std::size_t k0, std::size_t k1,
                    std::size_t chunk, double* parts, double d2_limit = -1);

}  // namespace arkdem
