#pragma once
// The interface of a bond law in the catalogue (bond_laws.hpp). The bond kernel
// (Simulation::compute_bonds) does what every law shares: the kinematics of the pair, the
// springs of the parallel bond updated in increments (P&C 2004 eqs. 8-11), the parallel contact
// while the bonded surfaces overlap, the breakage bookkeeping and the gather of the forces. The
// law decides, from one BondStep, whether the bond holds, which loads it applies and what energy
// it stores, slips or releases (BondResponse). A law is a struct with
//   static constexpr BondModel model; const char* key, summary, doc;
//   static constexpr bool releases_springs_at_break;  // the kernel releases the springs' energy
//       when the whole bond breaks (else the law reports it in BondResponse::released)
//   explicit Law(const Material&);
//   void prepare(Bonds&, const Particles&) const;        // its per-bond state, before the first step
//   template <bool Track> BondResponse update(Bonds&, std::size_t k, const BondStep&) const;
//   double stored_energy(const Bonds&, std::size_t k, const Particles&, const BondSection&) const;
// and `ParallelBondLaw springs` (the section, the failure test of the strengths, their rate
// dependence). docs/adding_a_law.md walks through adding one.
#include "agglo/bonds.hpp"
#include "agglo/scalar3.hpp"
#include "agglo/types.hpp"

namespace agglo {

// The bond's cross-section and springs. T = double, or double2 (two bonds at once in the bond
// kernel).
template <class T>
struct BondSectionOf {
  T radius;    // m, R-bar = lambda-bar min(R_a, R_b)
  T area;      // m^2, pi R-bar^2
  T inertia;   // m^4, I = pi R-bar^4 / 4
  T polar;     // m^4, J = pi R-bar^4 / 2
  T kn_area;   // N/m, k-bar_n A
  T ks_area;   // N/m, k-bar_s A
  T kn_inertia;  // N m/rad, k-bar_n I (bending)
  T ks_polar;    // N m/rad, k-bar_s J (twist)
  T inverse_area;         // 1/m^2
  T radius_over_inertia;  // 1/m^3, R-bar / I, turns a bending moment into a stress
  T radius_over_polar;    // 1/m^3, R-bar / J, turns a twist moment into a stress
};
using BondSection = BondSectionOf<double>;

// Lane l of a two-lane section.
inline BondSection lane(const BondSectionOf<double2>& s, int l) {
  return {s.radius[l],     s.area[l],     s.inertia[l],      s.polar[l],
          s.kn_area[l],    s.ks_area[l],  s.kn_inertia[l],   s.ks_polar[l],
          s.inverse_area[l], s.radius_over_inertia[l], s.radius_over_polar[l]};
}

// One bond at one step as the kernel hands it to the law: the pair's geometry and the springs'
// loads on a, updated as if the bond were whole, and the strengths at the bond's strain rate.
struct BondStep {
  S3 normal;               // unit normal, a to b
  S3 shear_velocity;       // m/s, relative velocity of b to a in the contact plane
  double spin = 0.0;       // rad, turn of the contact plane about the normal this step
  double dt = 0.0;         // s
  double normal_force = 0.0;  // N, F-bar_n, tension positive
  S3 shear_force;          // N, F-bar_s
  double twist_moment = 0.0;  // N m, M-bar_t about n
  S3 bending_moment;       // N m, M-bar_b
  BondSection section;
  double inverse_kn_area = 0.0;  // 1 / (k-bar_n A); with energy tracking only (else 0)
  double tensile_strength = 0.0, cohesion = 0.0;  // Pa, with the rate factor applied
};

// What the law decides for the bond this step.
struct BondResponse {
  BondStatus status = BondStatus::intact;
  double normal = 0.0, twist = 0.0;  // N and N m on a, applied along and about n
  S3 shear{0, 0, 0}, bending{0, 0, 0};
  bool still_acting = false;  // broken, yet still applying these loads (Bonds::acting)
  // energy budget, J (with energy tracking only): lost in slip this step, released by parts
  // that broke this step, stored in the bond after the step (counted while it acts intact)
  double slip = 0.0, released = 0.0, strain = 0.0;
};

}  // namespace agglo
