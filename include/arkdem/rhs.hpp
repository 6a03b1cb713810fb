// DemSystem: the one physics entry point. It owns the state, the neighbour lists with their committed
// tangential histories, and evaluates forces and torques of the current state (contacts, walls, external field).
// Integrators are thin drivers over it: they move x, v, w and call compute_forces() / commit_history().
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "arkdem/contact/pair_params.hpp"
#include "arkdem/bond/beam_bond.hpp"
#include "arkdem/checkpoint.hpp"
#include "arkdem/field.hpp"
#include "arkdem/neighbor/cell_grid.hpp"
#include "arkdem/neighbor/compact.hpp"
#include "arkdem/scene.hpp"
#include "arkdem/state.hpp"

namespace arkdem {

// Loops shorter than this run on one thread: a parallel region costs more than it saves on a thousand items (measured: 1e3 particles ran slower on 2 threads than on 1).
// Results do not depend on it (every loop writes its own slots; reductions are order-independent or fixed-order).
inline constexpr std::size_t kParallelMin = 2048;

struct Energies {
  double kinetic_translational = 0, kinetic_rotational = 0, elastic = 0, dissipated = 0, external_work = 0;
  double elastic_bond = 0;  // stored in intact bonds
  // cumulative: elastic energy bonds held when they broke (lost with them), less the normal-spring energy of the
  // contacts that engaged at once because the freed particles overlapped (energy the switch-on creates)
  double released_by_breakage = 0;
  double removed = 0;  // kinetic energy carried out of the domain by deactivated particles
  // Energy not accounted for: positive when the system gained energy from nowhere.
  double excess(double initial_total) const {
    return kinetic_translational + kinetic_rotational + elastic + elastic_bond + dissipated + removed +
           released_by_breakage - initial_total - external_work;
  }
  double mechanical() const { return kinetic_translational + kinetic_rotational + elastic + elastic_bond; }
};

// The dynamic state a force evaluation reads: the system's own arrays (velocity Verlet) or an RK stage's.
struct StateView {
  const Vec3* x;
  const Vec3* v;
  const Vec3* w;          // null without rotation
  const Vec3* pair_hist;  // committed (or stage) tangential histories, one per candidate pair
  const Vec3* wall_hist;
  const BondState* bonds;  // committed (or stage) bond states, one per bond (unused without bonds)
};

struct ForceOutput {
  // per particle
  std::vector<Vec3> force, torque;                  // torque empty without rotation
  std::vector<Vec3> damping_force, damping_torque;  // their dissipative (viscous, rolling) parts
  // per candidate pair / wall pair
  // 1 while the contact is closed (after a rebuild, until the next evaluation: 1 where the history carried over is
  // not +0)
  std::vector<std::uint8_t> pair_touch, wall_touch;
  // new tangential histories (0 for open contacts); not written by an evaluation that updates the committed ones in
  // place (compute_forces' history_in_place: DemSystem::pair_history() are then the new ones)
  std::vector<Vec3> pair_history, wall_history;
  std::vector<Vec3> pair_rate, wall_rate;            // d(history)/dt = v_t (only with history, for ARKODE)
  // normal (signed: > 0 pushes apart) and tangential force magnitude of each closed contact; only when requested
  // (collision saving), and only the slots of touching contacts are meaningful
  std::vector<double> pair_fn, pair_ft, wall_fn, wall_ft;
  // per bond (empty without bonds)
  std::vector<BondState> bond_state, bond_rate;  // new state, and its rate (RK)
  std::vector<Vec3> bond_force, bond_moment;      // on the bond's second particle (moment without the lever torque)
  std::vector<std::uint8_t> bond_overloaded;      // the stresses reach a strength: the bond breaks at the commit
  double elastic_bond = 0;                        // J stored in intact bonds
  // totals over the system (summed block by block in a fixed order: independent of the thread count)
  double elastic = 0;  // J stored in the contacts (normal and tangential springs)
  double slip = 0;     // J lost to Coulomb slip in this evaluation (history advanced over h)
  double power = 0;    // W, dissipation rate (viscous, rolling, sliding; the RK formulation; 0 unless requested)
  double max_overlap_ratio = 0;  // max overlap / smaller radius
  // memory positions (DemSystem::user_id() gives the scene's numbers)
  std::int64_t max_overlap_particle = -1;
  std::int64_t nonfinite_particle = -1;  // the first active particle in memory with a non-finite x, v, w or force
  std::size_t touching = 0;        // contacts with positive overlap (particle and wall)
  std::size_t touching_pairs = 0;  // of which particle-particle
  std::size_t shortened = 0;       // springs shortened by the Coulomb limit in this evaluation
};

// Particles per block of the force sweep: fixed for a system (so that results do not depend on the thread count),
// larger for large systems. Contacts whose second particle lies in a later block go through a queue (a push written
// out and read back when that block is finished), and a block boundary is crossed by about a layer of particles'
// contacts whatever the block size, so the queued pushes fall as 1 / block size. In a bed of 1e5 particles the next
// layer is ~2500 particles on: 1024 -> 4096 measured 10 % faster on one thread and 29 % on two (third session), and
// 4096 -> 16384 another 7-8 % on one and two threads (the pushes' loop 36 % less time; fifteenth session,
// docs/performance.md; 32768 no faster, and 8192 slower than both 4096 and 16384 on a 70 560-particle lattice).
// The block's sums (per thread; 96 bytes a particle with the energy balance, 64 without: push_stride) are 1.5 MB
// then: 3 bytes per particle more at 1e6 on two threads. Small systems keep 1024 so that two threads still get
// several blocks each (2048 at 1e4: 20 % slower on two threads).
// Powers of two (after_build() finds a particle's block with a shift).
inline std::size_t sweep_block_size(std::size_t n) { return n >= 65536 ? 16384 : 1024; }

// Re-ordering of the particles in memory by cell (neighbor/reorder.hpp), unless the scene says otherwise
// (`"neighbor": {"reorder_every": K}`): from this many particles on (below, a system fits in cache and its user
// order is kept, which keeps small test scenes' memory order the scene's), at the first build and then every
// kReorderEveryDefault rebuilds (particles drift from their cells slowly; the re-ordering's sort costs about a tenth of a
// rebuild: 2.5 ms against 22 ms at 1e5, docs/performance.md).
inline constexpr std::size_t kReorderMinParticles = 4096;
// From this many particles the old neighbour list is released after a rebuild rather than kept for the next one,
// and the sweep's position records during a rebuild (peak memory; src/rhs.cpp update_neighbors_with).
inline constexpr std::size_t kReleaseListMin = std::size_t{1} << 18;
inline constexpr long kReorderEveryDefault = 20;

// A bond's particles, as memory positions (the scene's Bond holds the user's numbers).
struct BondEnds {
  std::uint32_t i, j;
};

// What contacts add to a particle: force, its dissipative part, torque, its dissipative part (one contact's, as the
// plain paths form it; sums and queues hold it packed, below).
struct alignas(32) Push {
  Vec3 f, fd, t, td;
};
// A block's sums of its particles' pushes, and one contact's push on a particle of a later block (which waits in
// its block's queue and is applied when that block is finished, in block order), are stored packed, holding only
// what is read: f (offset 0), fd where the energy balance is booked (3), t where the particles rotate (6 with the
// balance, 4 without) and td with both (9); padded to 4, 8 or 12 doubles, so that the vector sweep adds and stores
// whole 4-lane registers and, without the balance, a rotating particle's sum or push is one 64-byte line (96 bytes
// before, with zeros for the damping parts: the queue is also what crosses from one thread's blocks to the
// other's each step).
constexpr std::size_t push_stride(bool rot, bool energy) { return energy ? (rot ? 12 : 8) : (rot ? 8 : 4); }
constexpr std::size_t push_torque_at(bool energy) { return energy ? 6 : 4; }
// Storage for packed pushes: 64-byte lines, so that a push of 8 doubles is one line.
struct alignas(64) PushLine {
  double d[8];
};

// Per-block working set of the force sweep, reused from one evaluation to the next (grown at rebuilds only). On
// lines of its own: the blocks on either side of the threads' boundary are written by different cores.
struct alignas(64) BlockWork {
  std::vector<std::uint32_t> push_to;   // particle each queued push goes to (the first `queued` entries; the
  std::vector<PushLine> push;          // vectors only grow); the pushes, push_stride() doubles each
  std::size_t queued = 0;
  double elastic = 0, slip = 0, slip_power = 0, power = 0;
  double after = 0;  // the result of compute_forces' per-block pass
  std::size_t first_source = 0;  // the earliest block with a contact reaching this block's particles (set at builds)
  double seconds = 0;            // the block's sweep time, smoothed (balances the threads' block ranges)
  // the last sweep (DemSystem's sweep generation) that swept this block (atomic_ref)
  alignas(4) std::uint32_t swept = 0;
  // the same for its particles' position records (filled, and taken to fill)
  alignas(4) std::uint32_t filled = 0, filling = 0;
  std::size_t last_target = 0;   // the last block with a particle of this block's contacts (set at builds)
  double overlap_ratio = 0;
  std::int64_t overlap_particle = -1, nonfinite = -1;
  std::size_t touching = 0, touching_pairs = 0, shortened = 0;
};

class DemSystem {
 public:
  explicit DemSystem(Scene scene);  // by value: pass an rvalue to avoid holding the scene twice

