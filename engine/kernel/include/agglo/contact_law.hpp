#pragma once
// Contact laws between unbonded surfaces (particle-particle and particle-wall). One struct per
// law; each is a small inline kernel so the step loop can be specialised on it without virtual
// calls. See docs/physics.md and PHYSICS.md for the equations.
#include <algorithm>
#include <cmath>

#include "agglo/material.hpp"
#include "agglo/types.hpp"

namespace agglo {

// Geometry and kinematics of one contact, as seen from side a.
struct ContactPoint {
  Vec3 normal;          // unit, from a towards b
  double overlap;       // m, > 0 in contact
  Vec3 shear_velocity;  // m/s, tangential velocity of b's surface point relative to a's
  double normal_velocity;  // m/s, (v_rel . n), positive when opening
  double radius_a, radius_b;  // m; radius_b unused at a wall
  double mass_a, mass_b;      // kg; mass_b unused at a wall
  bool wall;

  // min(R_a, R_b); R at a wall (the linear model's A = pi R_min^2)
  [[nodiscard]] double radius_min() const { return wall ? radius_a : std::min(radius_a, radius_b); }
  // R_a + R_b; R at a wall (the linear model's L)
  [[nodiscard]] double radius_sum() const { return wall ? radius_a : radius_a + radius_b; }
  // R* = R_a R_b / (R_a + R_b); R at a wall
  [[nodiscard]] double radius_eff() const { return wall ? radius_a : radius_a * radius_b / (radius_a + radius_b); }
  // m* = m_a m_b / (m_a + m_b); m at a wall (a rigid wall has infinite mass)
  [[nodiscard]] double mass_eff() const { return wall ? mass_a : mass_a * mass_b / (mass_a + mass_b); }
};

inline ContactPoint pair_contact(double ra, double rb, double ma, double mb) {
  ContactPoint c{};
  c.radius_a = ra;
  c.radius_b = rb;
  c.mass_a = ma;
  c.mass_b = mb;
  c.wall = false;
  return c;
}

inline ContactPoint wall_contact(double r, double m) {
  ContactPoint c{};
  c.radius_a = r;
  c.radius_b = r;
  c.mass_a = m;
  c.mass_b = m;
  c.wall = true;
  return c;
}

struct ContactEnergy {
  double normal = 0.0;  // J, elastic energy of the normal spring
  double shear = 0.0;   // J, elastic energy of the shear spring
};

// What a force evaluation gives the energy budget (see Simulation::energy_budget).
struct ContactWork {
  Vec3 damping = Vec3::Zero();  // N, the dashpot part of the force on a (normal and shear)
  double slip = 0.0;            // J, energy lost in Coulomb slip this step
  double strain = 0.0;          // J, elastic energy of the contact after the step (= energy())
};

namespace detail {
// Coulomb-limited incremental shear spring with a dashpot that acts while sticking.
// `shear` is the elastic shear force on a (history), already rotated into the contact plane.
// With `work`, also returns the dashpot part of the force and the energy lost in slip.
//
// Slip energy. The method is the one that closes the leapfrog's energy budget: the spring
// takes the work 1/2 (F_prev + F_new) . du of the step's shear increment du = dt v_s (the
// trapezoid of the force over the increment, as the scheme applies it) and stores
// |F|^2 / (2 k_s); what it took and did not store is the energy lost,
//   D = 1/2 (F_prev + F_new) . du - (|F_new|^2 - |F_prev|^2) / (2 k_s)
//     = (1 - lambda) F_trial . (F_prev + F_new) / (2 k_s),   F_new = lambda F_trial,
// zero while sticking (lambda = 1). For a steady slide it is mu F_n times the slip length
// of the step; when the limit falls with F_n and nothing slides it is the drop of the stored
// shear energy. (The "limited force times slip (|F_trial| - mu F_n) / k_s" form differs from
// it only at the first slipping step, by half the increment.)
[[gnu::always_inline]] inline Vec3 shear_and_total_force(const ContactPoint& c, double normal_force_elastic,
                                  double normal_damping, double shear_stiffness,
                                  double shear_damping, double friction, Vec3& shear,
                                  double dt, ContactWork* work = nullptr) {
  // Force on a along n is negative (repulsive); damping opposes the relative normal motion.
  double normal_force = normal_force_elastic + normal_damping * c.normal_velocity;
  normal_force = std::min(normal_force, 0.0);  // a dashpot must not pull surfaces together
  const Vec3 previous = shear;
  shear += shear_stiffness * dt * c.shear_velocity;
  const double limit = friction * -normal_force_elastic;
  const double s2 = shear.squaredNorm();
  Vec3 shear_total;
  if (s2 > limit * limit) {  // sliding: Coulomb, dashpot inactive (as in PFC)
    const double lambda = limit / std::sqrt(s2);
    const Vec3 trial = shear;
    shear *= lambda;
    shear_total = shear;
    if (work) {
      work->damping = (normal_force - normal_force_elastic) * c.normal;
      work->slip = (1.0 - lambda) * trial.dot(previous + shear) / (2.0 * shear_stiffness);
    }
  } else {
    shear_total = shear + shear_damping * c.shear_velocity;
    if (work) {
      work->damping = (normal_force - normal_force_elastic) * c.normal + shear_damping * c.shear_velocity;
      work->slip = 0.0;
    }
  }
  return normal_force * c.normal + shear_total;
}
}  // namespace detail

// PFC linear model: k_n = A E_c / L, A = pi min(R)^2, L = R_a + R_b (R at a wall), k_s = k_n/kappa;
// dashpots c = 2 zeta sqrt(m* k).
struct LinearContactLaw {
  static constexpr ContactModel model = ContactModel::linear;
  static constexpr const char* key = "linear";
  static constexpr const char* summary = "linear spring-dashpot with Coulomb friction (PFC's linear model)";
  static constexpr const char* doc = "docs/models/contact_linear.md";
  // the modulus that sets the contact's stiffness (packing, the time step estimated before packing)
  static double stiffness_modulus(const Material& m) { return m.contact.effective_modulus; }

