#pragma once
// The DEM engine: particles, parallel bonds and rigid walls advanced by a leapfrog (central
// difference) scheme, the scheme of PFC. Knows nothing of output formats, fragments or
// rendering; observers read its state between steps.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "agglo/bond_laws.hpp"
#include "agglo/bonds.hpp"
#include "agglo/contact_law.hpp"
#include "agglo/contact_laws.hpp"
#include "agglo/material.hpp"
#include "agglo/neighbours.hpp"
#include "agglo/particles.hpp"
#include "agglo/rolling_resistance.hpp"
#include "agglo/state_archive.hpp"
#include "agglo/timers.hpp"
#include "agglo/wall.hpp"

namespace agglo {

struct TimeStepEstimate {
  double critical = 0.0;       // s, min over particles of sqrt(m/k) and sqrt(I/k_rot)
  Index particle = 0;          // where it is reached
  bool rotational = false;     // whether the rotational oscillator set it
};

struct Energy {
  double kinetic_translational = 0.0;
  double kinetic_rotational = 0.0;
  double bond_strain = 0.0;
  double contact_strain = 0.0;  // particle-particle and particle-wall springs
  [[nodiscard]] double total() const {
    return kinetic_translational + kinetic_rotational + bond_strain + contact_strain;
  }
};

// The cumulative energy budget since construction (Simulation::energy_budget), J. With the
// energy at the current step (Simulation::energy()) it balances as
//   E_kinetic + E_bond_strain + E_contact_strain + damping + friction + bond_broken
//     = initial + wall_work + external_work   (= input())
// up to the integrator's O((omega dt)^2) oscillation; see energy_budget().
struct EnergyBudget {
  bool tracked = false;        // false when SimulationOptions::track_energy is off (all zero)
  double initial = 0.0;        // Energy::total() at construction (after the t = 0 forces)
  double damping = 0.0;        // viscous contact dashpots (normal, shear; pairs, walls) + local damping
  double friction = 0.0;       // Coulomb slip at contacts, plus shear springs lost at separation
  double bond_broken = 0.0;    // strain energy the bonds held when they broke
  double wall_work = 0.0;      // work of the moving walls on the particles
  double external_work = 0.0;  // work of add_load forces and gravity
  // The strain energies at the last force evaluation, summed from the kernels: energy()'s
  // bond_strain and contact_strain for the current step, at O(N) cost instead of a pass over
  // every bond and pair (they differ in the last bits).
  double bond_strain = 0.0, contact_strain = 0.0;
  [[nodiscard]] double input() const { return initial + wall_work + external_work; }
  [[nodiscard]] double dissipated() const { return damping + friction + bond_broken; }
  // (stored + dissipated) - input for the energy `e` of the same step
  [[nodiscard]] double error(const Energy& e) const { return e.total() + dissipated() - input(); }
  // the same with the budget's own strain energies and the kinetic energy of the step
  [[nodiscard]] double error(double kinetic) const {
    return kinetic + bond_strain + contact_strain + dissipated() - input();
  }
};

struct SimulationOptions {
  double time_step = 0.0;          // s; 0 = automatic (safety * critical)
  double safety = 0.2;             // factor on the critical step
  double impact_speed = 0.0;       // m/s, bounds the Hertz overlap in the time-step estimate
  double neighbour_skin = 0.0;     // m; 0 = 0.2 * mean radius (the skin LAMMPS users give granular runs)
  double runaway_speed = 0.0;      // m/s; 0 = 100 * max(initial speeds, wall speeds, 1 m/s)
  // Accumulate the terms of energy_budget() (10-20 % more CPU time in the loop of the bench
  // cases, agglo_bench --energy; without it the loop is the plain one). Impact runs turn it on.
  bool track_energy = false;
};

class Simulation {
 public:
  Simulation(Particles particles, Bonds bonds, std::vector<Wall> walls, const Material& material,
             const SimulationOptions& options);

  // Advances one step. Throws SimulationError when a particle blows up.
  void step();
  void run(std::uint64_t steps);

  [[nodiscard]] double time() const { return static_cast<double>(step_) * dt_; }
  [[nodiscard]] std::uint64_t step_count() const { return step_; }
  [[nodiscard]] double time_step() const { return dt_; }
  [[nodiscard]] const TimeStepEstimate& critical_step() const { return critical_; }
  // Why the step given in the options is above safety * critical ("" when it is not, or auto).
  [[nodiscard]] const std::string& time_step_warning() const { return time_step_warning_; }

