// The scene as plain data: what a scene file describes, after validation and generator expansion.
// Nothing here computes physics; see contact/pair_params.hpp for the per-pair constants derived from it.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "arkdem/vec3.hpp"

namespace arkdem {

struct Material {
  std::string name;
  double density = 0;         // kg/m^3
  double youngs_modulus = 0;  // Pa
  double poisson_ratio = 0;   // -
};

enum class ContactModel { HertzMindlin, Linear };
enum class DampingModel { Calibrated, Musen };

// Material index used for the built-in rigid wall material (infinitely stiff, immovable).
inline constexpr int kRigidMaterial = -1;

struct Interaction {
  int material_a = 0, material_b = 0;  // indices into Scene::materials, or kRigidMaterial
  ContactModel model = ContactModel::HertzMindlin;
  DampingModel damping = DampingModel::Calibrated;
  double restitution = 1.0;
  double sliding_friction = 0.0;
  double rolling_friction = 0.0;
  double normal_stiffness = 0.0;      // N/m, linear model only
  double tangential_stiffness = 0.0;  // N/m, linear model only
  bool tensile_cutoff = false;        // total normal force clipped at 0 (the damping never pulls)
};

struct Particle {
  Vec3 position, velocity, angular_velocity;
  double radius = 0;
  int material = 0;
  bool fixed = false;  // immovable (a clamp): interacts, never moves or turns
  Vec3 force;          // constant applied force, N (a load); its work is booked with the external field's
};

// A solid bond between two particles (a beam of circular cross-section, docs/physics.md "Solid bonds").
struct Bond {
  std::uint32_t i = 0, j = 0;  // particle indices, i < j
  int material = 0;            // bond material: Young's modulus and Poisson ratio are used
  double diameter = 0;         // m, of the cross-section
  double tensile_strength = std::numeric_limits<double>::infinity();  // Pa
  double shear_strength = std::numeric_limits<double>::infinity();    // Pa
  double damping_ratio = 0;    // of each mode (axial, shear, twist, bending); 0 = undamped
};

struct PlaneWall {
  Vec3 point;
  Vec3 normal;  // unit, pointing into the half-space where particles live
  int material = kRigidMaterial;
};

struct Domain {
  Vec3 min, max;
  bool periodic[3] = {false, false, false};  // a periodic axis wraps positions instead of deactivating particles
  bool contains(const Vec3& p) const {
    for (int k = 0; k < 3; ++k)
      if (!periodic[k] && (p[k] < min[k] || p[k] > max[k])) return false;
    return true;
  }
};

// "verlet", "leapfrog" or "arkode:TABLE" (docs/scene-format.md); adaptive only for embedded ARKODE tables.
struct IntegratorSettings {
  std::string name = "verlet";
  bool adaptive = false;
  double rtol = 1e-6, atol = 1e-9;
  std::optional<double> min_step, max_step;  // adaptive mode
  std::string nvector = "arkdem";            // "arkdem" (the project's vector) or "serial" (Debian's, for comparison)
};

struct InstabilityLimits {
  double max_overlap_fraction = 0.25;  // overlap / smaller radius beyond which a run is declared unstable
  double energy_growth = 0.5;          // allowed excess energy, as a fraction of the reference energy
};

struct SimulatorSettings {
  double simulation_step = 0;                       // s; resolved (a fraction of the recommended step is resolved at load)
  std::optional<double> step_fraction_of_recommended;  // set when the file asked for a fraction
  double saving_step = 0;
  double end_time = 0;
  Vec3 external_acceleration;
  std::optional<Domain> domain;
  bool save_collisions = false;
  // Collisions that start within [t0, t1] are recorded (each followed to its end); default: the whole run.
  double collisions_from = 0, collisions_to = std::numeric_limits<double>::infinity();
  IntegratorSettings integrator;
  std::optional<double> neighbor_skin;  // m; default 0.5 x smallest radius
  // Particles are re-ordered in memory by cell (neighbor/reorder.hpp) at the first neighbour build and then every this many
  // rebuilds; 0 never. Default (unset): every kReorderEveryDefault rebuilds from kReorderMinParticles particles on.
  std::optional<long> reorder_every;
  InstabilityLimits instability;
  bool lock_rotation = false;  // particles never turn (tangential springs still act): translation-only studies
  // Whether the run books the elastic and dissipated energies (the energy balance, and with it the energy-growth
  // check). Off: those two are not computed (reported as NaN), the trajectory is bitwise the same, and the contact
  // pipeline skips the damping forces' and energies' bookkeeping (docs/scene-format.md).
  bool energy_balance = true;
};

struct Scene {
  std::vector<Material> materials;
  std::vector<Interaction> interactions;
  std::vector<Particle> particles;  // explicit particles first, then generators, in file order
  std::vector<PlaneWall> walls;
  std::vector<Bond> bonds;          // bonds of generators first (in generator order), then the 'bonds' list
  SimulatorSettings simulator;
  std::string source_json;  // the scene as run (JSON text), stored in the result file

  // Name of a material index (including the rigid one) for messages.
  std::string material_name(int m) const { return m == kRigidMaterial ? "rigid" : materials.at(m).name; }
};


}  // namespace arkdem
