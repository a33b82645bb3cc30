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
  double overlap_previous;  // m, at the last step (the leapfrog's x - v dt; <= 0: not in contact)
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
// Coulomb-limited incremental shear spring with a shear dashpot. `shear` is the elastic shear
// force on a (history), already rotated into the contact plane. With `work`, also returns the
// dashpot part of the force and the energy lost in slip.
//
// Coulomb's limit holds for the whole tangential force, spring and dashpot: |F_t| <= mu |F_n|
// with F_n the whole normal force (dashpot included, after the no-attraction clamp), the force
// the wall reports. The contact sticks while the trial total F_s + c_s v_s is within the limit;
// otherwise it slides: the dashpot drops out (PFC's sliding contact) and the spring is scaled
// along itself onto the limit if it exceeds it, F_s = min(1, mu |F_n| / |F_s|) F_s, so the total
// never exceeds the limit. (Capping the spring alone against the elastic normal force and adding
// the dashpot on top, as before 2026-12-17, took the total to 9 mu F_n in an oblique wall impact.
// LAMMPS pair granular instead sets the spring to the limit less the dashpot; that rescale can
// turn the spring against the slip and store energy the motion never gave: in a breaking impact
// of the test suite friction_dissipated went to -3 x the input energy. Scaling the spring along
// itself only ever takes energy out.)
//
// Slip energy. The method is the one that closes the leapfrog's energy budget: the spring
// takes the work 1/2 (F_prev + F_new) . du of the step's shear increment du = dt v_s (the
// trapezoid of the force over the increment, as the scheme applies it) and stores
// |F|^2 / (2 k_s); what it took and did not store is the energy lost,
//   D = 1/2 (F_prev + F_new) . du - (|F_new|^2 - |F_prev|^2) / (2 k_s)
//     = (1 - lambda) F_trial . (F_prev + F_new) / (2 k_s),   F_new = lambda F_trial,
// zero while the spring is not capped (lambda = 1). For a steady slide it is mu F_n times the slip length
// of the step; when the limit falls with F_n and nothing slides it is the drop of the stored
// shear energy. The dashpot's work, c_s v_s . du while it acts, is damping.
[[gnu::always_inline]] inline Vec3 shear_and_total_force(const ContactPoint& c, double normal_force_elastic,
                                  double normal_damping, double shear_stiffness,
                                  double shear_damping, double friction, Vec3& shear,
                                  double dt, ContactWork* work = nullptr, bool no_tension = true) {
  // Force on a along n is negative (repulsive); damping opposes the relative normal motion.
  double normal_force = normal_force_elastic + normal_damping * c.normal_velocity;
  // no_tension: a dashpot must not pull surfaces together (else PFC's full dashpot mode)
  if (no_tension) normal_force = std::min(normal_force, 0.0);
  const Vec3 previous = shear;
  shear += shear_stiffness * dt * c.shear_velocity;
  Vec3 dashpot = shear_damping * c.shear_velocity;
  const double limit = friction * std::max(0.0, -normal_force);  // a pulling dashpot leaves no friction
  double slip = 0.0;
  if ((shear + dashpot).squaredNorm() > limit * limit) {  // sliding: no dashpot, the spring capped
    dashpot.setZero();
    const double s2 = shear.squaredNorm();
    if (s2 > limit * limit) {
      const double lambda = limit / std::sqrt(s2);
      const Vec3 trial = shear;
      shear *= lambda;
      slip = (1.0 - lambda) * trial.dot(previous + shear) / (2.0 * shear_stiffness);
    }
  }
  const Vec3 shear_total = shear + dashpot;
  if (work) {
    work->slip = slip;
    work->damping = (normal_force - normal_force_elastic) * c.normal + dashpot;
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

  double modulus, wall_modulus;    // Pa, E_c between particles and at a wall
  double inverse_stiffness_ratio;
  double friction, wall_friction;
  double normal_ratio, shear_ratio, wall_normal_ratio, wall_shear_ratio;  // zeta of the dashpots
  bool no_tension;                 // damping.dashpot_mode = "no_tension"

  explicit LinearContactLaw(const Material& m)
      : modulus(m.contact.effective_modulus),
        wall_modulus(or_else(m.wall.effective_modulus, m.contact.effective_modulus)),
        inverse_stiffness_ratio(1.0 / m.contact.stiffness_ratio),
        friction(m.contact.friction),
        wall_friction(or_else(m.wall.friction, m.contact.friction)),
        normal_ratio(m.damping.normal_ratio()),
        shear_ratio(m.damping.shear_ratio()),
        wall_normal_ratio(or_else(m.wall.viscous_ratio, m.damping.normal_ratio())),
        wall_shear_ratio(or_else(m.wall.viscous_ratio, m.damping.shear_ratio())),
        no_tension(m.damping.dashpot_mode == DashpotMode::no_tension) {}

  [[nodiscard]] double normal_stiffness(const ContactPoint& c) const {
    const double r = c.radius_min();
    return pi * r * r * (c.wall ? wall_modulus : modulus) / c.radius_sum();
  }

  [[nodiscard]] bool has_damping() const {
    return normal_ratio > 0.0 || shear_ratio > 0.0 || wall_normal_ratio > 0.0 || wall_shear_ratio > 0.0;
  }

  // Force on a for contact `c`; updates the shear history. `wall` is unused (the geometry
  // already carries the wall's A and L, and its flag picks the wall's parameters).
  [[gnu::always_inline]] Vec3 force(const ContactPoint& c, bool /*wall*/, Vec3& shear, double dt, ContactWork* work = nullptr) const {
    const double kn = normal_stiffness(c);
    const double ks = kn * inverse_stiffness_ratio;
    const double zn = c.wall ? wall_normal_ratio : normal_ratio, zs = c.wall ? wall_shear_ratio : shear_ratio;
    double cn = 0.0, cs = 0.0;
    if (zn > 0.0 || zs > 0.0) {
      const double m = c.mass_eff();
      cn = 2.0 * zn * std::sqrt(m * kn);
      cs = 2.0 * zs * std::sqrt(m * ks);
    }
    const Vec3 f = detail::shear_and_total_force(c, -kn * c.overlap, cn, ks, cs, c.wall ? wall_friction : friction, shear,
                                                 dt, work, no_tension);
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

// The normal restitution of a Hertz collision whose dashpot is c = g sqrt(S m*), S = dF_n/d delta,
// with the no-attraction clamp (the force never pulls). With S ~ sqrt(delta) the equation of
// the collision, scaled, depends on g alone: not on the speed, the moduli, the radii, the masses,
// nor on whether it is a pair or a wall. Integrated numerically (RK4, to ~1e-7).
double hertz_restitution(double damping_factor);
// The g that gives `restitution` with the clamp: solved once by bisection on hertz_restitution
// and remembered (thread safe). Tsuji et al.'s g = 2 sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2)
// gives it only without the clamp: with it, e = 0.3 came back as 0.40 and 0.1 as 0.25.
double hertz_damping_factor(double restitution);

// Hertz normal force F_n = 4/3 E* sqrt(R*) delta^{3/2} with Mindlin's tangential stiffness
// 8 G* sqrt(R* delta); damping from restitution e: c = g sqrt(S m*) with g from
// hertz_damping_factor, the Tsuji et al. 1992 form (as in EDEM/LIGGGHTS) solved so that the
// clamped collision delivers e (Tsuji's own g is its lower bound, exact for e -> 1).
// Two like spheres: E* = E / (2 (1 - nu^2)), G* = G / (2 (2 - nu)); rigid wall: E* = E/(1-nu^2),
// G* = G/(2 - nu), G = E / (2 (1 + nu)).
struct HertzMindlinContactLaw {
  static constexpr ContactModel model = ContactModel::hertz_mindlin;
  static constexpr const char* key = "hertz_mindlin";
  static constexpr const char* summary = "Hertz normal force, Mindlin tangential stiffness, damping from restitution (EDEM, LIGGGHTS)";
  static constexpr const char* doc = "docs/models/contact_hertz_mindlin.md";
  static double stiffness_modulus(const Material& m) { return m.contact.youngs_modulus; }

  double e_star_pair, g_star_pair, e_star_wall, g_star_wall;
  double friction, wall_friction;
  double damping_factor, wall_damping_factor;  // g of c = g sqrt(S m*): hertz_damping_factor(e)

  explicit HertzMindlinContactLaw(const Material& m)
      : friction(m.contact.friction), wall_friction(or_else(m.wall.friction, m.contact.friction)) {
    const double e = m.contact.youngs_modulus;
    const double nu = m.contact.poisson_ratio;
    const double g = e / (2.0 * (1.0 + nu));
    e_star_pair = 0.5 * e / (1.0 - nu * nu);
    g_star_pair = 0.5 * g / (2.0 - nu);
    if (is_set(m.wall.youngs_modulus)) {  // an elastic wall: the compliances add (Johnson 1985, eq. 4.22)
      const double ew = m.wall.youngs_modulus, nuw = or_else(m.wall.poisson_ratio, nu);
      const double gw = ew / (2.0 * (1.0 + nuw));
      e_star_wall = 1.0 / ((1.0 - nu * nu) / e + (1.0 - nuw * nuw) / ew);
      g_star_wall = 1.0 / ((2.0 - nu) / g + (2.0 - nuw) / gw);
    } else {  // rigid
      e_star_wall = e / (1.0 - nu * nu);
      g_star_wall = g / (2.0 - nu);
    }
    damping_factor = hertz_damping_factor(m.contact.restitution);
    wall_damping_factor = hertz_damping_factor(or_else(m.wall.restitution, m.contact.restitution));
  }

  [[nodiscard]] bool has_damping() const { return damping_factor > 0.0 || wall_damping_factor > 0.0; }

  [[gnu::always_inline]] Vec3 force(const ContactPoint& c, bool wall, Vec3& shear, double dt, ContactWork* work = nullptr) const {
    const double es = wall ? e_star_wall : e_star_pair;
    const double gs = wall ? g_star_wall : g_star_pair;
    const double root = std::sqrt(c.radius_eff() * c.overlap);
    const double fn_elastic = -(4.0 / 3.0) * es * root * c.overlap;
    const double sn = 2.0 * es * root;  // dF_n / d delta
    const double st = 8.0 * gs * root;  // Mindlin tangential stiffness
    double cn = 0.0, cs = 0.0;
    const double factor = wall ? wall_damping_factor : damping_factor;
    if (factor > 0.0) {
      const double m = c.mass_eff();
      cn = factor * std::sqrt(sn * m);
      cs = factor * std::sqrt(st * m);
    }
    const double rescale_lost = rescale_with_contact_radius(c, gs, st, shear, work != nullptr);
    const Vec3 f = detail::shear_and_total_force(c, fn_elastic, cn, st, cs, wall ? wall_friction : friction, shear, dt, work);
    if (work) {
      work->slip += rescale_lost;
      work->strain = (8.0 / 15.0) * es * root * c.overlap * c.overlap + (st > 0.0 ? 0.5 * shear.squaredNorm() / st : 0.0);
    }
    return f;
  }

  // Mindlin's k_t = 8 G* a follows the contact radius a = sqrt(R* delta). When the overlap
  // shrinks, the tangential force stored in the history is scaled with it, F_t k_t / k_t,prev, so
  // that the elastic tangential displacement F_t / k_t is kept as the contact unloads (Di Renzo &
  // Di Maio 2004, Chem. Eng. Sci. 59, 525-541, the no-slip unloading of Mindlin & Deresiewicz;
  // LAMMPS pair granular's mindlin_rescale/force); on loading the force is kept and the new
  // increments take the stiffer spring. Without it the force outlived the stiffness that carried
  // it: the spring's energy |F_t|^2 / (2 k_t) grew as the contact opened, work no motion had done.
  // The change of the spring's energy with k_t at the unchanged displacement is not given back
  // to the normal motion (the normal force has no tangential term): it is returned as lost, so
  // the energy budget books it (with the slip) instead of missing it.
  [[gnu::always_inline]] double rescale_with_contact_radius(const ContactPoint& c, double gs, double st, Vec3& shear,
                                                           bool track) const {
    if (!(c.overlap_previous > 0.0)) return 0.0;  // a new contact: no history yet
    const double s2 = shear.squaredNorm();
    if (s2 == 0.0) return 0.0;
    const double st_prev = 8.0 * gs * std::sqrt(c.radius_eff() * c.overlap_previous);
    const double before = track ? 0.5 * s2 / st_prev : 0.0;
    if (c.overlap < c.overlap_previous) shear *= st / st_prev;
    return track ? before - 0.5 * shear.squaredNorm() / st : 0.0;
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
