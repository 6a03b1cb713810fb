// Collision saving: one record per collision, a collision being one continuous contact of a particle pair or of a
// particle and a wall (docs/results-format.md "/collisions"). The recorder watches the committed state after every
// simulator step (the same for every integrator) and hands finished records out in chunks, so memory is bounded by
// the contacts open at a time plus one chunk.
#pragma once
#include <cstdint>
#include <limits>
#include <vector>

#include "arkdem/vec3.hpp"

namespace arkdem {

class DemSystem;

// Walls are encoded in particle_b as -1 - wall index (wall 0 -> -1, wall 1 -> -2, ...).
inline std::int64_t wall_code(std::uint32_t wall) { return -1 - static_cast<std::int64_t>(wall); }

struct CollisionRecord {
  std::int64_t particle_a = 0, particle_b = 0;  // a < b for particle pairs
  double time_start = 0;                        // first step at which the contact is closed
  double time_end = -1;                         // first step at which it is open again; -1 while still in contact
  double max_total_force = 0, max_normal_force = 0, max_tangential_force = 0;  // N, over the steps in contact
  double normal_velocity = 0;      // |relative velocity . n| at the contact point, at first touch
  double tangential_velocity = 0;  // |tangential part of the relative velocity| at first touch
  Vec3 contact_point;              // at first touch: the middle of the overlap (on the plane for a wall)
};

// A collision still open, with the row it already has in the file (-1 if none; -2 for a contact that began before
// the window, followed but never written): kept in the checkpoint, so that a continued run goes on with it and
// rewrites that row when it ends.
struct OpenCollision {
  CollisionRecord record;
  std::int64_t row = -1;
  bool written() const { return row != -2; }
};

class CollisionRecorder {
 public:
  // Records collisions starting within [from, to]; requests per-contact forces from `sys`.
  CollisionRecorder(DemSystem& sys, double from, double to, std::size_t chunk = 4096);

  // After each step (the state, histories and forces of time t are committed).
  void observe(const DemSystem& sys, double t);
  // Finished records waiting to be written (in order of their end); the caller writes and clears them.
  std::vector<CollisionRecord>& finished() { return finished_; }
  bool chunk_full() const { return finished_.size() >= chunk_; }
  // Finished collisions that already have a row in the file (written open by an earlier part of a continued run):
  // the caller rewrites those rows and clears the list.
  std::vector<OpenCollision>& rewrites() { return rewrites_; }
  // Open collisions (for the end of the run and the checkpoint), and restoring them in a continued run.
  std::vector<OpenCollision> open() const;
  std::uint64_t open_recorded() const;  // open ones that will be written (inside the window)
  // Gives open collisions without a row the rows first_row, first_row + 1, ... (in the order of open()).
  void assign_rows(std::int64_t first_row);
  void restore(const std::vector<OpenCollision>& open);
  std::uint64_t recorded() const { return recorded_ + open_recorded(); }  // collisions written or to be written
  void set_chunk(std::size_t chunk) { chunk_ = chunk; }

 private:
  // Cold data of an open collision; the running maxima live in per-candidate arrays (hot, streamed each step).
  struct Slot {
    OpenCollision c;
    std::uint64_t key;
    std::uint32_t index;  // position in the system's candidate list (pairs or wall pairs); kNone after a restore
    bool wall;
    bool used;
  };
  struct Max {
    double normal, tangential, total;
  };
  static constexpr std::uint32_t kNone = 0xffffffffu;
  void remap(const DemSystem& sys, double t);  // after a neighbour rebuild
  std::int32_t start(const DemSystem& sys, std::uint32_t index, bool wall, double t, bool ignored);
  void close(std::int32_t slot, const Max& m, double t);
  CollisionRecord with_maxima(const Slot& s) const;

  double from_, to_;
  std::size_t chunk_;
  std::vector<Slot> slots_;
  std::vector<std::int32_t> free_;
  std::vector<std::int32_t> pair_slot_, wall_slot_;  // per candidate, -1 when no open collision
  std::vector<Max> pair_max_, wall_max_;             // per candidate, meaningful while its slot is open
  std::size_t rebuilds_seen_ = std::numeric_limits<std::size_t>::max();
  std::uint64_t recorded_ = 0;
  std::vector<CollisionRecord> finished_;
  std::vector<OpenCollision> rewrites_;
};

}  // namespace arkdem
