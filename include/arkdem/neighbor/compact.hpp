// The force sweep's first pass over a range of candidate pairs of the neighbour list: which of them touch. A
// candidate touches where both particles are active, it is not a bonded pair, and the (minimum-image) distance of the
// centres is below the sum of the radii. Its index goes to the contact list (in candidate order), its touch flag is
// set, and its new tangential history (and history rate) is zeroed: a touching contact's is written by the kernel
// (with CompactOutput::in_place, only a candidate that touched at the last evaluation and touches no more).
// Two implementations of the same test: a plain loop (the reference) and an 8-candidate AVX-512 loop that a portable
// build calls where the processor has it. Both compute the squared distance and the squared radius sum with the same
// IEEE operations in the same order, so their contact lists and flags are identical.
#pragma once
#include <cstddef>
#include <cstdint>

#include "arkdem/neighbor/periodic.hpp"
#include "arkdem/vec3.hpp"

namespace arkdem {

// A particle's centre and radius in one aligned record (NaN radius: inactive), what the vector loop reads: one
// 32-byte load per particle instead of four gathered doubles.
struct alignas(32) PositionRadius {
  double x, y, z, r;
};

struct CompactInput {
  const std::uint32_t* first;   // the candidates' particles (first < second)
  const std::uint32_t* second;
  const Vec3* x;
  const double* radius;
  const std::uint8_t* active;
  const PositionRadius* position_radius;  // the same positions and radii, NaN radius where inactive (what the vector
                                          // loop reads; null: the plain loop)
  const std::uint8_t* bonded;   // per candidate, 1 for a bonded pair (never a contact); null without bonds
  PeriodicBox box;              // minimum image on its periodic axes
};

struct CompactOutput {
  std::uint32_t* contacts;      // room for p1 - p0 entries
  std::uint8_t* touch;          // per candidate
  Vec3* history;                // per candidate, zeroed; null without tangential history
  Vec3* rate;                   // per candidate, zeroed; null unless history rates are wanted
  // `history` is the committed history, which the kernel then updates in place (velocity Verlet): a touching
  // candidate's is the kernel's input and is kept, and of the others only those whose flag in `touch` is still set
  // (they touched at the last evaluation, so theirs may be non-zero) are zeroed; every other one is zero already.
  // Not with `rate`.
  bool in_place = false;
};

// The candidates [p0, p1); returns how many touch (their indices are out.contacts[0 ..)).
std::uint32_t compact_reference(const CompactInput& in, std::uint32_t p0, std::uint32_t p1, const CompactOutput& out);
// The same, eight candidates at a time where the processor has AVX-512 (F, DQ, VL).
std::uint32_t compact(const CompactInput& in, std::uint32_t p0, std::uint32_t p1, const CompactOutput& out);
// Whether compact() runs the 8-candidate loop on this processor.
bool compact_vectorised();

// The same first pass over a range of the wall list: a (particle, plane wall) candidate touches where the particle is
// active and dot(x - point, normal) < r (the centre closer to the plane than the radius). The touching candidates'
// indices go to out.contacts, every candidate's touch flag is set and its history (and rate) zeroed. The 8-candidate
// loop computes the distance with the plain loop's operations in its order. Both read each wall's point and normal as
// two records of `wall_records` (point, 0 and normal, 0 per wall).
struct WallCompactInput {
  const std::uint32_t* particle;  // per wall candidate
  const std::uint32_t* wall;
  const Vec3* x;
  const double* radius;
  const std::uint8_t* active;
  const PositionRadius* wall_records;     // 2 per wall
  const PositionRadius* position_radius;  // as CompactInput's (null: the plain loop)
};
std::uint32_t compact_walls_reference(const WallCompactInput& in, std::uint32_t q0, std::uint32_t q1,
                                      const CompactOutput& out);
std::uint32_t compact_walls(const WallCompactInput& in, std::uint32_t q0, std::uint32_t q1, const CompactOutput& out);

}  // namespace arkdem
