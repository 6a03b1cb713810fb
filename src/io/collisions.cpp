#include "arkdem/io/collisions.hpp"

#include <cmath>
#include <unordered_map>

#include "arkdem/contact/geometry.hpp"
#include "arkdem/rhs.hpp"

namespace arkdem {

namespace {
constexpr std::uint64_t kWallBit = std::uint64_t{1} << 63;
std::uint64_t pair_key(std::uint32_t a, std::uint32_t b) { return std::uint64_t{a} << 32 | b; }
std::uint64_t wall_key(std::uint32_t particle, std::uint32_t wall) { return kWallBit | std::uint64_t{particle} << 32 | wall; }
std::uint64_t key_of(const CollisionRecord& r) {
  return r.particle_b < 0 ? wall_key(static_cast<std::uint32_t>(r.particle_a), static_cast<std::uint32_t>(-1 - r.particle_b))
                          : pair_key(static_cast<std::uint32_t>(r.particle_a), static_cast<std::uint32_t>(r.particle_b));
}
constexpr std::uint32_t kNoIndex = 0xffffffffu;
constexpr std::int64_t kIgnored = -2;  // row of a contact that began before the window: followed, never written
}  // namespace

CollisionRecorder::CollisionRecorder(DemSystem& sys, double from, double to, std::size_t chunk)
    : from_(from), to_(to), chunk_(chunk) {
  sys.request_contact_forces();
}

void CollisionRecorder::remap(const DemSystem& sys) {
  rebuilds_seen_ = sys.rebuilds();
  std::unordered_map<std::uint64_t, std::int32_t> where;
  for (std::size_t s = 0; s < slots_.size(); ++s)
    if (slots_[s].seen != 0) where.emplace(slots_[s].key, static_cast<std::int32_t>(s));
  for (Slot& s : slots_) s.index = kNoIndex;
  const PairList& pl = sys.pairs();
  const PairList& wl = sys.wall_pairs();
  pair_slot_.assign(pl.size(), -1);
  wall_slot_.assign(wl.size(), -1);
  if (where.empty()) return;
  for (std::size_t p = 0; p < pl.size(); ++p)
    if (auto it = where.find(pair_key(pl.first[p], pl.second[p])); it != where.end()) {
      pair_slot_[p] = it->second;
      slots_[it->second].index = static_cast<std::uint32_t>(p);
    }
  for (std::size_t q = 0; q < wl.size(); ++q)
    if (auto it = where.find(wall_key(wl.first[q], wl.second[q])); it != where.end()) {
      wall_slot_[q] = it->second;
      slots_[it->second].index = static_cast<std::uint32_t>(q);
    }
}

std::int32_t CollisionRecorder::start(const DemSystem& sys, std::uint32_t index, bool wall, double t, bool ignored) {
  const State& s = sys.state();
  const ParticleProps& pr = sys.props();
  CollisionRecord r;
  r.time_start = t;
  Vec3 v_rel, n;
  if (!wall) {
    const std::uint32_t i = sys.pairs().first[index], j = sys.pairs().second[index];
    const Vec3 d = sys.box().any() ? sys.box().min_image(s.x[i] - s.x[j]) : s.x[i] - s.x[j];
    const double dist = std::sqrt(norm2(d));
    n = d * (1.0 / dist);
    const double overlap = pr.radius[i] + pr.radius[j] - dist;
    const Vec3 arm_i = arm_of_first(pr.radius[i], overlap, n), arm_j = arm_of_second(pr.radius[j], overlap, n);
    v_rel = s.v[i] - s.v[j];
    if (s.has_rotation()) v_rel += cross(s.w[i], arm_i) - cross(s.w[j], arm_j);
    r.particle_a = i;
    r.particle_b = j;
    r.contact_point = s.x[i] + arm_i;
  } else {
    const std::uint32_t i = sys.wall_pairs().first[index], k = sys.wall_pairs().second[index];
    const PlaneWall& w = sys.scene().walls[k];
    n = w.normal;
    const Vec3 arm = -dot(s.x[i] - w.point, n) * n;
    v_rel = s.v[i];
    if (s.has_rotation()) v_rel += cross(s.w[i], arm);
    r.particle_a = i;
    r.particle_b = wall_code(k);
    r.contact_point = s.x[i] + arm;
  }
  const double vn = dot(v_rel, n);
  r.normal_velocity = std::fabs(vn);
  r.tangential_velocity = std::sqrt(norm2(v_rel - vn * n));
  std::int32_t slot;
  if (!free_.empty()) { slot = free_.back(); free_.pop_back(); }
  else { slot = static_cast<std::int32_t>(slots_.size()); slots_.emplace_back(); }
  slots_[slot] = Slot{{r, ignored ? kIgnored : -1}, key_of(r), index, wall, 0};
  return slot;
}

void CollisionRecorder::observe(const DemSystem& sys, double t) {
  if (sys.rebuilds() != rebuilds_seen_) remap(sys);
  const std::uint64_t gen = ++generation_;
  const ForceOutput& f = sys.forces();
  // Before the window, contacts are followed (so that one already closed when the window opens is not taken for
  // a new collision) but never written; after it, new contacts are not followed.
  const bool before = t < from_, after = t > to_;
  auto update = [&](std::int32_t slot, double fn, double ft) {
    CollisionRecord& r = slots_[slot].c.record;
    r.max_normal_force = std::max(r.max_normal_force, fn);
    r.max_tangential_force = std::max(r.max_tangential_force, ft);
    r.max_total_force = std::max(r.max_total_force, std::sqrt(fn * fn + ft * ft));
    slots_[slot].seen = gen;
  };
  for (std::size_t p = 0, np = f.pair_touch.size(); p < np; ++p) {
    if (!f.pair_touch[p]) continue;
    std::int32_t s = pair_slot_[p];
    if (s < 0) {
      if (after) continue;
      s = pair_slot_[p] = start(sys, static_cast<std::uint32_t>(p), false, t, before);
    }
    update(s, f.pair_fn[p], f.pair_ft[p]);
  }
  for (std::size_t q = 0, nw = f.wall_touch.size(); q < nw; ++q) {
    if (!f.wall_touch[q]) continue;
    std::int32_t s = wall_slot_[q];
    if (s < 0) {
      if (after) continue;
      s = wall_slot_[q] = start(sys, static_cast<std::uint32_t>(q), true, t, before);
    }
    update(s, f.wall_fn[q], f.wall_ft[q]);
  }
  // Open collisions not seen in contact now have ended.
  for (std::size_t s = 0; s < slots_.size(); ++s) {
    Slot& sl = slots_[s];
    if (sl.seen == 0 || sl.seen == gen) continue;
    sl.c.record.time_end = t;
    if (sl.c.row >= 0) rewrites_.push_back(sl.c);
    else if (sl.c.row != kIgnored) finished_.push_back(sl.c.record);
    recorded_ += sl.c.row != kIgnored;
    if (sl.index != kNoIndex) (sl.wall ? wall_slot_ : pair_slot_)[sl.index] = -1;
    sl.seen = 0;
    free_.push_back(static_cast<std::int32_t>(s));
  }
}

std::vector<OpenCollision> CollisionRecorder::open() const {
  std::vector<OpenCollision> out;
  for (const Slot& s : slots_)
    if (s.seen != 0) out.push_back(s.c);
  return out;
}

std::uint64_t CollisionRecorder::open_recorded() const {
  std::uint64_t k = 0;
  for (const Slot& s : slots_) k += s.seen != 0 && s.c.row != kIgnored;
  return k;
}

void CollisionRecorder::assign_rows(std::int64_t row) {
  for (Slot& s : slots_)
    if (s.seen != 0 && s.c.row == -1) s.c.row = row++;
}

void CollisionRecorder::restore(const std::vector<OpenCollision>& open) {
  slots_.clear();
  free_.clear();
  for (const OpenCollision& c : open) {
    CollisionRecord r = c.record;
    r.time_end = -1;
    slots_.push_back(Slot{{r, c.row}, key_of(r), kNoIndex, r.particle_b < 0, 1});
  }
  generation_ = 1;
  rebuilds_seen_ = std::numeric_limits<std::size_t>::max();  // remapped onto the lists at the next observation
}

}  // namespace arkdem
