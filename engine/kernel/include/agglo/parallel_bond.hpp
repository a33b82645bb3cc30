#pragma once
// The parallel bond of Potyondy & Cundall 2004 (PFC3D): a cemented cylinder between two
// particles carrying force and moment, elastic until its tensile or Mohr–Coulomb shear
// strength is exceeded. Tension positive (PFC5 convention). ParallelBondLaw is the bond's section,
// springs, failure test and rate dependence, which the flat joint shares; ParallelBondModel is
// the law's entry in the catalogue (bond_laws.hpp, `[material.bond] model = "parallel"`).
#include <cmath>

#include "agglo/bond_law.hpp"
#include "agglo/bonds.hpp"
#include "agglo/material.hpp"
#include "agglo/particles.hpp"
#include "agglo/scalar3.hpp"
#include "agglo/types.hpp"

namespace agglo {

struct ParallelBondLaw {
  double modulus;                  // Pa, E-bar
  double inverse_stiffness_ratio;  // 1 / kappa-bar
  double radius_multiplier;        // lambda-bar
  double moment_factor;            // beta-bar
  double tan_friction_angle;       // tan phi-bar
  double rate_coefficient;         // C of the strength's rate dependence (0 = none)
  double rate_reference;           // 1/s, the rate below which strength is static
  double rate_time_constant;       // s, of the low-pass filter on the bond's strain rate
  bool tension_cutoff;             // tensile limit min(sigma-bar_c, c-bar / tan phi-bar)

  explicit ParallelBondLaw(const BondParameters& p)
      : modulus(p.effective_modulus),
        inverse_stiffness_ratio(1.0 / p.stiffness_ratio),
        radius_multiplier(p.radius_multiplier),
        moment_factor(p.moment_factor),
        tan_friction_angle(std::tan(p.friction_angle * pi / 180.0)),
        rate_coefficient(p.rate_coefficient),
        rate_reference(p.rate_reference),
        rate_time_constant(p.rate_time_constant),
        tension_cutoff(p.tension_cutoff) {}

  // The tensile limit of a bond of strengths (sigma_c, c): with the cut-off, the stress where
  // its Mohr-Coulomb line tau_c = c - sigma tan phi reaches zero, if that is lower. Beyond it the
  // bond has no shear strength left, so the line's end is a tensile strength (Hoek & Martin 2014,
  // the tension cut-off of the Mohr-Coulomb criterion).
  [[nodiscard]] double tensile_limit(double tensile_strength, double cohesion) const {
    return tension_cutoff ? mohr_coulomb_tensile_limit(tensile_strength, cohesion, tan_friction_angle) : tensile_strength;
  }

  // One step of the bond's filtered strain rate: an exponential moving average of the signed
  // normal strain rate `rate` (v_rel . n / L) with time constant tau (backward Euler, stable for
  // any step): vibration about a steady loading averages out, the loading rate remains.
  [[nodiscard]] double filtered_rate(double previous, double rate, double dt) const {
    if (!(rate_time_constant > 0.0)) return rate;
    return previous + dt / (rate_time_constant + dt) * (rate - previous);
  }

  [[nodiscard]] bool rate_dependent() const { return rate_coefficient > 0.0; }

  // Dynamic increase factor of the bond strengths at the bond's own normal strain rate (1/s):
  // DIF = 1 + C log10(max(rate, rate_0) / rate_0), the semi-logarithmic rate term of Johnson &
  // Cook 1983 (there with ln) that fits the dynamic increase factor of rock and mortar below
  // their transition rate (e.g. Grote, Park & Zhou 2001, Int. J. Impact Eng. 25; the review of
  // Zhang & Zhao 2014, Rock Mech. Rock Eng. 47). Applied to the tensile strength and the
  // cohesion alike.
  [[nodiscard]] double strength_factor(double strain_rate) const {
    if (!(rate_coefficient > 0.0) || !(strain_rate > rate_reference)) return 1.0;
    return 1.0 + rate_coefficient * std::log10(strain_rate / rate_reference);
  }

  template <class T>
  [[nodiscard]] T bond_radius(T ra, T rb) const {
    return radius_multiplier * vmin(ra, rb);
  }

  [[nodiscard]] BondSection section(double ra, double rb) const {
    return section(ra, rb, 1.0 / (bond_radius(ra, rb) * (ra + rb)));
  }