  [[nodiscard]] const Particles& particles() const { return p_; }
  [[nodiscard]] Particles& particles() { return p_; }
  [[nodiscard]] const Bonds& bonds() const { return bonds_; }
  [[nodiscard]] const std::vector<Wall>& walls() const { return walls_; }
  [[nodiscard]] const Material& material() const { return material_; }
  [[nodiscard]] const NeighbourList& neighbours() const { return neighbours_; }

  // Force the particles exert on wall w in the last step (N), and its component along -normal
  // (the compressive load the wall carries).
  [[nodiscard]] Vec3 wall_force_vector(std::size_t w) const { return wall_force_[w]; }
  [[nodiscard]] double wall_force(std::size_t w) const { return -wall_force_[w].dot(walls_[w].normal); }

  [[nodiscard]] std::size_t bonds_broken() const { return broken_; }
  [[nodiscard]] double damage_ratio() const;

  // Energy at the current synchronised time (velocities at full steps, see step()).
  [[nodiscard]] Energy energy() const;
  // Translational plus rotational kinetic energy, J (cheaper than energy()).
  [[nodiscard]] double kinetic_energy() const;
  // Cumulative dissipation and input since construction; O(N) (a fixed-order sum of per-particle
  // accumulators). The terms are the work the leapfrog actually applies: each force evaluated
  // at step k acts through the synchronised velocity v_k = (v_{k-1/2} + v_{k+1/2}) / 2 for one
  // step (half a step at the first and at the current one), which makes the balance exact but
  // for the scheme's bounded shadow term, (dt^2 / 8) sum(|F|^2 / m + |T|^2 / I) now minus at
  // t = 0, and second-order terms where contacts open and close.
  [[nodiscard]] EnergyBudget energy_budget() const;
  [[nodiscard]] Vec3 linear_momentum() const;
  [[nodiscard]] Vec3 angular_momentum() const;  // about the origin, spin included

  // A constant external force on one particle (a load in a test, a point force of a user).
  void add_load(Index particle, const Vec3& force);
  // A uniform body acceleration (gravity), m/s^2.
  void set_gravity(const Vec3& g);

  // Particles driven at a prescribed velocity (the grips of a direct tension test, PFC's balls
  // of fixed velocity): each moves rigidly with its group and does not rotate, while its bonds
  // and contacts load the rest of the specimen. Returns the group's index. The grips' work
  // (-F . v summed over their particles) counts as wall_work in the energy budget; a particle
  // belongs to one group at most, and gravity is refused with driven particles (their weight
  // would be held by the grip but counted by the external work).
  std::size_t drive(const std::vector<Index>& particles, const Vec3& velocity);
  // Sum of the bond and contact forces on group g (N) at the last evaluation: what the rest of
  // the specimen pulls or pushes the grip with.
  [[nodiscard]] Vec3 driven_force(std::size_t g) const;

  // Restart: every array and number of the state (particles, bonds with their loads, strengths
  // and flat-joint elements, the neighbour pairs with their contact histories, the wall contacts,
  // the energy accumulators, loads, grips, the step and the time step) under "simulation/", and
  // back. A Simulation built on the archived particles, bonds and walls and then restored
  // (restore_simulation) steps on bit for bit as the saved one would have; the phase timers are
  // not state (they restart at zero).
  void save_state(StateArchive& archive) const;
  void restore_state(const StateArchive& archive);

  [[nodiscard]] const PhaseTimers& timers() const { return timers_; }
  void reset_timers() { timers_.reset(); }

  // The rule of PHYSICS.md: min over particles of sqrt(m / k_total) and sqrt(I / k_rot).
  static TimeStepEstimate estimate_critical_step(const Particles& p, const Bonds& bonds,
                                                 const std::vector<Wall>& walls,
                                                 const Material& material, double impact_speed);

 private:
  // Track: with the energy budget's accumulation (a compile-time switch, so that the loop
  // without it is the plain one)
  template <class Law, bool Track> void compute_contacts(const Law& law);
  template <class Law, bool Track> void compute_walls(const Law& law);
  template <class Law> double contact_energy(const Law& law) const;
  template <class Contact, class Bond, bool Track> void compute_bonds(const Contact& contact, const Bond& bond);
  void compute_forces();
  void rebuild_neighbours();
  void integrate();
  template <bool Track> void integrate_with();
  void apply_loads();
  void check_runaway();
  void resize_energy_slots();
  // the fields of the state a checkpoint holds beside the particles, bonds, walls and neighbours
  template <class Io, class Self> static void state_fields(const Io& io, Self& self);

