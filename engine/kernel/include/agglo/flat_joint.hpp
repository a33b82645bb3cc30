#pragma once
// A flat-jointed bond after Potyondy 2012 (ARMA 12-501, "A flat-jointed bonded-particle material
// for hard rock"; PFC5's flat-joint model): the bond's interface, a disc of radius R-bar, is
// split into N elements (sectors of one ring here) that break one at a time. A broken element
// still carries compression and, by Coulomb friction, shear: a partly broken interface keeps
// resisting bending on its compressed side, which is what lets flat-jointed materials reach the
// UCS / tensile-strength ratios of rock that parallel bonds (Potyondy & Cundall 2004) miss.
//
// The interface's deformation is carried by the parallel bond's own springs, read as
// displacements: F_n = k_n A delta_n, M_b = k_n I theta_b, F_s = k_s A u_s, M_t = k_s J theta_t
// as if the interface were whole (the bond kernel updates them in increments as before). Element
// e, centred at r_e = rho d_e in the interface plane (d_e at angle 2 pi e / N from the joint's
// axis t, which turns with the contact plane), with w_e = r_e x n and area A_e = A / N, then has
//   F_n,e = F_n / N + A_e (M_b . w_e) / I          (tension positive)
// because its normal opening is delta_n + theta_b . w_e. rho = R-bar / sqrt(2) makes
// sum A_e w_e w_e^T = I in the plane for any N >= 3, so the whole joint has exactly the parallel
// bond's normal, shear, bending and twist stiffness. Per element:
//   bonded: F_n,e either sign, F_s,e = F_s / N; breaks in tension if F_n,e / A_e >= sigma_c, in
//     shear if |F_s| / A + beta |M_t| R-bar / J > c - sigma_e tan(phi) (at least 0);
//   broken: F_n,e = min(0, F_n,e) (compression only), |F_s,e| <= mu max(0, -F_n,e).
// The joint's loads on a: F_n = sum F_n,e, M_b = sum F_n,e w_e, F_s = sum F_s,e, M_t = M_t * (bonded
// fraction). When the last element breaks the bond counts as broken (damage ratio, fragments),
// but, as in PFC5, the broken joint goes on pressing its faces together while any element is in
// compression: its compressed side still resists rotation (the grains interlock instead of
// rolling). Once every element is in tension the joint has opened and the pair becomes an ordinary
// contact. A broken element keeps its own shear force, loaded by the joint's shear increments
// and capped by Coulomb (a slip history, as at contacts), so the joint never gives back more
// than it took. (Simplification against PFC5: one ring of elements.)
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "agglo/bond_law.hpp"
#include "agglo/bonds.hpp"
#include "agglo/contact_plane.hpp"
#include "agglo/coulomb_slip.hpp"
#include "agglo/material.hpp"
#include "agglo/parallel_bond.hpp"
#include "agglo/particles.hpp"
#include "agglo/strength.hpp"
#include "agglo/types.hpp"

namespace agglo {

struct FlatJointLoads {
  double normal = 0.0;         // N, on a along n, tension positive
  Vec3 shear = Vec3::Zero();   // N, on a
  double twist = 0.0;          // N m, on a about n
  Vec3 bending = Vec3::Zero(); // N m, on a
  bool compressed = false;     // some broken element is closed, loaded or not (a broken joint still acts)
  // energy budget (J): lost in the broken elements' slip this step, released by the elements
  // that broke this step, and stored in the joint after the step
  double slip = 0.0, released = 0.0, strain = 0.0;
  // bit e set when element e broke this step in tension, or in shear
  std::uint8_t broke_tensile = 0, broke_shear = 0;
};

// The whole joint's springs: k-bar_n A, k-bar_s A, k-bar_s J.
struct FlatJointSprings {
  double kn_area = 0.0, ks_area = 0.0, ks_polar = 0.0;
};

struct FlatJointLaw {
  static constexpr int max_elements = 8;  // the bonded elements are the bits of one byte
  int elements = 0;          // N, 3..8
  double friction = 0.0;     // mu of the broken elements (the contacts' friction)
  double moment_factor = 1.0;
  double tan_friction_angle = 0.0;
  bool tension_cutoff = false;  // an element's tensile limit min(sigma_c, c / tan phi), as the parallel bond's