  double modulus;
  double inverse_stiffness_ratio;
  double friction;
  double viscous_ratio;

  explicit LinearContactLaw(const Material& m)
      : modulus(m.contact.effective_modulus),
        inverse_stiffness_ratio(1.0 / m.contact.stiffness_ratio),
        friction(m.contact.friction),
        viscous_ratio(m.damping.viscous_ratio) {}

  [[nodiscard]] double normal_stiffness(const ContactPoint& c) const {
    const double r = c.radius_min();
    return pi * r * r * modulus / c.radius_sum();
  }

  [[nodiscard]] bool has_damping() const { return viscous_ratio > 0.0; }

  // Force on a for contact `c`; updates the shear history. `wall` is unused (the geometry
  // already carries the wall's A and L).
  [[gnu::always_inline]] Vec3 force(const ContactPoint& c, bool /*wall*/, Vec3& shear, double dt, ContactWork* work = nullptr) const {
    const double kn = normal_stiffness(c);
    const double ks = kn * inverse_stiffness_ratio;
    double cn = 0.0, cs = 0.0;
    if (viscous_ratio > 0.0) {
      const double m = c.mass_eff();
      cn = 2.0 * viscous_ratio * std::sqrt(m * kn);
      cs = 2.0 * viscous_ratio * std::sqrt(m * ks);
    }
    const Vec3 f = detail::shear_and_total_force(c, -kn * c.overlap, cn, ks, cs, friction, shear, dt, work);
    if (work) work->strain = 0.5 * kn * c.overlap * c.overlap + 0.5 * shear.squaredNorm() / ks;
    return f;
  }

  [[nodiscard]] ContactEnergy energy(const ContactPoint& c, bool /*wall*/,
                                     const Vec3& shear) const {
    const double kn = normal_stiffness(c);
    const double ks = kn * inverse_stiffness_ratio;
    return {0.5 * kn * c.overlap * c.overlap, 0.5 * shear.squaredNorm() / ks};
  }

