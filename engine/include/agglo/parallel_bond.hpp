#pragma once
// The parallel bond of Potyondy & Cundall 2004 (PFC3D): a cemented cylinder between two
// particles carrying force and moment, elastic until its tensile or Mohr–Coulomb shear
// strength is exceeded. Tension positive (PFC5 convention).
#include <cmath>

#include "agglo/bonds.hpp"
#include "agglo/material.hpp"
#include "agglo/types.hpp"

namespace agglo {

struct BondSection {
  double radius;    // m, R-bar = lambda-bar min(R_a, R_b)
  double area;      // m^2, pi R-bar^2
  double inertia;   // m^4, I = pi R-bar^4 / 4
  double polar;     // m^4, J = pi R-bar^4 / 2
  double kn_area;   // N/m, k-bar_n A
  double ks_area;   // N/m, k-bar_s A
  double kn_inertia;  // N m/rad, k-bar_n I (bending)
  double ks_polar;    // N m/rad, k-bar_s J (twist)
};

struct ParallelBondLaw {
  double modulus;                  // Pa, E-bar
  double inverse_stiffness_ratio;  // 1 / kappa-bar
  double radius_multiplier;        // lambda-bar
  double moment_factor;            // beta-bar
  double tan_friction_angle;       // tan phi-bar

  explicit ParallelBondLaw(const BondParameters& p)
      : modulus(p.effective_modulus),
        inverse_stiffness_ratio(1.0 / p.stiffness_ratio),
        radius_multiplier(p.radius_multiplier),
        moment_factor(p.moment_factor),
        tan_friction_angle(std::tan(p.friction_angle * pi / 180.0)) {}

  // P&C 2004 eqs. 5-6 with k-bar_n = E-bar / L, L = R_a + R_b (PFC's deformability method).
  [[nodiscard]] BondSection section(double ra, double rb) const {
    BondSection s{};
    s.radius = radius_multiplier * std::min(ra, rb);
    const double r2 = s.radius * s.radius;
    s.area = pi * r2;
    s.inertia = 0.25 * pi * r2 * r2;
    s.polar = 2.0 * s.inertia;
    const double kn = modulus / (ra + rb);
    const double ks = kn * inverse_stiffness_ratio;
    s.kn_area = kn * s.area;
    s.ks_area = ks * s.area;
    s.kn_inertia = kn * s.inertia;
    s.ks_polar = ks * s.polar;
    return s;
  }

  // Maximum tensile and shear stresses on the bond periphery (P&C 2004 eq. 7, tension
  // positive), then failure in the order tensile, shear (Mohr–Coulomb, tau_c = c - sigma_n
  // tan phi, never below zero).
  [[nodiscard]] BondStatus failure(const BondSection& s, double normal_force,
                                   double shear_force, double twist_moment,
                                   double bending_moment, double tensile_strength,
                                   double cohesion) const {
    const double sigma_n = normal_force / s.area;
    const double sigma = sigma_n + moment_factor * bending_moment * s.radius / s.inertia;
    if (sigma >= tensile_strength) return BondStatus::broken_tensile;
    const double tau = shear_force / s.area + moment_factor * std::abs(twist_moment) * s.radius / s.polar;
    const double tau_c = std::max(0.0, cohesion - sigma_n * tan_friction_angle);
    if (tau > tau_c) return BondStatus::broken_shear;
    return BondStatus::intact;
  }
};

}  // namespace agglo
