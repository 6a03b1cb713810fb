#include "arkdem/io/collisions.hpp"

#include <algorithm>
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
constexpr std::int64_t kIgnored = -2;  // row of a contact that began before the window: followed, never written
}  // namespace

CollisionRecorder::CollisionRecorder(DemSystem& sys, double from, double to, std::size_t chunk)
    : from_(from), to_(to), chunk_(chunk) {
  sys.request_contact_forces();
}

CollisionRecord CollisionRecorder::with_maxima(const Slot& s) const {
  CollisionRecord r = s.c.record;
  if (s.index != kNone) {
    const Max& m = (s.wall ? wall_max_ : pair_max_)[s.index];
    r.max_normal_force = m.normal;
    r.max_tangential_force = m.tangential;
    r.max_total_force = m.total;
  }
  return r;
}

// The lists were rebuilt: open collisions move to their pair's new position (found by key), their maxima with them;
// one whose pair is no longer a candidate cannot be in contact and ends now.
void CollisionRecorder::remap(const DemSystem& sys, double t) {
  rebuilds_seen_ = sys.rebuilds();
  std::unordered_map<std::uint64_t, std::int32_t> where;
  for (std::size_t s = 0; s < slots_.size(); ++s) {
    Slot& sl = slots_[s];
    if (!sl.used) continue;
    sl.c.record = with_maxima(sl);
    sl.index = kNone;
    where.emplace(sl.key, static_cast<std::int32_t>(s));
  }
  const PairList& pl = sys.pairs();
  const PairList& wl = sys.wall_pairs();
  pair_slot_.assign(pl.size(), -1);
  wall_slot_.assign(wl.size(), -1);
  pair_max_.resize(pl.size());
  wall_max_.resize(wl.size());
  if (where.empty()) return;
  auto attach = [&](std::uint64_t key, std::uint32_t index, std::vector<std::int32_t>& slot_of, std::vector<Max>& max) {
    const auto it = where.find(key);
    if (it == where.end()) return;
    Slot& sl = slots_[it->second];
    slot_of[index] = it->second;
    sl.index = index;
    max[index] = {sl.c.record.max_normal_force, sl.c.record.max_tangential_force, sl.c.record.max_total_force};
  };
  // keys are in the user's numbers (the system's memory order may have changed at this rebuild)
  auto uid = [&sys](std::uint32_t k) { return static_cast<std::uint32_t>(sys.user_id(k)); };
  for (std::size_t p = 0; p < pl.size(); ++p) {
    const std::uint32_t a = uid(pl.first[p]), b = uid(pl.second[p]);
    attach(pair_key(std::min(a, b), std::max(a, b)), static_cast<std::uint32_t>(p), pair_slot_, pair_max_);
  }
  for (std::size_t q = 0; q < wl.size(); ++q) attach(wall_key(uid(wl.first[q]), wl.second[q]), static_cast<std::uint32_t>(q), wall_slot_, wall_max_);
  for (std::size_t s = 0; s < slots_.size(); ++s)
    if (slots_[s].used && slots_[s].index == kNone) {
      const CollisionRecord& r = slots_[s].c.record;
      close(static_cast<std::int32_t>(s), {r.max_normal_force, r.max_tangential_force, r.max_total_force}, t);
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
    // the user's numbers, a < b
    r.particle_a = static_cast<std::int64_t>(std::min(sys.user_id(i), sys.user_id(j)));
    r.particle_b = static_cast<std::int64_t>(std::max(sys.user_id(i), sys.user_id(j)));
    r.contact_point = s.x[i] + arm_i;
  } else {
    const std::uint32_t i = sys.wall_pairs().first[index], k = sys.wall_pairs().second[index];
    const PlaneWall& w = sys.scene().walls[k];
    n = w.normal;
    const Vec3 arm = -dot(s.x[i] - w.point, n) * n;
    v_rel = s.v[i];
    if (s.has_rotation()) v_rel += cross(s.w[i], arm);
    r.particle_a = static_cast<std::int64_t>(sys.user_id(i));
    r.particle_b = wall_code(k);
    r.contact_point = s.x[i] + arm;
  }
  const double vn = dot(v_rel, n);
  r.normal_velocity = std::fabs(vn);
  r.tangential_velocity = std::sqrt(norm2(v_rel - vn * n));
  std::int32_t slot;
  if (!free_.empty()) { slot = free_.back(); free_.pop_back(); }
  else { slot = static_cast<std::int32_t>(slots_.size()); slots_.emplace_back(); }
  slots_[slot] = Slot{{r, ignored ? kIgnored : -1}, key_of(r), index, wall, true};
  (wall ? wall_max_ : pair_max_)[index] = {0, 0, 0};
  return slot;
}