  [[nodiscard]] std::uint8_t all_bonded() const {
    return static_cast<std::uint8_t>((1u << elements) - 1u);
  }

  // Updates `bonded` (bit e set while element e is bonded) and the broken elements' shear forces
  // `element_shear` (N of them, on a, already turned with the contact plane) for this step's
  // interface springs, the joint's shear increment k-bar_s A dt v_s being `shear_increment`;
  // fills `out` with the loads the joint applies and its energy terms. Returns intact while any
  // element is bonded, else the mode of the last element to break (tensile for a joint already
  // broken). `axis` is a unit vector in the plane.
  BondStatus update(std::uint8_t& bonded, const Vec3& axis, const Vec3& n, double normal_force, const Vec3& shear_force,
                    const Vec3& shear_increment, double twist_moment, const Vec3& bending_moment, double radius,
                    const FlatJointSprings& k, double tensile_strength, double cohesion, Vec3* element_shear,
                    FlatJointLoads& out) const {
    const int count = elements;
    const double area = pi * radius * radius;
    const double element_area = area / count;
    double fne[max_elements];
    Vec3 we[max_elements];
    element_forces(axis, n, normal_force, bending_moment, radius, fne, we);
    const Vec3 share = shear_force / count;
    const double kn_e = k.kn_area / count, ks_e = k.ks_area / count;
    out = FlatJointLoads{};
    // the shear stress is uniform over the interface (the bonded elements share F_s)
    const double tau = shear_force.norm() / area +
                       moment_factor * std::abs(twist_moment) * radius / (0.5 * area * radius * radius);
    BondStatus last = BondStatus::intact;
    const double tensile_limit =
        tension_cutoff ? mohr_coulomb_tensile_limit(tensile_strength, cohesion, tan_friction_angle) : tensile_strength;
    for (int e = 0; e < count; ++e) {
      const auto bit = static_cast<std::uint8_t>(1u << e);
      if (!(bonded & bit)) {
        element_shear[e] += shear_increment / count;
        continue;
      }
      const double sigma = fne[e] / element_area;
      BondStatus mode = BondStatus::intact;
      if (sigma >= tensile_limit) mode = BondStatus::broken_tensile;
      else if (tau > std::max(0.0, cohesion - sigma * tan_friction_angle)) mode = BondStatus::broken_shear;
      if (mode == BondStatus::intact) continue;
      bonded = static_cast<std::uint8_t>(bonded & ~bit);
      last = mode;
      if (mode == BondStatus::broken_tensile) out.broke_tensile = static_cast<std::uint8_t>(out.broke_tensile | bit);
      else out.broke_shear = static_cast<std::uint8_t>(out.broke_shear | bit);
      // an opening element's normal spring lets go; its shear goes on as its own history
      if (fne[e] > 0.0) out.released += 0.5 * fne[e] * fne[e] / kn_e;
      if (k.ks_polar > 0.0) out.released += 0.5 * twist_moment * twist_moment / k.ks_polar / count;  // its twist share
      element_shear[e] = share;
    }
    int intact = 0;
    for (int e = 0; e < count; ++e) {
      if (bonded & (1u << e)) {
        ++intact;
        out.normal += fne[e];
        out.bending += fne[e] * we[e];
        out.shear += share;
        continue;
      }
      const double f = std::min(0.0, fne[e]);
      out.compressed = out.compressed || fne[e] <= 0.0;  // closed (at rest counts): not yet opened
      out.normal += f;
      out.bending += f * we[e];
      Vec3& fs = element_shear[e];  // Coulomb slip, as at contacts
      out.slip += cap_with_slip(fs, fs - shear_increment / count, -friction * f, ks_e);
      out.shear += fs;
    }
    out.twist = twist_moment * intact / count;
    out.strain = strain_energy(bonded, fne, twist_moment, share, k, element_shear);
    if (bonded == 0) return last == BondStatus::intact ? BondStatus::broken_tensile : last;
    return BondStatus::intact;
  }

  // The joint's elastic energy for its current springs and element states (energy budget).
  [[nodiscard]] double strain_energy(std::uint8_t bonded, const Vec3& axis, const Vec3& n, double normal_force,
                                     const Vec3& shear_force, double twist_moment, const Vec3& bending_moment,
                                     double radius, const FlatJointSprings& k, const Vec3* element_shear) const {
    double fne[max_elements];
    Vec3 we[max_elements];
    element_forces(axis, n, normal_force, bending_moment, radius, fne, we);
    return strain_energy(bonded, fne, twist_moment, shear_force / elements, k, element_shear);
  }

