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

TEST(HertzContact, RestitutionDampingIsSpeedIndependentAndNearTheRequestedValue) {
  // With c = 2 sqrt(5/6) |beta| sqrt(S m*) and S ~ sqrt(delta), the dimensionless equation of
  // a Hertz collision does not depend on the impact speed: the rebound ratio must be the same at
  // 0.5 and 4 m/s (0.5 %, the step resolution). For light damping it is close to the requested
  // e (5 %); for heavy damping it exceeds it, because the dashpot is clipped at zero force at
  // the end of the contact (no attraction), so only the light-damping values are pinned here.
  double previous = 0.0;
  for (double e : {0.5, 0.8, 0.9, 0.95}) {
    Material m = hertz(63e9, 0.23, 2500.0);
    m.contact.restitution = e;
    const auto slow = drop_on_wall(m, 5e-3, 0.5, hertz_analytic(63e9, 0.23, 2500.0, 5e-3, 0.5).contact_time / 2000.0);
    const auto fast = drop_on_wall(m, 5e-3, 4.0, hertz_analytic(63e9, 0.23, 2500.0, 5e-3, 4.0).contact_time / 2000.0);
    const double e_slow = slow.rebound_speed / 0.5, e_fast = fast.rebound_speed / 4.0;
    EXPECT_NEAR(e_slow, e_fast, 0.005 * e_fast) << "e = " << e;
    if (e >= 0.8) {
      EXPECT_NEAR(e_fast, e, 0.05 * e) << "e = " << e;
    }
    EXPECT_GT(e_fast, previous) << "rebound must grow with e";
    EXPECT_LT(e_fast, 1.0);
    previous = e_fast;
  }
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