  // The scene without its particle list (moved into state() and props(), and freed): materials, interactions,
  // walls, bonds, settings, source JSON.
  const Scene& scene() const { return scene_; }
  const ParticleProps& props() const { return props_; }
  const PairTable& pair_table() const { return table_; }
  State& state() { return state_; }
  const State& state() const { return state_; }
  const ForceOutput& forces() const { return out_; }
  bool rotation() const { return rotation_; }
  std::size_t block_size() const { return block_; }
  bool history() const { return history_; }
  double skin() const { return skin_; }
  std::size_t rebuilds() const { return rebuilds_; }
  const PairList& pairs() const { return pairs_; }
  const PeriodicBox& box() const { return box_; }
  // Position with the periodic wraps undone (continuous trajectory), for the work of the field and for analysis.
  Vec3 unwrapped(std::size_t i) const { return shift_.empty() ? state_.x[i] : state_.x[i] - shift_[i]; }
  const PairList& wall_pairs() const { return wall_pairs_; }
  // Memory order. Every per-particle array of the system (state, props, forces, lists) is in memory order, which
  // the system may change at neighbour rebuilds (reorder_every()); results, records and reports use the user's
  // numbering (the scene's particle order). user_id(k): the scene's number of the particle at memory position k;
  // memory_positions()[u]: the memory position of the scene's particle u (computed on each call: the system keeps
  // one map only, 4 bytes per particle).
  std::size_t user_id(std::size_t k) const { return user_id_.empty() ? k : user_id_[k]; }
  std::vector<std::uint32_t> memory_positions() const;
  bool reordered() const { return !user_id_.empty(); }  // false while memory order is the user's
  long reorder_every() const { return reorder_every_; }  // 0: never
  std::size_t reorders() const { return reorders_; }     // re-orderings that moved particles so far
  const std::vector<BondEnds>& bond_ends() const { return bond_ends_; }

