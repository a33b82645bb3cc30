#pragma once
// Bonds as flat arrays, whatever their law (bond_laws.hpp): each carries the springs of the
// parallel bond (Potyondy & Cundall 2004), sorted by (a, b) with a < b so that each particle a
// owns a contiguous range [start[a], start[a+1]).
#include <cstdint>
#include <vector>

#include "agglo/flat_joint_state.hpp"
#include "agglo/types.hpp"

namespace agglo {

enum class BondStatus : std::uint8_t { intact = 0, broken_tensile = 1, broken_shear = 2 };

struct Bonds {
  std::vector<Index> a, b;                 // particle indices, a < b
  std::vector<double> rest_length;         // m, centre distance at installation
  // Loads: current while intact, the values it failed under once broken.
  std::vector<double> normal_force;        // N, F-bar_n, tension positive
  std::vector<Vec3> shear_force;           // N, F-bar_s acting on a
  std::vector<double> twist_moment;        // N m, M-bar_t acting on a (about n)
  std::vector<Vec3> bending_moment;        // N m, M-bar_b acting on a
  std::vector<double> tensile_strength;    // Pa, sigma-bar_c
  std::vector<double> cohesion;            // Pa, c-bar
  std::vector<BondStatus> status;
  std::vector<double> break_time;          // s, -1 while intact
  std::vector<double> strain_rate;         // 1/s, the bond's filtered normal strain rate (rate-dependent strength)
  // Index of the bond's pair in the neighbour list (no_pair if absent), refreshed at every
  // rebuild: the bond kernel computes the pair's contact there, sharing its geometry.
  std::vector<Index> pair;
  static constexpr Index no_pair = ~Index{0};
  // For a law whose broken bonds may go on acting (a flat joint still pressed): 1 while bond k
  // acts, intact or not. Empty for laws whose bonds act exactly while intact.
  std::vector<std::uint8_t> acting;
  // The per-bond state of the laws that keep more than the springs' loads (empty otherwise);
  // each law's state type sits in its own header.
  FlatJointState flat_joint;

  // CSR by a (size N+1): bonds of particle p as 'a' are start[p]..start[p+1].
  std::vector<Index> start;
  // CSR by b: b_list[b_start[p]..b_start[p+1]] are the bonds where p is 'b'.
  std::vector<Index> b_start, b_list;
  // Per-bond output slot for the b side, gathered per particle in a fixed order.
  std::vector<Vec3> slot_force_b, slot_torque_b;

  std::size_t initial_count = 0;

  [[nodiscard]] std::size_t size() const { return a.size(); }
  // Whether bond k applies loads: intact, or broken but still acting (see `acting`).
  [[nodiscard]] bool acts(std::size_t k) const {
    return status[k] == BondStatus::intact || (!acting.empty() && acting[k] != 0);
  }
  [[nodiscard]] std::size_t broken_count() const;
  [[nodiscard]] std::size_t broken_count(BondStatus mode) const;
};

struct Particles;
struct BondParameters;

// Installs a bond between every pair whose surface gap |x_b - x_a| - R_a - R_b is below
// `installation_gap`, assigns strengths from the material's distributions keyed by `seed`, and
// builds the CSR tables. Linear in the number of particles (linked cells).
Bonds install_bonds(const Particles& p, const BondParameters& bp, std::uint64_t seed);

// Builds the CSR tables for bonds already sorted by (a, b); used by install_bonds and by tests
// that craft bonds by hand.
void finalize_bonds(Bonds& bonds, std::size_t particle_count);

// Appends a bond (a < b after swapping) with zero load; call finalize_bonds afterwards.
void add_bond(Bonds& bonds, const Particles& p, Index a, Index b, double tensile_strength,
              double cohesion);

// The bonds among a subset of the particles (the largest fragment relaunched by a repeated
// impact): `new_index[i]` is particle i's index in the subset, or Bonds::no_pair where it is left
// out, increasing with i so that the (a, b) order holds. Every kept bond keeps its state (loads,
// strengths, broken or intact, a flat joint's elements): the damage accumulates. initial_count
// becomes the number of bonds kept.
Bonds bonds_among(const Bonds& bonds, const std::vector<Index>& new_index, std::size_t particle_count);

// Turns the bonds' vector loads (shear force, bending moment) and a flat joint's axis and element
// forces with a rigid rotation of their particles, so the rotated specimen carries the same loads.
void rotate_bonds(Bonds& bonds, const Eigen::Matrix3d& rotation);

}  // namespace agglo