 private:
  // F_n,e = F_n / N + A_e (M_b . w_e) / I at r_e = rho d_e, rho = R / sqrt 2, w_e = r_e x n.
  void element_forces(const Vec3& axis, const Vec3& n, double normal_force, const Vec3& bending_moment, double radius,
                      double* fne, Vec3* we) const {
    const int count = elements;
    const double area = pi * radius * radius;
    const double inertia = 0.25 * area * radius * radius;
    const double rho = radius / std::sqrt(2.0);
    const Vec3 u = n.cross(axis);
    for (int e = 0; e < count; ++e) {
      const double phi = 2.0 * pi * e / count;
      we[e] = (rho * (std::cos(phi) * axis + std::sin(phi) * u)).cross(n);
      fne[e] = normal_force / count + (area / count) * bending_moment.dot(we[e]) / inertia;
    }
  }

  // sum over the elements of F_n,e^2 / (2 k_n,e) (bonded, or broken and closed) and
  // |F_s,e|^2 / (2 k_s,e) (the bonded share, or the broken element's own), plus the bonded
  // fraction's twist M_t^2 / (2 k_s J): for a whole joint exactly the parallel bond's energy.
  [[nodiscard]] double strain_energy(std::uint8_t bonded, const double* fne, double twist_moment, const Vec3& share,
                                     const FlatJointSprings& k, const Vec3* element_shear) const {
    const int count = elements;
    const double kn_e = k.kn_area / count, ks_e = k.ks_area / count;
    double e_sum = 0.0;
    int intact = 0;
    for (int e = 0; e < count; ++e) {
      if (bonded & (1u << e)) {
        ++intact;
        e_sum += 0.5 * fne[e] * fne[e] / kn_e + 0.5 * share.squaredNorm() / ks_e;
      } else {
        const double f = std::min(0.0, fne[e]);
        e_sum += 0.5 * f * f / kn_e + 0.5 * element_shear[e].squaredNorm() / ks_e;
      }
    }
    if (k.ks_polar > 0.0) e_sum += 0.5 * twist_moment * twist_moment / k.ks_polar * intact / count;
    return e_sum;
  }
};

// The flat joint in the catalogue (`[material.bond] model = "flat_joint"`): the parallel bond's
// springs read as the interface's displacements, FlatJointLaw deciding per element. Its per-bond
// state is Bonds::flat_joint (FlatJointState) and Bonds::acting (a broken joint still pressed).
struct FlatJointModel {
  static constexpr BondModel model = BondModel::flat_joint;
  static constexpr const char* key = "flat_joint";
  static constexpr const char* summary = "flat-jointed bond (Potyondy 2012, PFC5): N interface elements that break one at a time and, broken, carry compression and friction";
  static constexpr const char* doc = "docs/models/flat_joint.md";
  // the elements release their energy as they break (BondResponse::released)
  static constexpr bool releases_springs_at_break = false;

  ParallelBondLaw springs;
  FlatJointLaw joint;
  double slit_fraction = 0.0;  // phi_S

  explicit FlatJointModel(const Material& m) : springs(m.bond), slit_fraction(m.bond.flat_joint_slit_fraction) {
    joint.elements = m.bond.flat_joint_elements;
    joint.friction = m.contact.friction;
    joint.moment_factor = m.bond.moment_factor;
    joint.tan_friction_angle = std::tan(m.bond.friction_angle * pi / 180.0);
    joint.tension_cutoff = m.bond.tension_cutoff;
  }