  // Rebuilds the candidate lists if a pair may have closed by the skin, or a particle reached a wall, since the last
  // build (displacement2_limit(): with drift_centre() 0, if any particle may have moved more than skin/2). Positions
  // are wrapped into the periodic box at a rebuild (between rebuilds they move continuously).
  void update_neighbors(bool force_rebuild = false);
  // The same decision from the displacements' measure that the caller computed with drift_centre() (velocity
  // Verlet measures it while it drifts, saving a pass over the positions), and the sum of m dx of that drift: added
  // to the centre where the lists stay, dropped where they are rebuilt (the centre starts again at 0).
  void update_neighbors_with(double max_displacement2, const Vec3& mass_dx = {});
  // The largest displacements' measure that update_neighbors_with lets pass without a rebuild (-1 where none
  // passes): a caller may give it any number up to this one instead of a smaller exact one. The measure is max |e - u|^2 (e = x - x_build, u = drift_centre(); KickSums::max_d2). For any u
  // a pair approaches by at most 2 max|e - u| and a particle a wall by max|e| <= max|e - u| + |u|; so the lists miss
  // nothing while 2 sqrt(measure) and sqrt(measure) + |u| stay within skin - slack: measure <= the smaller of
  // room^2 / 4 and (room - |u|)^2. With u = 0 the plain test, 2 max|e| <= room. A centre that follows the particles'
  // common drift (a falling packing) lets them move together without rebuilds.
  // Without walls and periodic axes only the pairs' bound applies. A periodic box takes the walls' bound too: the
  // positions are wrapped at builds only, and so stay within a skin of the box.
  double displacement2_limit() const {
    const double room = skin_ - build_slack_;
    if (!(room > 0)) return -1.0;
    if (scene_.walls.empty() && !box_.any()) return 0.25 * (room * room);
    const double wall = room - norm(drift_centre());
    return wall > 0 ? std::min(0.25 * (room * room), wall * wall) : -1.0;
  }
  // The centre: the particles' mass-weighted drift since the last build as the integrator books it (the sums of m dx
  // of its drifts, through update_neighbors_with, over the system's mass); 0 where none books it (RK methods).
  Vec3 drift_centre() const { return total_mass_ > 0 ? drift_sum_ * (1.0 / total_mass_) : Vec3{}; }
  // (drift_sum_ stays 0 while drift_plain_: the centre is then 0)
  // Positions at the last build, in single precision (12 bytes per particle fewer); the rebuild test allows for
  // their rounding (build_slack_: room = skin - build_slack_ in displacement2_limit()).
  const std::vector<Vec3f>& positions_at_build() const { return x_at_build_; }
  // Forces and torques at the current state; `h` is the time over which the tangential history is advanced
  // with the current relative velocity (the step for velocity Verlet; 0 for an RK stage).
  void compute_forces(double h);
  // The same evaluation on another state (an RK stage); active flags and lists are the system's.
  void compute_forces(const StateView& s, double h);
  // Forces of the current state, then `after(k0, k1, forces)` on each block of block_size() particles as soon as its
  // forces are final, inside the same parallel pass (velocity Verlet's closing half kick streams the block while it
  // is in cache); returns the sum of after's values, block by block in order. Not with bonds (their forces come
  // after the sweep).
  // A pass may vouch for the finiteness of every active particle's state after it (`checked`: then the sweep's
  // own check of the block is skipped where `finite`, and finds the particle where not).
  // `forces`: the block's forces (particle k0 + i at [i]). With keep_damping = false nothing reads this evaluation's
  // damping forces and torques after the passes: a block finished by the thread that swept it, right after its
  // sweep, keeps them in that thread's buffer (forces() then holds them only for the other blocks); the force and
  // torque arrays are written as always (a begun velocity-Verlet step's settle reads them).
  struct BlockPassResult { double value = 0; bool checked = false, finite = true; };
  struct BlockForces { const Vec3* force; const Vec3* torque; const Vec3* damping_force; const Vec3* damping_torque; };
  using BlockPass = std::function<BlockPassResult(std::size_t, std::size_t, const BlockForces&)>;
  // With history_in_place the committed tangential histories are updated in place (no second buffer written and
  // swapped at the commit: commit_history() then keeps them), for velocity Verlet, which commits every evaluation.
  double compute_forces(double h, const BlockPass& after, bool keep_damping = true, bool history_in_place = false);
  StateView view() const;
  // Committed tangential histories (aligned with pairs() and wall_pairs()).
  std::vector<Vec3>& pair_history() { return pair_hist_; }
  std::vector<Vec3>& wall_history() { return wall_hist_; }
  const std::vector<Vec3>& pair_history() const { return pair_hist_; }
  const std::vector<Vec3>& wall_history() const { return wall_hist_; }
  // Makes the histories and bond states computed by the last compute_forces() the committed ones, and breaks the
  // bonds whose stresses reached a strength in it (returns how many broke).
  std::size_t commit_history();
  // Breaks the intact bonds found overloaded by the last compute_forces(); returns how many broke.
  std::size_t commit_bonds();
  // Bonds (scene order): committed state, and status: intact, broken, or inactive (a particle left the domain).
  enum class BondStatus : std::uint8_t { Intact = 0, Broken = 1, Inactive = 2 };
  const std::vector<BondParams>& bond_params() const { return bond_params_; }
  std::vector<BondState>& bond_state() { return bond_state_; }
  const std::vector<BondState>& bond_state() const { return bond_state_; }
  const std::vector<BondStatus>& bond_status() const { return bond_status_; }
  bool has_bonds() const { return !bond_params_.empty(); }
  // The RK path books dissipation from ForceOutput::power; velocity Verlet does not need it (its kick books the work
  // of the dissipative forces), so the rate is computed only when an integrator asks for it.
  // The same request makes the sweep write the histories' rates (pair_rate, wall_rate), which only RK needs.
  void request_dissipation_rate();
  // Per-contact normal and tangential forces in ForceOutput (pair_fn, ...), for collision saving.
  void request_contact_forces();
  bool contact_forces_requested() const { return need_contact_forces_; }
  // The particle contacts one by one (true) instead of a pack at a time through the vectorised kernel (the
  // default where the scene has one material and one normal law): the reference the fast path is tested against.
  void use_reference_kernel(bool on) { reference_kernel_ = on; }
  bool uses_vector_kernel() const {
    return !reference_kernel_ && !mixed_models_ && table_.n_materials == 1 && table_.lookup(0, 0) >= 0;
  }
  // The vector kernel at most `lanes` wide (0: the widest this processor runs; a portable build dispatches to 4-lane
  // AVX2 or 8-lane AVX-512 code where the processor has it; the build's own width is the narrowest), so that tests
  // can compare every width the machine can run.
  void limit_kernel_lanes(int lanes) { lane_limit_ = lanes; }
  // From how many particles a rebuild releases the old list and the sweep's position records (kReleaseListMin), so
  // that tests can run that path on a small system.
  void release_lists_from(std::size_t particles) { release_list_min_ = particles; }
  int kernel_lanes() const;  // contacts per law evaluation in the sweep: 1 (reference loop), 2, 4 or 8
  // The sweep's first block for each of nt threads (nt + 1 entries; blocks of block_size() particles), balanced by
  // the blocks' measured sweep times: where each thread starts sweeping (a thread out of blocks takes the last ones
  // left in another's range). A pass over the particles between sweeps (velocity Verlet's opening kick) takes the
  // same ranges, so that each thread finds most of its particles in its own cache.
  const std::vector<std::size_t>& thread_blocks(int nt);
  // For tests: these ranges (nt + 1 block numbers, rising, 0 to the block count) for nt threads instead of the
  // balanced ones; empty: balanced again. A thread given none sweeps only what it takes from the others.
  void set_thread_blocks(std::vector<std::size_t> split) { split_override_ = std::move(split); }
  // Deactivates particles whose centre left the simulation domain; returns how many did.
  std::size_t apply_domain();