  // P&C 2004 eqs. 5-6 with k-bar_n = E-bar / L, L = R_a + R_b (PFC's deformability method).
  // Evaluated per bond and step (cheaper than storing it). `inverse_product` must be
  // 1 / (R-bar (R_a + R_b)), computed by the caller so it can share that division.
  template <class T>
  [[nodiscard]] BondSectionOf<T> section(T ra, T rb, T inverse_product) const {
    BondSectionOf<T> s{};
    s.radius = bond_radius(ra, rb);
    const T length = ra + rb;
    const T inverse_radius = inverse_product * length;
    const T r2 = s.radius * s.radius;
    s.area = pi * r2;
    s.inertia = 0.25 * pi * r2 * r2;
    s.polar = 2.0 * s.inertia;
    const T inverse_r2 = inverse_radius * inverse_radius;
    s.inverse_area = inverse_r2 * (1.0 / pi);
    s.radius_over_inertia = 4.0 / pi * inverse_r2 * inverse_radius;
    s.radius_over_polar = 0.5 * s.radius_over_inertia;
    const T kn = modulus * inverse_product * s.radius;  // E-bar / L
    const T ks = kn * inverse_stiffness_ratio;
    s.kn_area = kn * s.area;
    s.ks_area = ks * s.area;
    s.kn_inertia = kn * s.inertia;
    s.ks_polar = ks * s.polar;
    return s;
  }

  // Maximum tensile and shear stresses on the bond periphery (P&C 2004 eq. 7, tension
  // positive), then failure in the order tensile, shear (Mohr–Coulomb, tau_c = c - sigma_n
  // tan phi, never below zero):
  //   tensile if sigma = F_n/A + beta |M_b| R/I >= sigma_c (tensile_limit with the cut-off),
  //   shear   if tau = |F_s|/A + beta |M_t| R/J > tau_c.
  // The vectors enter as squared norms and the tests are rearranged so the common intact case
  // needs no square root.
  [[nodiscard]] BondStatus failure(const BondSection& s, double normal_force, double shear_force_squared,
                                   double twist_moment, double bending_moment_squared, double tensile_strength,
                                   double cohesion) const {
    const double sigma_n = normal_force * s.inverse_area;
    const double tensile_slack = tensile_limit(tensile_strength, cohesion) - sigma_n;  // what bending may still add
    const double bending = moment_factor * s.radius_over_inertia;
    if (tensile_slack <= 0.0 || bending * bending * bending_moment_squared >= tensile_slack * tensile_slack)
      return BondStatus::broken_tensile;
    const double tau_c = std::max(0.0, cohesion - sigma_n * tan_friction_angle);
    const double shear_slack = tau_c - moment_factor * std::abs(twist_moment) * s.radius_over_polar;
    if (shear_slack < 0.0 ||
        shear_force_squared * s.inverse_area * s.inverse_area > shear_slack * shear_slack)
      return BondStatus::broken_shear;
    return BondStatus::intact;
  }
};

// The parallel bond in the catalogue: the springs are the bond, it fails by P&C 2004 eq. 7 and,
// broken, no longer acts. No per-bond state beyond the springs'.
struct ParallelBondModel {
  static constexpr BondModel model = BondModel::parallel;
  static constexpr const char* key = "parallel";
  static constexpr const char* summary = "parallel bond (Potyondy & Cundall 2004, PFC3D): elastic cemented cylinder, tensile and Mohr-Coulomb shear failure";
  static constexpr const char* doc = "docs/models/parallel_bond.md";
  // the springs' energy goes at once when the bond breaks (the kernel's released_at_break)
  static constexpr bool releases_springs_at_break = true;

  ParallelBondLaw springs;
  double kappa;  // k-bar_n / k-bar_s
  explicit ParallelBondModel(const Material& m) : springs(m.bond), kappa(1.0 / springs.inverse_stiffness_ratio) {}

  void prepare(Bonds& /*bonds*/, const Particles& /*particles*/) const {}

  template <bool Track>
  [[nodiscard]] BondResponse update(Bonds& /*bonds*/, std::size_t /*k*/, const BondStep& in) const {
    BondResponse out;
    out.status = springs.failure(in.section, in.normal_force, norm2(in.shear_force), in.twist_moment,
                                 norm2(in.bending_moment), in.tensile_strength, in.cohesion);
    out.normal = in.normal_force;
    out.shear = in.shear_force;
    out.twist = in.twist_moment;
    out.bending = in.bending_moment;
    if constexpr (Track) {
      // 1 / (k-bar_s A) = kappa / (k-bar_n A), 1 / (k-bar_n I) = 4 pi / (A k-bar_n A),
      // 1 / (k-bar_s J) = 2 pi kappa / (A k-bar_n A)
      const double ia = in.section.inverse_area;
      const double fn = in.normal_force, mt = in.twist_moment;
      out.strain = 0.5 * in.inverse_kn_area *
                   (fn * fn + kappa * norm2(in.shear_force) + 2.0 * pi * kappa * ia * mt * mt + 4.0 * pi * ia * norm2(in.bending_moment));
    }
    return out;
  }

  // The elastic energy bond k holds now (Simulation::energy()).
  [[nodiscard]] double stored_energy(const Bonds& bonds, std::size_t k, const Particles& /*p*/, const BondSection& s) const {
    const double fn = bonds.normal_force[k];
    const double mt = bonds.twist_moment[k];
    return 0.5 * fn * fn / s.kn_area + 0.5 * bonds.shear_force[k].squaredNorm() / s.ks_area + 0.5 * mt * mt / s.ks_polar +
           0.5 * bonds.bending_moment[k].squaredNorm() / s.kn_inertia;
  }
};

}  // namespace agglo
