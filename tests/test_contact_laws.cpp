// Contact laws against their analytic solutions.
#include <gtest/gtest.h>

#include <cmath>

#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {

struct HertzAnalytic {
  double delta_max, force_max, contact_time;
};

// Hertz impact of an elastic sphere on a rigid wall (Johnson 1985, sec. 11.4), computed here
// independently of the engine: E* = E/(1 - nu^2), R* = R, m* = m.
HertzAnalytic hertz_analytic(double e, double nu, double rho, double radius, double v) {
  const double e_star = e / (1.0 - nu * nu);
  const double m = 4.0 / 3.0 * M_PI * rho * radius * radius * radius;
  const double delta = std::pow(15.0 * m * v * v / (16.0 * e_star * std::sqrt(radius)), 0.4);
  const double f = 4.0 / 3.0 * e_star * std::sqrt(radius) * std::pow(delta, 1.5);
  // t_c = 2 * integral_0^1 dx / sqrt(1 - x^{5/2}) * delta / v = 2.9432 delta / v
  return {delta, f, 2.9432 * delta / v};
}

}  // namespace

TEST(LinearContact, ContactTimeIsHalfPeriodOfTheSpring) {
  // Undamped normal impact on a wall: half a period of m x'' = -k x, t_c = pi sqrt(m/k),
  // k = pi R E_c (A = pi R^2, L = R). Step = t_c / 2000, so the step count errs by < 0.1 %;
  // tolerance 1 %.
  Material m = elastic_linear(2e9, 1500.0);
  const double radius = 1e-3;
  const double mass = 4.0 / 3.0 * M_PI * 1500.0 * radius * radius * radius;
  const double k = M_PI * radius * 2e9;
  const double tc = M_PI * std::sqrt(mass / k);
  const auto r = drop_on_wall(m, radius, 2.0, tc / 2000.0);
  EXPECT_NEAR(r.contact_time, tc, 0.01 * tc);
  // peak force of an undamped spring: v sqrt(m k)
  EXPECT_NEAR(r.peak_force, 2.0 * std::sqrt(mass * k), 0.01 * 2.0 * std::sqrt(mass * k));
  // elastic: it leaves at the speed it came
  EXPECT_NEAR(r.rebound_speed, 2.0, 1e-3 * 2.0);
}

TEST(LinearContact, ViscousDampingGivesTheLinearOscillatorRestitution) {
  // A linear spring-dashpot with ratio zeta restitutes e = exp(-zeta pi / sqrt(1 - zeta^2)) when
  // the contact ends at zero force (the dashpot of this model is clipped at zero normal force,
  // which ends the contact slightly earlier than the free oscillator: allow 3 %).
  Material m = elastic_linear(2e9, 1500.0);
  m.damping.viscous_ratio = 0.1;
  const double radius = 1e-3;
  const double mass = 4.0 / 3.0 * M_PI * 1500.0 * radius * radius * radius;
  const double tc = M_PI * std::sqrt(mass / (M_PI * radius * 2e9));
  const auto r = drop_on_wall(m, radius, 1.0, tc / 2000.0);
  const double e = std::exp(-0.1 * M_PI / std::sqrt(1.0 - 0.01));
  EXPECT_NEAR(r.rebound_speed, e, 0.03 * e);
}

struct HertzCase {
  const char* name;
  double e, nu, rho, radius, v;
};

class HertzImpact : public ::testing::TestWithParam<HertzCase> {};

TEST_P(HertzImpact, PeakForceAndContactTimeWithinOnePercent) {
  const HertzCase c = GetParam();
  const HertzAnalytic a = hertz_analytic(c.e, c.nu, c.rho, c.radius, c.v);
  // resolve the contact with ~2000 steps; the discrete peak and duration then err by << 1 %
  const auto r = drop_on_wall(hertz(c.e, c.nu, c.rho), c.radius, c.v, a.contact_time / 2000.0);
  EXPECT_NEAR(r.peak_force, a.force_max, 0.01 * a.force_max) << c.name;
  EXPECT_NEAR(r.contact_time, a.contact_time, 0.01 * a.contact_time) << c.name;
}