  Particles p_;
  Bonds bonds_;
  std::vector<Wall> walls_;
  Material material_;
  ContactLaw contact_law_;  // the material's entry of the catalogue (contact_laws.hpp)
  BondLaw bond_law_;  // the material's entry of the catalogue (bond_laws.hpp)
  NeighbourList neighbours_;

  double dt_ = 0.0;
  TimeStepEstimate critical_;
  std::string time_step_warning_;
  std::uint64_t step_ = 0;
  std::size_t broken_ = 0;
  double runaway_speed_ = 0.0;

  std::vector<Vec3> wall_shear_;          // N, history per (particle, wall)
  std::vector<Vec3> wall_rolling_;        // N m, rolling-resistance moment per (particle, wall)
  std::vector<Vec3> wall_force_;          // N, per wall, last step
  std::vector<Vec3> wall_block_force_;    // per (block, wall) partial sums, fixed order
  std::vector<std::pair<Index, Vec3>> loads_;
  Vec3 gravity_ = Vec3::Zero();
  PhaseTimers timers_;

  // Energy budget (track_energy). Per particle, each written only by the thread that owns the
  // particle in a pass and summed in index order on demand, so the budget is the same on any
  // thread count. Contact and wall dashpots: the forces reach the particles like the forces
  // (the owner of a pair adds its side, the other side goes through a per-pair slot gathered
  // in integrate()), and integrate() takes their power at the synchronised velocity. The
  // dashpots of the bonds' parallel contacts are settled in the bond kernel itself, from the
  // pair's relative velocity, with the damping force of the previous step kept per bond (see
  // compute_bonds), so integrate() reads nothing per bond.
  bool track_energy_ = false;
  std::vector<Vec3> damp_force_, damp_torque_;           // this step's dashpot force and torque on i
  std::vector<Vec3> pair_damp_force_j_, pair_damp_torque_j_;  // j side of each neighbour pair
  std::vector<Vec3> bond_damp_force_;                    // N, last step's dashpot force on a (0: none)
  std::vector<Vec3> bond_damp_moment_;                   // N m, last step's dashpot moment on a (bond dashpots)
  std::vector<double> damp_power_;                       // W, damping power of i at the last step
  std::vector<double> damped_, friction_, bond_broken_energy_;  // J, cumulative per particle
  std::vector<double> bond_strain_, contact_strain_;     // J, per particle at the last evaluation
  double wall_power_ = 0.0, wall_work_ = 0.0;            // W at the last step, J cumulative
  // Driven particles (drive()): group per particle (-1: free), each group's velocity, members
  // (ascending) and the last interaction force of each driven particle.
  std::vector<std::int32_t> driven_group_;
  std::vector<Vec3> driven_velocity_;
  std::vector<std::vector<Index>> driven_members_;
  std::vector<Vec3> driven_particle_force_;
  double driven_power_ = 0.0;                            // W, the grips' power at the last step
  double initial_energy_ = 0.0;
  // Constant forces: the leapfrog's work of a constant force F is exactly F . (x_now - x_start).
  std::vector<Vec3> load_origin_;                        // position of each load's particle when added
  Vec3 gravity_origin_ = Vec3::Zero();                   // sum m x when gravity was last set
  double external_banked_ = 0.0;                         // work of earlier gravity settings
};

// The Simulation of a checkpoint's archive (Simulation::save_state), ready to step on. `material`
// must be the one it ran with (the caller checks the config); the options' time step is the
// archive's, whatever `options` says.
std::unique_ptr<Simulation> restore_simulation(const StateArchive& archive, const Material& material,
                                               const SimulationOptions& options);

// Resolved step: validates a user step against the critical one. Returns the step and, via
// `warning`, a message when it exceeds safety * critical; throws InputError above 2 * critical
// (the central-difference stability limit, 2/omega = 2 sqrt(m/k)).
double resolve_time_step(double requested, double safety, const TimeStepEstimate& est,
                         std::string* warning);

}  // namespace agglo