  // Energy of the shear spring `shear` lost when the surfaces separate and the history is
  // reset (only the radii and the wall flag of `c` are used: k_s does not depend on overlap).
  [[nodiscard]] double separation_energy(const ContactPoint& c, bool /*wall*/, const Vec3& shear) const {
    return 0.5 * shear.squaredNorm() / (normal_stiffness(c) * inverse_stiffness_ratio);
  }
  // F_n,elastic / overlap, the k_n of the rolling spring (rolling_resistance.hpp), and that k_n
  // at the moment of separation, for the energy the rolling spring loses with its history.
  [[nodiscard]] double secant_normal_stiffness(const ContactPoint& c, bool /*wall*/) const { return normal_stiffness(c); }
  [[nodiscard]] double separation_normal_stiffness(const ContactPoint& c, bool /*wall*/) const {
    return normal_stiffness(c);
  }

  // Stiffness for the critical time step: the linear spring does not depend on overlap.
  [[nodiscard]] double normal_stiffness_bound(const ContactPoint& c, bool /*wall*/,
                                              double /*speed*/) const {
    return normal_stiffness(c);
  }
  [[nodiscard]] double shear_stiffness_bound(const ContactPoint& c, bool wall,
                                             double speed) const {
    return normal_stiffness_bound(c, wall, speed) * inverse_stiffness_ratio;
  }
};

// Hertz normal force F_n = 4/3 E* sqrt(R*) delta^{3/2} with Mindlin's tangential stiffness
// 8 G* sqrt(R* delta); damping from restitution e: c = 2 sqrt(5/6) |beta| sqrt(S m*),
// beta = ln e / sqrt(ln^2 e + pi^2) (Tsuji et al. 1992 form, as in EDEM/LIGGGHTS).
// Two like spheres: E* = E / (2 (1 - nu^2)), G* = G / (2 (2 - nu)); rigid wall: E* = E/(1-nu^2),
// G* = G/(2 - nu), G = E / (2 (1 + nu)).
struct HertzMindlinContactLaw {
  static constexpr ContactModel model = ContactModel::hertz_mindlin;
  static constexpr const char* key = "hertz_mindlin";
  static constexpr const char* summary = "Hertz normal force, Mindlin tangential stiffness, damping from restitution (EDEM, LIGGGHTS)";
  static constexpr const char* doc = "docs/models/contact_hertz_mindlin.md";
  static double stiffness_modulus(const Material& m) { return m.contact.youngs_modulus; }

  double e_star_pair, g_star_pair, e_star_wall, g_star_wall;
  double friction;
  double damping_factor;  // 2 sqrt(5/6) |beta|

  explicit HertzMindlinContactLaw(const Material& m) : friction(m.contact.friction) {
    const double e = m.contact.youngs_modulus;
    const double nu = m.contact.poisson_ratio;
    const double g = e / (2.0 * (1.0 + nu));
    e_star_wall = e / (1.0 - nu * nu);
    g_star_wall = g / (2.0 - nu);
    e_star_pair = 0.5 * e_star_wall;
    g_star_pair = 0.5 * g_star_wall;
    const double restitution = m.contact.restitution;
    if (restitution >= 1.0) {
      damping_factor = 0.0;
    } else {
      const double ln_e = std::log(restitution);
      const double beta = ln_e / std::sqrt(ln_e * ln_e + pi * pi);
      damping_factor = 2.0 * std::sqrt(5.0 / 6.0) * std::abs(beta);
    }
  }

  [[nodiscard]] bool has_damping() const { return damping_factor > 0.0; }