void CollisionRecorder::close(std::int32_t slot, const Max& m, double t) {
  Slot& sl = slots_[slot];
  CollisionRecord& r = sl.c.record;
  r.max_normal_force = m.normal;
  r.max_tangential_force = m.tangential;
  r.max_total_force = m.total;
  r.time_end = t;
  if (sl.c.row >= 0) rewrites_.push_back(sl.c);
  else if (sl.c.row != kIgnored) finished_.push_back(r);
  recorded_ += sl.c.row != kIgnored;
  sl.used = false;
  free_.push_back(slot);
}

void CollisionRecorder::observe(const DemSystem& sys, double t) {
  if (sys.rebuilds() != rebuilds_seen_) remap(sys, t);
  const ForceOutput& f = sys.forces();
  // Before the window, contacts are followed (so that one already closed when the window opens is not taken for
  // a new collision) but never written; after it, new contacts are not followed.
  const bool before = t < from_, after = t > to_;
  // One streamed pass per list: a closed contact without a slot starts a collision, one with a slot updates its
  // maxima, an open contact with a slot ends it.
  auto pass = [&](const std::vector<std::uint8_t>& touch, std::vector<std::int32_t>& slot_of, std::vector<Max>& max,
                  const std::vector<double>& fn, const std::vector<double>& ft, bool wall) {
    for (std::size_t p = 0, np = touch.size(); p < np; ++p) {
      std::int32_t s = slot_of[p];
      if (touch[p]) {
        if (s < 0) {
          if (after) continue;
          s = slot_of[p] = start(sys, static_cast<std::uint32_t>(p), wall, t, before);
        }
        Max& m = max[p];
        const double a = fn[p], b = ft[p];
        m.normal = std::max(m.normal, a);
        m.tangential = std::max(m.tangential, b);
        m.total = std::max(m.total, std::sqrt(a * a + b * b));
      } else if (s >= 0) {
        close(s, max[p], t);
        slot_of[p] = -1;
      }
    }
  };
  pass(f.pair_touch, pair_slot_, pair_max_, f.pair_fn, f.pair_ft, false);
  pass(f.wall_touch, wall_slot_, wall_max_, f.wall_fn, f.wall_ft, true);
}

std::vector<OpenCollision> CollisionRecorder::open() const {
  std::vector<OpenCollision> out;
  for (const Slot& s : slots_)
    if (s.used) out.push_back({with_maxima(s), s.c.row});
  return out;
}

std::uint64_t CollisionRecorder::open_recorded() const {
  std::uint64_t k = 0;
  for (const Slot& s : slots_) k += s.used && s.c.row != kIgnored;
  return k;
}

void CollisionRecorder::assign_rows(std::int64_t row) {
  for (Slot& s : slots_)
    if (s.used && s.c.row == -1) s.c.row = row++;
}

void CollisionRecorder::restore(const std::vector<OpenCollision>& open) {
  slots_.clear();
  free_.clear();
  for (const OpenCollision& c : open) {
    CollisionRecord r = c.record;
    r.time_end = -1;
    slots_.push_back(Slot{{r, c.row}, key_of(r), kNone, r.particle_b < 0, true});
  }
  rebuilds_seen_ = std::numeric_limits<std::size_t>::max();  // attached to the lists at the next observation
}

}  // namespace arkdem