  // The dynamic state for a checkpoint, handed to `out` without copying (a 1e6-particle system holds hundreds of
  // MB): out(name, const std::vector<T>&) for every array, out(name, double) and out(name, std::uint64_t) for
  // numbers; the names are SystemCheckpoint's (io/result_writer.cpp reads them back into one).
  template <class Out> void write_checkpoint(Out& out) const;
  // Restores a checkpoint into a system built from the same scene: afterwards the system is exactly where the saved
  // one was (lists, histories, bond states, last forces, energy account).
  void restore_checkpoint(const SystemCheckpoint& c);

  Energies energies() const;
  double initial_energy() const { return initial_energy_; }
  // Dissipated energy. Integrators add the work of the dissipative forces over each kick (exactly the kinetic
  // energy those forces removed) and the slip losses of each force evaluation.
  double& dissipated() { return dissipated_; }
  // The work of the external field and the applied forces, booked by the integrators as the particles move:
  // (m g + F) . dx per particle and step (the same total as (m g + F) . (x - x0), without storing x0).
  double& external_work() { return external_work_; }
  // (m g + F) . dx for the particles with an applied force, their displacements given as scale * v (velocity
  // Verlet's drift) or as x_new - x_old (an RK step); the field's part is field_work() per particle.
  double applied_force_work(double scale, const Vec3* v) const;
  double applied_force_work(const Vec3* x_old, const Vec3* x_new) const;
  double field_work(std::size_t i, const Vec3& dx) const {
    return arkdem::field_work(props_.mass[i], scene_.simulator.external_acceleration, dx);
  }