  [[gnu::always_inline]] Vec3 force(const ContactPoint& c, bool wall, Vec3& shear, double dt, ContactWork* work = nullptr) const {
    const double es = wall ? e_star_wall : e_star_pair;
    const double gs = wall ? g_star_wall : g_star_pair;
    const double root = std::sqrt(c.radius_eff() * c.overlap);
    const double fn_elastic = -(4.0 / 3.0) * es * root * c.overlap;
    const double sn = 2.0 * es * root;  // dF_n / d delta
    const double st = 8.0 * gs * root;  // Mindlin tangential stiffness
    double cn = 0.0, cs = 0.0;
    if (damping_factor > 0.0) {
      const double m = c.mass_eff();
      cn = damping_factor * std::sqrt(sn * m);
      cs = damping_factor * std::sqrt(st * m);
    }
    const Vec3 f = detail::shear_and_total_force(c, fn_elastic, cn, st, cs, friction, shear, dt, work);
    if (work)
      work->strain = (8.0 / 15.0) * es * root * c.overlap * c.overlap + (st > 0.0 ? 0.5 * shear.squaredNorm() / st : 0.0);
    return f;
  }

  [[nodiscard]] ContactEnergy energy(const ContactPoint& c, bool wall, const Vec3& shear) const {
    const double es = wall ? e_star_wall : e_star_pair;
    const double gs = wall ? g_star_wall : g_star_pair;
    const double root = std::sqrt(c.radius_eff() * c.overlap);
    const double st = 8.0 * gs * root;
    // integral of F_n d delta = 8/15 E* sqrt(R*) delta^{5/2}
    return {(8.0 / 15.0) * es * root * c.overlap * c.overlap,
            st > 0.0 ? 0.5 * shear.squaredNorm() / st : 0.0};
  }

  // The shear energy lost at separation: Mindlin's k_s = 8 G* sqrt(R* delta) goes to zero with
  // the overlap, and the Coulomb cap |F_s| <= mu F_n ~ delta^{3/2} makes |F_s|^2 / (2 k_s) vanish
  // as delta^{5/2}: nothing is left to lose when the last overlap is unknown. (What the last
  // contact step held, at most mu^2 F_n^2 / (2 k_s) of that step, stays in the balance error.)
  [[nodiscard]] double separation_energy(const ContactPoint& /*c*/, bool /*wall*/, const Vec3& /*shear*/) const {
    return 0.0;
  }
  // F_n,elastic / overlap = 4/3 E* sqrt(R* delta), the k_n of the rolling spring.
  [[nodiscard]] double secant_normal_stiffness(const ContactPoint& c, bool wall) const {
    return (4.0 / 3.0) * (wall ? e_star_wall : e_star_pair) * std::sqrt(c.radius_eff() * c.overlap);
  }
  // The rolling spring likewise: k_r ~ k_n and |M_r| <= mu_r R* F_n make its energy vanish
  // with the overlap (0 = nothing to lose).
  [[nodiscard]] double separation_normal_stiffness(const ContactPoint& /*c*/, bool /*wall*/) const { return 0.0; }

  // Largest overlap an impact at `speed` can produce (Hertz): delta = (15 m* v^2 / (16 E* sqrt R*))^{2/5}.
  [[nodiscard]] double max_overlap(const ContactPoint& c, bool wall, double speed) const {
    const double es = wall ? e_star_wall : e_star_pair;
    return std::pow(15.0 * c.mass_eff() * speed * speed / (16.0 * es * std::sqrt(c.radius_eff())),
                    0.4);
  }
  [[nodiscard]] double normal_stiffness_bound(const ContactPoint& c, bool wall,
                                              double speed) const {
    const double es = wall ? e_star_wall : e_star_pair;
    const double delta = std::max(max_overlap(c, wall, speed), c.overlap);
    return 2.0 * es * std::sqrt(c.radius_eff() * delta);
  }
  [[nodiscard]] double shear_stiffness_bound(const ContactPoint& c, bool wall,
                                             double speed) const {
    const double gs = wall ? g_star_wall : g_star_pair;
    const double delta = std::max(max_overlap(c, wall, speed), c.overlap);
    return 8.0 * gs * std::sqrt(c.radius_eff() * delta);
  }
};

}  // namespace agglo