  // Each flat joint starts whole (but for its slits), its axis any direction in the interface
  // plane; state that the bonds bring along (a restart, a test) is kept.
  void prepare(Bonds& bonds, const Particles& p) const {
    const std::size_t m = bonds.size();
    FlatJointState& fj = bonds.flat_joint;
    if (fj.bonded.size() != m || fj.axis.size() != m) {
      fj.axis.resize(m);
      fj.bonded.assign(m, joint.all_bonded());
      for (std::size_t k = 0; k < m; ++k) {
        const Vec3 nrm = (p.position[bonds.b[k]] - p.position[bonds.a[k]]).normalized();
        const Vec3 seed = std::abs(nrm.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
        fj.axis[k] = (seed - seed.dot(nrm) * nrm).normalized();
        // slit elements, drawn per element from the pair's indices (the same for any run order)
        for (int e = 0; e < joint.elements; ++e) {
          const std::uint64_t draw = mix64((static_cast<std::uint64_t>(bonds.a[k]) << 32 ^ bonds.b[k]) * 8 + e + 0x5117);
          if (uniform_open01(draw) < slit_fraction) fj.bonded[k] = static_cast<std::uint8_t>(fj.bonded[k] & ~(1u << e));
        }
        if (fj.bonded[k] == 0) fj.bonded[k] = 1;  // a joint needs one bonded element to be a bond
        if (bonds.status[k] != BondStatus::intact) fj.bonded[k] = 0;
      }
    }
    if (bonds.acting.size() != m) {
      bonds.acting.resize(m);
      for (std::size_t k = 0; k < m; ++k) bonds.acting[k] = bonds.status[k] == BondStatus::intact ? 1 : 0;
    }
    if (fj.shear.size() != m * static_cast<std::size_t>(joint.elements))
      fj.shear.assign(m * static_cast<std::size_t>(joint.elements), Vec3::Zero());
    if (fj.initial.size() != m) fj.initial = fj.bonded;
    if (fj.broken_tensile.size() != m) fj.broken_tensile.assign(m, 0);
    if (fj.broken_shear.size() != m) fj.broken_shear.assign(m, 0);
  }

  template <bool Track>
  [[nodiscard]] BondResponse update(Bonds& bonds, std::size_t k, const BondStep& in) const {
    Vec3& axis = bonds.flat_joint.axis[k];
    const Vec3 n(in.normal.x, in.normal.y, in.normal.z);
    rotate_with_contact_plane(axis, n, in.spin);
    axis = (axis - axis.dot(n) * n).normalized();
    Vec3* element_shear = &bonds.flat_joint.shear[k * static_cast<std::size_t>(joint.elements)];
    for (int e = 0; e < joint.elements; ++e) rotate_with_contact_plane(element_shear[e], n, in.spin);
    const BondSection& s = in.section;
    const Vec3 increment = (s.ks_area * in.dt) * Vec3(in.shear_velocity.x, in.shear_velocity.y, in.shear_velocity.z);
    FlatJointLoads loads;
    BondResponse out;
    out.status = joint.update(bonds.flat_joint.bonded[k], axis, n, in.normal_force,
                              Vec3(in.shear_force.x, in.shear_force.y, in.shear_force.z), increment, in.twist_moment,
                              Vec3(in.bending_moment.x, in.bending_moment.y, in.bending_moment.z), s.radius,
                              {s.kn_area, s.ks_area, s.ks_polar}, in.tensile_strength, in.cohesion, element_shear, loads);
    if constexpr (Track) {
      out.slip = loads.slip;
      out.released = loads.released;
      out.strain = loads.strain;
    }
    if (loads.broke_tensile | loads.broke_shear) {
      FlatJointState& fj = bonds.flat_joint;
      fj.broken_tensile[k] = static_cast<std::uint8_t>(fj.broken_tensile[k] | loads.broke_tensile);
      fj.broken_shear[k] = static_cast<std::uint8_t>(fj.broken_shear[k] | loads.broke_shear);
    }
    out.normal = loads.normal;
    out.twist = loads.twist;
    out.shear = load(loads.shear);
    out.bending = load(loads.bending);
    out.still_acting = loads.compressed;
    return out;
  }

  [[nodiscard]] double stored_energy(const Bonds& bonds, std::size_t k, const Particles& p, const BondSection& s) const {
    const Vec3 nrm = (p.position[bonds.b[k]] - p.position[bonds.a[k]]).normalized();
    return joint.strain_energy(bonds.flat_joint.bonded[k], bonds.flat_joint.axis[k], nrm, bonds.normal_force[k],
                               bonds.shear_force[k], bonds.twist_moment[k], bonds.bending_moment[k], s.radius,
                               {s.kn_area, s.ks_area, s.ks_polar},
                               &bonds.flat_joint.shear[k * static_cast<std::size_t>(joint.elements)]);
  }
};

}  // namespace agglo
