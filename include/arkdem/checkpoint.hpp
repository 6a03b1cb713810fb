// Everything a run needs to go on bit-exactly from where it stopped (docs/results-format.md "/checkpoint"):
// the system's dynamic state, its neighbour lists with their committed histories, the forces the next velocity
// Verlet kick uses, the energy account, the integrator's own state, the step count, and the open collisions.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "arkdem/bond/beam_bond.hpp"
#include "arkdem/io/collisions.hpp"
#include "arkdem/neighbor/cell_grid.hpp"
#include "arkdem/state.hpp"

namespace arkdem {

// Read back from a result file (DemSystem::write_checkpoint names the fields for writing).
struct SystemCheckpoint {
  State state;
  std::vector<Vec3> shift;         // periodic wraps so far
  std::vector<Vec3f> x_at_build;   // positions at the last neighbour build (single precision)
  double build_slack = 0;          // the displacement test's allowance for that rounding
  Vec3 drift_sum{};                // the booked sum of m dx since that build (DemSystem::update_neighbors_with)
  bool drift_plain = false;        // the rebuild test's centre held at 0 until the next build
  PairList pairs, wall_pairs;
  std::vector<Vec3> pair_history, wall_history;
  std::vector<BondState> bond_state;
  std::vector<std::uint8_t> bond_status;
  std::vector<double> bond_energy;  // of the last evaluation (booked when a bond breaks or leaves)
  std::vector<Vec3> force, torque, damping_force, damping_torque;  // of the last evaluation
  std::vector<Vec3> pair_rate, wall_rate;                          // of the last evaluation (an RK first stage)
  std::vector<BondState> bond_rate;
  double elastic = 0, elastic_bond = 0;
  double dissipated = 0, external_work = 0, removed = 0, released = 0, initial_energy = 0;
  std::uint64_t rebuilds = 0;
  std::vector<std::uint32_t> order;  // user number of each memory position (empty: memory order is the user's)
};

struct RunCheckpoint {
  SystemCheckpoint system;  // filled when read; written straight from the system (ResultWriter::finish)
  std::uint64_t steps = 0;  // simulator steps done
  double time = 0;          // simulated time reached
  double step = 0;          // simulation step
  std::string integrator;
  std::vector<double> integrator_state;  // Integrator::save_state()
  std::vector<OpenCollision> open_collisions;
  std::uint64_t collision_rows = 0;  // rows already in /collisions
};

}  // namespace arkdem