 private:
  template <class Law, bool Rot> void sweep(const StateView& s, double h);
  void bond_forces(const StateView& s, double h);
  void mark_bonded_pairs();
  // Re-orders the particles by cell (before a rebuild's list build): false if the order was already that.
  bool reorder_particles();
  // Moves every per-particle array to the memory order `order` (order[k] = the current position of the particle
  // that goes to position k; where = its inverse): state, props, shifts, last forces, loads, bond ends, user
  // numbers. Not the lists.
  void permute_particles(const std::vector<std::uint32_t>& order, const std::vector<std::uint32_t>& where);
  // The lists and their committed histories renumbered by `where` (where[old] = new position), kept sorted; a pair
  // whose ends swap order has its tangential history reversed (it is the second particle's slip relative to the
  // first).
  void renumber_lists(const std::vector<std::uint32_t>& where);
  void after_build();  // per-particle offsets, output sizes, bond masks and block work space of the current lists
  double engaging_contact_energy(std::uint32_t i, std::uint32_t j) const;  // normal spring energy at the current overlap  // flags the candidate pairs held by an intact bond (their contacts are off)

  Scene scene_;
  PairTable table_;
  ParticleProps props_;
  State state_;
  double external_work_ = 0;       // cumulative work of the field and the applied forces
  PeriodicBox box_;                // periodic axes of the domain (none without a domain)
  std::vector<Vec3> shift_;        // total shift added by wraps, per particle (empty without periodic axes)
  double dissipated_ = 0;
  double removed_ = 0;
  double initial_energy_ = 0;
  bool rotation_ = false, history_ = false;
  bool mixed_models_ = false;
  double skin_ = 0;
  PairList pairs_, wall_pairs_;
  std::vector<Vec3> pair_hist_, wall_hist_;
  std::vector<std::uint32_t> first_offsets_, wall_offsets_;  // row starts per particle
  std::vector<BlockWork> blocks_;                             // per block, reused
  std::vector<std::uint64_t> block_reach_;                    // after_build: the blocks each block's rows reach
  // per thread: the touching candidate pairs of the block it sweeps, in list order (room for contact_room_)
  std::vector<std::vector<std::uint32_t>> thread_contacts_;
  std::vector<std::vector<std::size_t>> thread_pending_;  // per thread: blocks swept, not yet finished
  std::vector<std::vector<std::uint32_t>> thread_walls_;  // per thread: the touching wall pairs of the block being swept
  std::vector<std::vector<PushLine>> thread_sums_;  // per thread: the sums of the block being swept (push_stride())
  // per thread: the damping forces and torques of the block it finishes right after its sweep (keep_damping_ false)
  std::vector<std::vector<Vec3>> thread_damping_;
  std::vector<PositionRadius> position_radius_;  // the sweep's: what the vector compaction reads
  std::vector<PositionRadius> wall_records_;     // per wall its point and its normal: the wall compaction's
  std::size_t contact_room_ = 0;  // candidates of the largest block
  std::vector<std::size_t> thread_split_, previous_split_;  // thread_blocks()
  std::vector<std::size_t> split_override_;  // set_thread_blocks()
  std::vector<double> block_cost_;
  std::vector<Vec3f> x_at_build_;
  double build_slack_ = 0;
  Vec3 drift_sum_{};        // the booked sums of m dx since the last build (checkpointed: the next test's centre)
  bool drift_plain_ = false;  // the centre is 0 until the next build (update_neighbors_with; checkpointed)
  double total_mass_ = 0;   // of every particle (drift_centre())
  std::size_t rebuilds_ = 0;
  std::uint32_t sweep_generation_ = 0;         // sweeps so far (wrapping; BlockWork::swept and filled)
  struct alignas(64) ThreadRange { std::uint64_t left = 0; };  // (a line each: every thread takes from its own)
  std::vector<ThreadRange> thread_ranges_;  // the sweep's blocks left per thread (atomic_ref)
  ForceOutput out_;
  double released_ = 0;                // elastic energy of bonds when they broke
  bool need_rate_ = false;
  bool need_contact_forces_ = false;
  bool reference_kernel_ = false;
  std::size_t block_ = 1024;  // sweep_block_size(n)
  std::size_t release_list_min_ = kReleaseListMin;
  // max |e - u|^2 over the active particles (e = x - x_build): the rebuild test's measure (KickSums::max_d2).
  double displacement_measure(const Vec3& u) const;
  // The per-pair arrays' room when they grow (src/rhs.cpp reserve_room): 1 / room_part() more.
  std::size_t room_part() const { return state_.size() >= release_list_min_ ? 10 : 4; }
  int lane_limit_ = 0;
  const BlockPass* after_ = nullptr;  // during compute_forces(h, after) only
  bool keep_damping_ = true;          // the same
  bool history_in_place_ = false;     // the same (compute_forces' history_in_place)
  bool committed_in_place_ = false;   // the last evaluation updated the committed histories (commit_history)
  std::vector<std::uint32_t> user_id_;  // user number of each memory position (empty: the same)
  long reorder_every_ = 0;
  std::size_t reorders_ = 0;
  std::vector<BondEnds> bond_ends_;    // per bond, memory positions
  std::vector<std::uint32_t> loaded_;  // particles with an applied force, ascending
  std::vector<Vec3> loaded_force_;     // their forces
  std::vector<BondParams> bond_params_;
  std::vector<BondState> bond_state_;
  std::vector<BondStatus> bond_status_;
  std::vector<std::uint64_t> bonded_keys_;  // (i << 32 | j) of intact bonds, sorted
  std::vector<std::uint8_t> pair_bonded_;   // per candidate pair
  std::vector<BondResult> bond_results_;    // scratch: per-bond results before their ordered application
  PairList scratch_, wall_scratch_;  // the next builds' lists (capacity kept)
  CellGridWork grid_work_;  // the list build's buffers, kept between rebuilds
};

template <class Out>
void DemSystem::write_checkpoint(Out& out) const {
  out("x", state_.x); out("v", state_.v); out("w", state_.w); out("active", state_.active);
  out("shift", shift_); out("x_at_build", x_at_build_); out("build_slack", build_slack_);
  out("drift_sum", std::vector<Vec3>{drift_sum_}); out("drift_plain", drift_plain_ ? 1.0 : 0.0);
  out("pairs_first", pairs_.first); out("pairs_second", pairs_.second);
  out("wall_pairs_particle", wall_pairs_.first); out("wall_pairs_wall", wall_pairs_.second);
  out("pair_history", pair_hist_); out("wall_history", wall_hist_);
  out("pair_rate", out_.pair_rate); out("wall_rate", out_.wall_rate);
  out("bond_state", bond_state_); out("bond_rate", out_.bond_rate);
  std::vector<std::uint8_t> status;  // per bond: small
  for (BondStatus b : bond_status_) status.push_back(static_cast<std::uint8_t>(b));
  out("bond_status", status);
  std::vector<double> energy;
  for (const BondResult& r : bond_results_) energy.push_back(r.energy);
  out("bond_energy", energy);
  out("force", out_.force); out("torque", out_.torque);
  out("damping_force", out_.damping_force); out("damping_torque", out_.damping_torque);
  out("elastic", out_.elastic); out("elastic_bond", out_.elastic_bond);
  out("dissipated", dissipated_); out("external_work", external_work_); out("removed", removed_); out("released", released_);
  out("initial_energy", initial_energy_);
  out("rebuilds", static_cast<std::uint64_t>(rebuilds_));
  out("order", user_id_);  // the user's number of each memory position (empty: the same order)
}

}  // namespace arkdem