INSTANTIATE_TEST_SUITE_P(Materials, HertzImpact,
                         ::testing::Values(HertzCase{"glass_1ms", 63e9, 0.23, 2500.0, 5e-3, 1.0},
                                           HertzCase{"glass_5ms", 63e9, 0.23, 2500.0, 5e-3, 5.0},
                                           HertzCase{"steel_3ms", 210e9, 0.30, 7800.0, 2.5e-3, 3.0},
                                           HertzCase{"coal_10ms", 2.3e9, 0.29, 1400.0, 0.5e-3, 10.0}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(HertzImpactExample, GlassSphereOfPhysicsMd) {
  // PHYSICS.md: glass, d = 10 mm, E = 63 GPa, nu = 0.23, rho = 2500, v = 1 m/s ->
  // F_max ~ 177 N, t_c ~ 27.2 us (3 significant figures given: allow 1 %).
  const auto r = drop_on_wall(hertz(63e9, 0.23, 2500.0), 5e-3, 1.0, 27.2e-6 / 2000.0);
  EXPECT_NEAR(r.peak_force, 177.0, 1.77);
  EXPECT_NEAR(r.contact_time, 27.2e-6, 0.272e-6);
}

TEST(HertzImpactScaling, PeakForceGrowsAsVelocityToSixFifths) {
  // F_max ∝ v^{6/5}: the exponent fitted from v = 0.5 and 4 m/s within 0.01 of 1.2
  const Material m = hertz(63e9, 0.23, 2500.0);
  const auto slow = hertz_analytic(63e9, 0.23, 2500.0, 5e-3, 0.5);
  const auto fast = hertz_analytic(63e9, 0.23, 2500.0, 5e-3, 4.0);
  const auto r1 = drop_on_wall(m, 5e-3, 0.5, slow.contact_time / 2000.0);
  const auto r2 = drop_on_wall(m, 5e-3, 4.0, fast.contact_time / 2000.0);
  const double exponent = std::log(r2.peak_force / r1.peak_force) / std::log(8.0);
  EXPECT_NEAR(exponent, 1.2, 0.01);
}

TEST(HertzContact, TwoEqualSpheresUseHalfTheWallModulusAndReducedMass) {
  // Two like spheres colliding head on at +-v/2 behave as one sphere of mass m/2 and radius R/2
  // on a wall with E*/2: t_c = 2.9432 delta/v with delta from those values.
  const double e = 63e9, nu = 0.23, rho = 2500.0, radius = 5e-3, v = 2.0;
  const double e_star = e / (2.0 * (1.0 - nu * nu));
  const double m = 4.0 / 3.0 * M_PI * rho * radius * radius * radius;
  const double m_eff = 0.5 * m, r_eff = 0.5 * radius;
  const double delta = std::pow(15.0 * m_eff * v * v / (16.0 * e_star * std::sqrt(r_eff)), 0.4);
  const double tc = 2.9432 * delta / v;
  const double fmax = 4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(delta, 1.5);

  Particles p;
  p.add({0, 0, 0}, radius, rho, {0.5 * v, 0, 0});
  p.add({2 * radius + 1e-9, 0, 0}, radius, rho, {-0.5 * v, 0, 0});
  SimulationOptions o;
  o.time_step = tc / 2000.0;
  Simulation sim(std::move(p), Bonds{}, {}, hertz(e, nu, rho), o);
  double peak = 0.0;
  std::uint64_t steps = 0;
  bool touched = false;
  for (int s = 0; s < 100000; ++s) {
    sim.step();
    const double f = sim.particles().force[0].norm();
    if (f > 0.0) {
      touched = true;
      ++steps;
      peak = std::max(peak, f);
    } else if (touched) {
      break;
    }
  }
  EXPECT_NEAR(static_cast<double>(steps) * o.time_step, tc, 0.01 * tc);
  EXPECT_NEAR(peak, fmax, 0.01 * fmax);
  // momentum to round-off
  EXPECT_NEAR(sim.linear_momentum().norm(), 0.0, 1e-15 * m * v);
}

TEST(LocalDamping, BounceLosesTheEnergyOfPfcLocalDamping) {
  // PFC local damping scales the force by (1 + alpha) while the particle moves against it and by
  // (1 - alpha) while it moves with it: a linear bounce stores (1/2) k (1+alpha) delta^2 and
  // returns (1/2) k (1-alpha) delta^2, so e = sqrt((1 - alpha) / (1 + alpha)). Step t_c/2000:
  // 0.5 %.
  Material m = elastic_linear(2e9, 1500.0);
  m.damping.local = 0.3;
  const double radius = 1e-3;
  const double mass = 4.0 / 3.0 * M_PI * 1500.0 * radius * radius * radius;
  const double tc = M_PI * std::sqrt(mass / (M_PI * radius * 2e9));
  const auto r = drop_on_wall(m, radius, 1.0, tc / 2000.0);
  const double e = std::sqrt(0.7 / 1.3);
  EXPECT_NEAR(r.rebound_speed, e, 0.005 * e);
}

namespace {
// Two spheres head-on along x, closing at `speed` (each at half of it), stepped until they have
// parted: the relative rebound speed over the closing speed.
double pair_restitution(const Material& m, double ra, double rb, double speed, double dt) {
  Particles p;
  p.add({0, 0, 0}, ra, m.density, Vec3(0.5 * speed, 0, 0), Vec3::Zero());
  p.add({ra + rb + 1e-7, 0, 0}, rb, m.density, Vec3(-0.5 * speed, 0, 0), Vec3::Zero());
  SimulationOptions o;
  o.time_step = dt;
  o.impact_speed = speed;
  Simulation sim(std::move(p), Bonds{}, {}, m, o);
  for (int k = 0; k < 100000; ++k) {
    sim.step();
    const auto& q = sim.particles();
    if ((q.position[1] - q.position[0]).norm() > ra + rb + 2e-7 && q.velocity[1].x() > q.velocity[0].x()) break;
  }
  const auto& q = sim.particles();
  return (q.velocity[1].x() - q.velocity[0].x()) / speed;
}
}  // namespace

TEST(HertzContact, TheRequestedRestitutionIsDeliveredAtAnySpeedAtAWallAndBetweenSpheres) {
  // Issue 17: with Tsuji's damping factor and the no-attraction clamp, e = 0.3 came back as 0.40
  // and 0.1 as 0.25. The factor is now solved for the clamped collision (hertz_damping_factor);
  // measured here in the engine, by a second method (the explicit integrator resolving the
  // contact in ~2,000 steps, against the RK4 of the solver): the rebound of a sphere on a wall
  // at 0.5 and 4 m/s and the relative rebound of two spheres of different sizes (R 5 and 3 mm,
  // pair moduli) both return the requested e within 1 %, from 0.1 to 0.9.
  for (double e : {0.1, 0.2, 0.3, 0.5, 0.7, 0.9}) {
    Material m = hertz(63e9, 0.23, 2500.0);
    m.contact.restitution = e;
    m.contact.friction = 0.0;
    for (double v : {0.5, 4.0}) {
      const auto r = drop_on_wall(m, 5e-3, v, hertz_analytic(63e9, 0.23, 2500.0, 5e-3, v).contact_time / 2000.0);
      EXPECT_NEAR(r.rebound_speed / v, e, 0.01 * e) << "wall, e = " << e << ", v = " << v;
    }
    // the pair: head-on, 2 m/s closing; the contact lasts about as long as the wall's
    const double dt = hertz_analytic(63e9, 0.23, 2500.0, 3e-3, 2.0).contact_time / 2000.0;
    EXPECT_NEAR(pair_restitution(m, 5e-3, 3e-3, 2.0, dt), e, 0.01 * e) << "pair, e = " << e;
  }
  EXPECT_NEAR(hertz_restitution(0.0), 1.0, 1e-6);
  for (double e : {0.1, 0.5, 0.9}) EXPECT_NEAR(hertz_restitution(hertz_damping_factor(e)), e, 1e-6);
}

TEST(Walls, AMovingWallHitsAParticleAtRestLikeAnInfiniteMass) {
  // A wall approaching a resting sphere at V: in the wall's frame the sphere arrives at V and
  // leaves elastically at V, so in the lab it leaves at 2V. Linear, undamped: 0.1 %.
  Material m = elastic_linear(2e9, 1500.0);
  const double radius = 1e-3, speed = 0.5;
  Particles p;
  p.add({0, 0, radius + 1e-6}, radius, m.density);
  SimulationOptions o;
  const double mass = p.mass[0];
  o.time_step = M_PI * std::sqrt(mass / (M_PI * radius * 2e9)) / 2000.0;
  Simulation sim(std::move(p), Bonds{}, {Wall{Vec3::Zero(), Vec3::UnitZ(), Vec3(0, 0, speed)}}, m, o);
  sim.run(20000);
  EXPECT_NEAR(sim.particles().velocity[0].z(), 2.0 * speed, 1e-3 * 2.0 * speed);
  // the wall moved: its plane is where the velocity put it
  EXPECT_NEAR(sim.walls()[0].point_at(sim.time()).z(), speed * sim.time(), 1e-15);
}

TEST(Walls, CurvedJawPushesTowardItsAxisWithinItsArc) {
  // A jaw of radius 10 mm (deepest point at the origin, normal +z, axis y: its centre of
  // curvature at z = 10 mm) and a sphere of radius 1 mm at 20 degrees from the deepest point.
  // Its centre 8.99 mm from the axis stands 1.01 mm from the surface; at 9.01 mm it overlaps the
  // jaw by 0.01 mm, and the linear wall spring k_w = pi R E_c pushes it toward the axis with
  // k_w * 1e-5 m. At 40 degrees, beyond the jaw's 30-degree arc, nothing touches it.
  Material m = elastic_linear(2e9, 1500.0);
  const double rj = 10e-3, radius = 1e-3, delta = 1e-5;
  Wall jaw{Vec3::Zero(), Vec3::UnitZ(), Vec3::Zero()};
  jaw.jaw_radius = rj;
  jaw.jaw_axis = Vec3::UnitY();
  jaw.jaw_half_angle = M_PI / 6.0;
  const Vec3 centre(0, 0, rj);
  auto at = [&](double degrees, double from_axis) {
    const double a = degrees * M_PI / 180.0;
    return Vec3(from_axis * std::sin(a), 0.0, rj - from_axis * std::cos(a));
  };
  // the gap by hand: 10 - 8.99 = 1.01 mm along the inward normal
  const Wall::Gap g = jaw.gap(at(20, rj - radius - delta), 0.0);
  EXPECT_NEAR(g.distance, radius + delta, 1e-15);
  const Vec3 inward = (centre - at(20, 1.0)).normalized();
  EXPECT_NEAR((g.normal - inward).norm(), 0.0, 1e-12);
  EXPECT_TRUE(std::isinf(jaw.gap(at(40, rj - radius), 0.0).distance));
  // a plane is the jaw's limit: the gap along its normal
  const Wall plane{Vec3(0, 0, 1), Vec3::UnitZ(), Vec3::Zero()};
  EXPECT_NEAR(plane.gap(Vec3(3, 4, 2.5), 0.0).distance, 1.5, 1e-15);

  for (double degrees : {20.0, 40.0}) {
    Particles p;
    p.add(at(degrees, rj - radius + delta), radius, m.density);
    SimulationOptions o;
    o.time_step = 1e-9;
    Simulation sim(std::move(p), Bonds{}, {jaw}, m, o);
    sim.run(1);
    const Vec3 v = sim.particles().velocity[0];
    if (degrees > 30.0) {
      EXPECT_EQ(v.norm(), 0.0);
      continue;
    }
    // one step from rest: v = F dt / m, F = k_w delta toward the axis (the step moves the sphere
    // by F dt^2 / m, which changes delta by k_w dt^2 / m = 1e-6 of itself: the tolerance)
    const double kw = M_PI * radius * 2e9;
    const Vec3 expected = kw * delta * o.time_step / sim.particles().mass[0] * (centre - at(degrees, 1.0)).normalized();
    EXPECT_NEAR((v - expected).norm() / expected.norm(), 0.0, 2e-6);
    EXPECT_NEAR(sim.particles().angular_velocity[0].norm(), 0.0, 1e-12);  // normal force through the centre
    EXPECT_NEAR(sim.wall_force(0), kw * delta * std::cos(degrees * M_PI / 180.0), 2e-6 * kw * delta);
  }
}

TEST(Friction, SlidingOnTheWallDeceleratesAtMuG) {
  // A sphere pressed on the wall by gravity and sliding: friction mu m g decelerates it and
  // spins it up until it rolls, at v = 5/7 v0 for a solid sphere (no slip: v = w R). 1 %.
  Material m = elastic_linear(2e9, 1500.0);
  m.contact.friction = 0.4;
  m.damping.viscous_ratio = 0.5;  // settle the normal bounce quickly
  const double radius = 1e-3, v0 = 0.2;
  Particles p;
  p.add({0, 0, radius}, radius, m.density, {v0, 0, 0});
  SimulationOptions o;
  o.safety = 0.1;
  Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
  sim.set_gravity({0, 0, -9.81});
  const double t_roll = 2.0 * v0 / (7.0 * 0.4 * 9.81);  // time to reach rolling
  sim.run(static_cast<std::uint64_t>(2.0 * t_roll / sim.time_step()));
  const auto& w = sim.particles().angular_velocity[0];
  EXPECT_NEAR(sim.particles().velocity[0].x(), 5.0 / 7.0 * v0, 0.01 * v0);
  EXPECT_NEAR(w.y() * radius, 5.0 / 7.0 * v0, 0.01 * v0);
}

namespace {
// A sphere dropped on the floor wall at `speed`, stepped until it has left the wall (its
// surface 1 um above it, moving up) or at most `steps`: the rebound speed. (drop_on_wall stops
// when the wall force falls to zero, which a pulling dashpot reaches before the surfaces part.)
double rebound_after_separation(const Material& m, double radius, double speed, double dt, int steps = 200000) {
  Particles p;
  p.add({0, 0, radius + 1e-9}, radius, m.density, {0, 0, -speed});
  SimulationOptions o;
  o.time_step = dt;
  o.impact_speed = speed;
  Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
  for (int s = 0; s < steps; ++s) {
    sim.step();
    const auto& q = sim.particles();
    if (q.position[0].z() > radius + 1e-6 && q.velocity[0].z() > 0.0) break;
  }
  return sim.particles().velocity[0].z();
}
}  // namespace

TEST(HertzContact, MindlinsSpringKeepsItsDisplacementAsTheContactUnloads) {
  // A sticking Hertz-Mindlin contact loaded tangentially at a fixed overlap, then unloaded
  // normally with no further tangential motion: the elastic tangential displacement u stays, so
  // F_t = k_t u with k_t = 8 G* sqrt(R* delta) falls as sqrt(delta) (Mindlin & Deresiewicz; Di
  // Renzo & Di Maio 2004). Loaded again, F_t stays (the new stiffness acts on new increments only).
  // The energy the spring gives up, U_0 - U = |F_t|^2 / (2 k_t) at the start less at the end, is
  // returned as lost. Round-off tolerances: the law is exact here.
  Material m = hertz(70e9, 0.3, 2500.0);
  m.contact.friction = 10.0;  // no slip
  const HertzMindlinContactLaw law(m);
  ContactPoint c = wall_contact(1e-3, 1e-5);
  c.normal = Vec3(0, 0, -1);
  const double delta0 = 1e-6, dt = 1e-8, v = 0.01;
  const double kt0 = 8.0 * law.g_star_wall * std::sqrt(1e-3 * delta0);
  c.overlap = c.overlap_previous = delta0;
  c.normal_velocity = 0.0;
  Vec3 shear = Vec3::Zero();
  c.shear_velocity = Vec3(v, 0, 0);
  for (int s = 0; s < 10; ++s) (void)law.force(c, true, shear, dt);
  const double ft0 = shear.norm();
  EXPECT_NEAR(ft0, kt0 * 10 * v * dt, 1e-12 * ft0);
  c.shear_velocity.setZero();
  double lost = 0.0;
  for (int s = 1; s <= 10; ++s) {  // unload to a quarter of the overlap
    c.overlap_previous = c.overlap;
    c.overlap = delta0 * (1.0 - 0.075 * s);
    ContactWork w;
    (void)law.force(c, true, shear, dt, &w);
    lost += w.slip;
  }
  EXPECT_NEAR(shear.norm(), ft0 * std::sqrt(0.25), 1e-12 * ft0);
  const double kt = 8.0 * law.g_star_wall * std::sqrt(1e-3 * 0.25 * delta0);
  EXPECT_NEAR(lost, 0.5 * ft0 * ft0 / kt0 - 0.5 * shear.squaredNorm() / kt, 1e-9 * ft0 * ft0 / kt0);
  const double ft_unloaded = shear.norm();
  c.overlap_previous = c.overlap;
  c.overlap = delta0;  // reloaded
  (void)law.force(c, true, shear, dt);
  EXPECT_NEAR(shear.norm(), ft_unloaded, 1e-12 * ft0);
}

TEST(LinearContact, TheDashpotModesAndTheSplitRatiosGiveTheirRestitutions) {
  // Issue 17. A linear spring-dashpot whose dashpot acts in full while the surfaces overlap
  // (PFC's default mode) is the damped oscillator: the contact ends at zero overlap after half a
  // damped period with e = exp(-zeta pi / sqrt(1 - zeta^2)), 0.0282 at zeta = 0.75 (1 %, the
  // step resolution). The no-tension mode (the default) ends the contact when spring + dashpot
  // reach zero, earlier, with e = 0.195 at zeta = 0.75 (the measurement; 2 %). The
  // normal ratio alone sets a head-on restitution: zeta_n = 0.1 with zeta_s = 0 and the shared
  // ratio 0 gives the zeta = 0.1 oscillator's e (full mode, 1 %).
  Material m = elastic_linear(2e9, 1500.0);
  m.contact.friction = 0.0;
  const double radius = 1e-3;
  const double mass = 4.0 / 3.0 * M_PI * 1500.0 * radius * radius * radius;
  const double tc = M_PI * std::sqrt(mass / (M_PI * radius * 2e9));
  auto oscillator = [](double zeta) { return std::exp(-zeta * M_PI / std::sqrt(1.0 - zeta * zeta)); };
  m.damping.viscous_ratio = 0.75;
  m.damping.dashpot_mode = DashpotMode::full;
  EXPECT_NEAR(rebound_after_separation(m, radius, 1.0, tc / 4000.0), oscillator(0.75), 0.01 * oscillator(0.75));
  m.damping.dashpot_mode = DashpotMode::no_tension;
  EXPECT_NEAR(rebound_after_separation(m, radius, 1.0, tc / 4000.0), 0.195, 0.02 * 0.195);
  m.damping.viscous_ratio = 0.0;
  m.damping.viscous_ratio_normal = 0.1;
  m.damping.viscous_ratio_shear = 0.0;
  m.damping.dashpot_mode = DashpotMode::full;
  EXPECT_NEAR(rebound_after_separation(m, radius, 1.0, tc / 4000.0), oscillator(0.1), 0.01 * oscillator(0.1));
}

TEST(Walls, TheWallsOwnContactParametersActAtTheWallOnly) {
  // Issue 17, [material.wall]. Linear: a wall modulus 4 E_c quarters the wall's compliance,
  // k_n = pi R E_w, so the undamped contact lasts pi sqrt(m / k_n), half the particles' own
  // (1 %). Hertz-Mindlin: an elastic wall of E_w, nu_w makes E* = 1 / ((1 - nu^2)/E +
  // (1 - nu_w^2)/E_w) (Johnson 1985): glass on steel, peak force and contact time within 1 % of
  // Hertz's with that E*; the wall's restitution 0.3 returns 0.3 at the wall (1 %) while a pair
  // keeps the particles' 0.8. Friction: a sphere sliding on a wall of mu_w = 0.1 (particles 0.5)
  // rolls at 5/7 v0 after t = 2 v0 / (7 mu_w g), not after the particles' shorter time (1 %).
  {
    Material m = elastic_linear(2e9, 1500.0);
    m.wall.effective_modulus = 8e9;
    const double radius = 1e-3;
    const double mass = 4.0 / 3.0 * M_PI * 1500.0 * radius * radius * radius;
    const double tc = M_PI * std::sqrt(mass / (M_PI * radius * 8e9));
    const auto r = drop_on_wall(m, radius, 1.0, tc / 2000.0);
    EXPECT_NEAR(r.contact_time, tc, 0.01 * tc);
  }
  {
    Material m = hertz(63e9, 0.23, 2500.0);  // glass
    m.wall.youngs_modulus = 210e9;          // steel
    m.wall.poisson_ratio = 0.30;
    const double e_star = 1.0 / ((1.0 - 0.23 * 0.23) / 63e9 + (1.0 - 0.09) / 210e9);
    // hertz_analytic takes E and nu with E* = E / (1 - nu^2): nu = 0 passes E* itself
    const HertzAnalytic a = hertz_analytic(e_star, 0.0, 2500.0, 5e-3, 2.0);
    const auto r = drop_on_wall(m, 5e-3, 2.0, a.contact_time / 2000.0);
    EXPECT_NEAR(r.peak_force, a.force_max, 0.01 * a.force_max);
    EXPECT_NEAR(r.contact_time, a.contact_time, 0.01 * a.contact_time);
  }
  {
    Material m = hertz(63e9, 0.23, 2500.0);
    m.contact.restitution = 0.8;
    m.contact.friction = 0.0;
    m.wall.restitution = 0.3;
    const double t = hertz_analytic(63e9, 0.23, 2500.0, 5e-3, 1.0).contact_time / 2000.0;
    EXPECT_NEAR(drop_on_wall(m, 5e-3, 1.0, t).rebound_speed, 0.3, 0.01 * 0.3);
    EXPECT_NEAR(pair_restitution(m, 5e-3, 5e-3, 1.0, t), 0.8, 0.01 * 0.8);
  }
  {
    Material m = elastic_linear(2e9, 1500.0);
    m.contact.friction = 0.5;
    m.wall.friction = 0.1;
    m.damping.viscous_ratio = 0.5;
    const double radius = 1e-3, v0 = 0.1;
    Particles p;
    p.add({0, 0, radius}, radius, m.density, {v0, 0, 0});
    SimulationOptions o;
    o.safety = 0.1;
    Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
    sim.set_gravity({0, 0, -9.81});
    const double t_roll = 2.0 * v0 / (7.0 * 0.1 * 9.81);
    sim.run(static_cast<std::uint64_t>(0.5 * t_roll / sim.time_step()));
    // half way: v = v0 - mu_w g t
    EXPECT_NEAR(sim.particles().velocity[0].x(), v0 - 0.1 * 9.81 * 0.5 * t_roll, 0.01 * v0);
  }
}
