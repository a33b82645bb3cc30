// The energy budget of Simulation::energy_budget() against values computed here by hand.
//
// What "balances" means for the leapfrog: each force evaluated at step k acts through the
// synchronised velocity for one step, so KE_N - KE_0 is the work of the forces but for the
// scheme's shadow term S = (dt^2 / 8) sum(|F|^2 / m + |T|^2 / I): for conservative forces the
// balance error is S_N - S_0 (the scheme conserves H - S, H the energy; bounded, it does not
// grow), plus second-order terms where a contact opens or closes
// within a step (at most k (v dt)^2 / 8 per event). Both are O((omega dt)^2) of the energy in
// the springs; the tests below bound the error by them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {

SimulationOptions tracked() {
  SimulationOptions o;
  o.track_energy = true;
  return o;
}

// The leapfrog's shadow term (dt^2 / 8) sum(|F|^2 / m + |T|^2 / I) at the current step.
double shadow(const Simulation& sim) {
  const Particles& p = sim.particles();
  double s = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    s += p.force[i].squaredNorm() / p.mass[i] + p.torque[i].squaredNorm() / p.inertia[i];
  return 0.125 * sim.time_step() * sim.time_step() * s;
}

// A ball of the simple cubic lattice, lowest surface 10 um above the floor, moving down at v.
Simulation lattice_ball_on_wall(const Material& m, double speed, double ball = 3.2e-3,
                                SimulationOptions o = tracked()) {
  Particles p = cubic_ball(0.5e-3, ball, m.density);
  place_above_floor(p, Vec3(0.1 * speed, 0.0, -speed));  // a little obliquity loads the shear springs
  Bonds b = install_bonds(p, m.bond, 7);
  o.impact_speed = speed;
  return Simulation(std::move(p), std::move(b), floor_wall(), m, o);
}

// A 4 x 4 x 4 bonded block shaken free; the gap keeps contacts away, so only bonds act.
Simulation vibrating_block(double local_damping) {
  Material m = elastic_linear(1e9, 1000.0);
  m.bond.installation_gap = 1e-5;
  m.damping.local = local_damping;
  Particles p = cubic_block(4, 4, 4, 1e-3, 1e-3, m.density);
  shake(p, 0.01, 11);
  Bonds bonds = install_bonds(p, m.bond, 11);
  return Simulation(std::move(p), std::move(bonds), {}, m, tracked());
}

// Runs `duration` seconds; returns the largest |balance error| seen after any step.
double max_balance_error(Simulation& sim, double duration) {
  double max_error = 0.0;
  const auto steps = static_cast<int>(duration / sim.time_step());
  for (int s = 0; s < steps; ++s) {
    sim.step();
    max_error = std::max(max_error, std::abs(sim.energy_budget().error(sim.energy())));
  }
  return max_error;
}

}  // namespace

TEST(EnergyBudget, UndampedFrictionlessUnbreakableImpactDissipatesNothing) {
  // A bonded lattice ball (touching spheres: every bond has a parallel contact) bounces on the
  // wall with no damping, no friction and unbreakable bonds. Every dissipation term must be
  // exactly zero (the dashpot parts are 0 * v, the Coulomb limit 0 leaves no shear), the static
  // wall does no work, and the balance error must equal the shadow-term difference S_N - S_0 but
  // for the contact open/close terms: bounded by max S + the open/close bound, with S itself
  // O((omega dt)^2) of the strain energy.
  Material m = elastic_linear(1e9, 1500.0);
  m.contact.friction = 0.0;
  m.bond.installation_gap = 1e-6;
  Simulation sim = lattice_ball_on_wall(m, 2.0);
  ASSERT_GT(sim.bonds().size(), 100u);
  const EnergyBudget b0 = sim.energy_budget();
  ASSERT_TRUE(b0.tracked);
  const double e0 = sim.energy().total();
  EXPECT_DOUBLE_EQ(b0.initial, e0);
  const double s0 = shadow(sim);
  double max_error = 0.0, max_shadow = s0, max_residual = 0.0, max_wall_force = 0.0;
  const auto steps = static_cast<int>(8e-5 / sim.time_step());
  for (int s = 0; s < steps; ++s) {
    sim.step();
    const EnergyBudget b = sim.energy_budget();
    const Energy e = sim.energy();
    ASSERT_EQ(b.damping, 0.0);
    ASSERT_EQ(b.friction, 0.0);
    ASSERT_EQ(b.bond_broken, 0.0);
    ASSERT_EQ(b.wall_work, 0.0);
    ASSERT_EQ(b.external_work, 0.0);
    const double err = b.error(e);
    const double sn = shadow(sim);
    max_error = std::max(max_error, std::abs(err));
    max_shadow = std::max(max_shadow, sn);
    max_residual = std::max(max_residual, std::abs(err - (sn - s0)));
    max_wall_force = std::max(max_wall_force, sim.wall_force(0));
  }
  ASSERT_GT(max_wall_force, 0.0) << "the ball must reach the wall";
  EXPECT_EQ(sim.bonds_broken(), 0u);
  std::printf("undamped impact: max |error| / E0 = %.3g, max S / E0 = %.3g, max |error - (S - S0)| / E0 = %.3g\n",
              max_error / e0, max_shadow / e0, max_residual / e0);
  // the shadow term is O((omega dt)^2) of the energy: safety 0.2 gives well under 1 %
  EXPECT_LT(max_shadow, 5e-3 * e0);
  EXPECT_LT(max_error, max_shadow + 1e-3 * e0);
  EXPECT_LT(max_error, 5e-3 * e0);
}

TEST(EnergyBudget, FreeVibratingBlockBalancesToTheShadowTerm) {
  // Bonds only (a gap keeps contacts away): the error is S_N - S_0 to second order in the
  // rotation of the bond frames, checked to 1e-3 of the largest S.
  Simulation sim = vibrating_block(0.0);
  const double e0 = sim.energy().total(), s0 = shadow(sim);
  double max_residual = 0.0, max_shadow = 0.0, max_error = 0.0;
  for (int s = 0; s < 20000; ++s) {
    sim.step();
    const double err = sim.energy_budget().error(sim.energy());
    const double sn = shadow(sim);
    max_residual = std::max(max_residual, std::abs(err - (sn - s0)));
    max_shadow = std::max(max_shadow, sn);
    max_error = std::max(max_error, std::abs(err));
  }
  std::printf("vibrating block: max |error| / E0 = %.3g, max S / E0 = %.3g, residual / max S = %.3g\n",
              max_error / e0, max_shadow / e0, max_residual / max_shadow);
  EXPECT_EQ(sim.energy_budget().dissipated(), 0.0);
  EXPECT_LT(max_residual, 1e-3 * max_shadow);
  EXPECT_LT(max_error, 2.0 * max_shadow + 1e-3 * max_shadow);
}

TEST(EnergyBudget, ViscousDampingAtTheWallIsTheKineticEnergyLost) {
  // A sphere dropped on the wall at v with the linear dashpot ratio zeta: the contact ends with
  // no force, so the shadow term is zero before and after and damping_dissipated must equal
  // (1/2) m (v_in^2 - v_out^2) but for the open/close terms, k (v dt)^2 / 8 each = (omega dt)^2 / 4
  // of (1/2) m v^2, here (pi / 2000)^2 / 4 = 6e-7: 1e-5.
  // Independently, the rebound of the clipped spring-dashpot: the force -k x - c x' reaches zero
  // (then the clipped dashpot stops pulling and the sphere flies off) at the first t with
  // omega^2 x + 2 zeta omega x' = 0 on x = (v / w_d) e^{-zeta omega t} sin(w_d t); the
  // rebound speed is |x'| there (0.2 %, the step; without the clip it would be the textbook
  // e = exp(-zeta pi / sqrt(1 - zeta^2)), checked to be below this one).
  const double zeta = 0.3, radius = 1e-3, speed = 1.0, modulus = 2e9, density = 1500.0;
  Material m = elastic_linear(modulus, density);
  m.damping.viscous_ratio = zeta;
  const double mass = 4.0 / 3.0 * M_PI * density * radius * radius * radius;
  const double k = M_PI * radius * modulus, omega = std::sqrt(k / mass);
  const double dt = M_PI / omega / 2000.0;
  Particles p;
  p.add({0, 0, radius + 1e-9}, radius, density, {0, 0, -speed});
  SimulationOptions o;
  o.track_energy = true;
  o.time_step = dt;
  Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
  bool touched = false;
  for (int s = 0; s < 100000; ++s) {
    sim.step();
    if (sim.wall_force(0) > 0.0) touched = true;
    else if (touched && sim.particles().position[0].z() > radius + 1e-9) break;
  }
  ASSERT_TRUE(touched);
  const double v_out = sim.particles().velocity[0].z();
  const EnergyBudget b = sim.energy_budget();
  const double lost = 0.5 * mass * (speed * speed - v_out * v_out);
  std::printf("damped drop: damping %.9g J, kinetic energy lost %.9g J, rel diff %.3g\n", b.damping, lost,
              (b.damping - lost) / lost);
  EXPECT_NEAR(b.damping, lost, 1e-5 * lost);
  EXPECT_EQ(b.friction, 0.0);  // a normal impact loads no shear spring
  EXPECT_NEAR(b.error(sim.energy()), 0.0, 1e-5 * 0.5 * mass * speed * speed);

  // the clipped oscillator, solved here by bisection
  const double wd = omega * std::sqrt(1.0 - zeta * zeta);
  auto x = [&](double t) { return speed / wd * std::exp(-zeta * omega * t) * std::sin(wd * t); };
  auto xdot = [&](double t) {
    return speed * std::exp(-zeta * omega * t) * (std::cos(wd * t) - zeta * omega / wd * std::sin(wd * t));
  };
  auto force = [&](double t) { return omega * omega * x(t) + 2.0 * zeta * omega * xdot(t); };
  double lo = 0.5 * M_PI / wd, hi = M_PI / wd;  // force > 0 at the deepest point, < 0 at x = 0
  for (int it = 0; it < 200; ++it) (force(0.5 * (lo + hi)) > 0.0 ? lo : hi) = 0.5 * (lo + hi);
  const double rebound = -xdot(lo);
  const double e_free = std::exp(-zeta * M_PI / std::sqrt(1.0 - zeta * zeta));
  std::printf("damped drop: rebound %.6g, clipped analytic %.6g, unclipped e %.6g\n", v_out, rebound, e_free * speed);
  EXPECT_NEAR(v_out, rebound, 2e-3 * rebound);
  EXPECT_GT(rebound, e_free * speed);
  const double lost_analytic = 0.5 * mass * (speed * speed - rebound * rebound);
  EXPECT_NEAR(b.damping, lost_analytic, 5e-3 * lost_analytic);
}

TEST(EnergyBudget, SlidingFrictionWorkIsMuNTimesTheSlip) {
  // A sphere resting on the wall under gravity at its equilibrium overlap (F_n = m g, no
  // bounce) and sliding at v0 without spin: friction mu m g decelerates it and spins it up
  // until it rolls at 5/7 v0. The slip velocity falls linearly from v0 to 0 over
  // t = 2 v0 / (7 mu g), so the slip is v0^2 / (7 mu g) and the friction work mu m g slip =
  // m v0^2 / 7 (= the kinetic energy lost, 2/7 of (1/2) m v0^2). 0.5 %: the last slipping
  // step and the load-up of the shear spring ((mu m g)^2 / (2 k_s), ~1e-8 of it).
  // Also summed here from the simulation: mu m g times the slip of the contact point.
  // Undamped: the shear dashpot is not capped by Coulomb, so at the first step (zero history)
  // it would act with the whole c_s v0 and take 13 % of the energy; the spring alone leaves
  // rolling with an oscillation of energy ~(mu m g)^2 / (2 k_s), negligible.
  const double mu = 0.4, radius = 1e-3, v0 = 0.2, g = 9.81;
  Material m = elastic_linear(2e9, 1500.0);
  m.contact.friction = mu;
  Particles p = sphere_on_floor(m, radius, g, {v0, 0, 0});
  const double mass = p.mass[0];
  SimulationOptions o;
  o.track_energy = true;
  o.safety = 0.1;
  Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
  sim.set_gravity({0, 0, -g});
  const double t_roll = 2.0 * v0 / (7.0 * mu * g);
  const auto steps = static_cast<int>(1.5 * t_roll / sim.time_step());
  double slip = 0.0, previous = v0;  // contact-point slip speed v_x - w_y h, trapezoid
  for (int s = 0; s < steps; ++s) {
    sim.step();
    const auto& q = sim.particles();
    const double h = q.position[0].z();
    const double now = q.velocity[0].x() - q.angular_velocity[0].y() * h;
    slip += 0.5 * sim.time_step() * (std::abs(previous) + std::abs(now));
    previous = now;
  }
  const EnergyBudget b = sim.energy_budget();
  const double expected = mass * v0 * v0 / 7.0;
  std::printf("sliding: friction %.9g J, m v0^2 / 7 = %.9g J, mu m g slip = %.9g J, damping %.3g J, error %.3g J\n",
              b.friction, expected, mu * mass * g * slip, b.damping, b.error(sim.energy()));
  EXPECT_NEAR(b.friction, expected, 5e-3 * expected);
  EXPECT_NEAR(b.friction, mu * mass * g * slip, 5e-3 * expected);
  EXPECT_NEAR(sim.particles().velocity[0].x(), 5.0 / 7.0 * v0, 0.01 * v0);
  // gravity did (almost) no work: the sphere stays at its overlap
  EXPECT_LT(std::abs(b.external_work), 1e-3 * expected);
  EXPECT_EQ(b.damping, 0.0);
  EXPECT_NEAR(b.error(sim.energy()), 0.0, 1e-3 * expected);
}

TEST(EnergyBudget, RollingResistanceDissipatesTheRollingSpheresEnergy) {
  // A sphere rolling without slip on the wall (v0 = omega R) under gravity, at its equilibrium
  // overlap, with rolling resistance at the wall (mu_r, R* = R): the moment mu_r R m g brakes
  // it at a = -(5/7) mu_r g (m a = -F_s, I alpha = F_s R - M, a = alpha R, I = 2/5 m R^2) until
  // it stops, so rolling slip dissipates its whole kinetic energy, 7/10 m v0^2, in the friction
  // term. 1 %: the spring keeps (mu_r R m g)^2 / (2 k_r) ~ 1e-6 of it and the sphere rocks a
  // little on it at the end; the budget closes to 1e-3 of it.
  const double mu_r = 0.1, radius = 1e-3, v0 = 0.01, g = 9.81;
  Material m = elastic_linear(2e9, 1500.0);
  m.contact.friction = 0.5;  // enough to keep it from sliding (it needs 2/7 mu_r)
  m.contact.rolling_friction = mu_r;
  m.contact.rolling_at_walls = true;
  Particles p = sphere_on_floor(m, radius, g, {v0, 0, 0});
  const double mass = p.mass[0];
  p.angular_velocity[0] = Vec3(0, v0 / p.position[0].z(), 0);  // rolling: v = omega h
  SimulationOptions o;
  o.track_energy = true;
  o.safety = 0.2;
  Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
  sim.set_gravity({0, 0, -g});
  const double t_stop = v0 / (5.0 / 7.0 * mu_r * g);
  const double max_error = max_balance_error(sim, 1.2 * t_stop);
  const EnergyBudget b = sim.energy_budget();
  const double expected = 0.7 * mass * v0 * v0;
  std::printf("rolling: friction %.9g J, 7/10 m v0^2 = %.9g J, v %.3g m/s, max |error| %.3g J\n", b.friction,
              expected, sim.particles().velocity[0].x(), max_error);
  EXPECT_NEAR(b.friction, expected, 0.01 * expected);
  EXPECT_LT(std::abs(sim.particles().velocity[0].x()), 0.01 * v0);
  EXPECT_LT(max_error, 1e-3 * expected);
}

TEST(EnergyBudget, BreakingImpactWithRollingResistanceBalances) {
  // The breaking impact below with rolling resistance at every unbonded contact and at the
  // wall: the rolling springs' energy is in the contacts' strain, their slip in friction.
  Material m = published_coal();
  m.contact.rolling_friction = 0.5;
  m.contact.rolling_at_walls = true;
  Simulation sim = lattice_ball_on_wall(m, 20.0, 3.2e-3);
  const double input = sim.energy_budget().input();
  const double max_error = max_balance_error(sim, 1.2e-4);
  std::printf("breaking impact with rolling: %zu bonds broken, friction %.3f of input, max |error| / input %.3g\n",
              sim.bonds_broken(), sim.energy_budget().friction / input, max_error / input);
  EXPECT_GT(sim.bonds_broken(), 0u);
  EXPECT_LT(max_error, 1e-3 * input);
}

TEST(EnergyBudget, ABrokenBondReleasesTheStrainEnergyAtItsStrength) {
  // Two touching bonded spheres pulled apart at relative speed v (twice the critical one): the
  // bond breaks in tension when F_n reaches sigma_c A, releasing (sigma_c A)^2 / (2 k-bar_n A),
  // to the step: F_n grows by at most k-bar_n A v dt in a step, so the value is within
  // sigma_c A v dt / 2. No damping, no contact (they separate): the balance closes to round-off
  // once they fly apart (no force, so no shadow term): 1e-9.
  Material m = elastic_linear(1e9, 2000.0);
  m.bond.tensile_strength = 2e6;
  m.bond.cohesion = 1e12;
  const double radius = 1e-3;
  const double mass = 4.0 / 3.0 * M_PI * m.density * radius * radius * radius;
  const double area = M_PI * radius * radius, kn_area = m.bond.effective_modulus / (2.0 * radius) * area;
  const double fc = m.bond.tensile_strength * area;
  const double v = 2.0 * fc / std::sqrt(0.5 * mass * kn_area);
  Particles p;
  p.add({0, 0, 0}, radius, m.density, {-0.5 * v, 0, 0});
  p.add({2 * radius, 0, 0}, radius, m.density, {0.5 * v, 0, 0});
  Bonds bonds = install_bonds(p, m.bond, 1);
  ASSERT_EQ(bonds.size(), 1u);
  SimulationOptions o;
  o.track_energy = true;
  o.time_step = 2.0 * M_PI * std::sqrt(0.5 * mass / kn_area) / 4000.0;
  Simulation sim(std::move(p), std::move(bonds), {}, m, o);
  const double e0 = sim.energy().total();
  sim.run(4000);
  ASSERT_EQ(sim.bonds().status[0], BondStatus::broken_tensile);
  const EnergyBudget b = sim.energy_budget();
  const double expected = fc * fc / (2.0 * kn_area);
  std::printf("broken bond: released %.9g J, (sigma_c A)^2 / (2 kA) = %.9g J, step bound %.3g J, error %.3g J\n",
              b.bond_broken, expected, 0.5 * fc * v * sim.time_step(), b.error(sim.energy()));
  EXPECT_NEAR(b.bond_broken, expected, 0.5 * fc * v * sim.time_step());
  // and between the energies at the last intact load and at the failing load
  const double f_fail = sim.bonds().normal_force[0];
  EXPECT_LE(b.bond_broken, f_fail * f_fail / (2.0 * kn_area));
  EXPECT_GE(b.bond_broken, (f_fail - kn_area * v * sim.time_step()) * f_fail / (2.0 * kn_area));
  EXPECT_EQ(b.damping, 0.0);
  EXPECT_EQ(b.friction, 0.0);
  EXPECT_NEAR(b.error(sim.energy()), 0.0, 1e-9 * e0);
}

TEST(EnergyBudget, MovingWallWorkIsTheKineticEnergyItGives) {
  // A wall at speed V hits a resting sphere, which leaves elastically at 2V: the wall did the
  // work (1/2) m (2V)^2 = 2 m V^2, to the rebound's 0.1 % (twice that on the energy).
  Material m = elastic_linear(2e9, 1500.0);
  const double radius = 1e-3, speed = 0.5;
  Particles p;
  p.add({0, 0, radius + 1e-6}, radius, m.density);
  const double mass = p.mass[0];
  SimulationOptions o;
  o.track_energy = true;
  o.time_step = M_PI * std::sqrt(mass / (M_PI * radius * 2e9)) / 2000.0;
  Simulation sim(std::move(p), Bonds{}, {Wall{Vec3::Zero(), Vec3::UnitZ(), Vec3(0, 0, speed)}}, m, o);
  sim.run(20000);
  const EnergyBudget b = sim.energy_budget();
  const double expected = 2.0 * mass * speed * speed;
  std::printf("moving wall: work %.9g J, 2 m V^2 = %.9g J, error %.3g J\n", b.wall_work, expected,
              b.error(sim.energy()));
  EXPECT_NEAR(b.wall_work, expected, 2e-3 * expected);
  EXPECT_NEAR(b.error(sim.energy()), 0.0, 1e-5 * expected);
}

TEST(EnergyBudget, GravityAndLoadsAreInputWork) {
  // A free sphere falling under gravity with a constant sideways load: their work is exactly
  // m g . dx + F . dx (the leapfrog integrates a constant force exactly in this sense), and it
  // equals the kinetic energy gained to round-off.
  Material m = elastic_linear(2e9, 1500.0);
  Particles p;
  p.add({0, 0, 0}, 1e-3, m.density, {0.1, 0, 0});
  SimulationOptions o;
  o.track_energy = true;
  o.time_step = 1e-6;
  Simulation sim(std::move(p), Bonds{}, {}, m, o);
  const Vec3 x0 = sim.particles().position[0];
  const double mass = sim.particles().mass[0];
  sim.set_gravity({0, 0, -9.81});
  sim.add_load(0, {1e-5, 2e-5, 0});
  sim.run(1000);
  const Vec3 x1 = sim.particles().position[0];
  sim.set_gravity({0, 0, -4.0});  // a change of gravity banks the work so far
  sim.run(1000);
  const Vec3 x2 = sim.particles().position[0];
  const EnergyBudget b = sim.energy_budget();
  const Energy e = sim.energy();
  const double ke0 = 0.5 * mass * 0.01;
  const double by_hand = Vec3(1e-5, 2e-5, 0).dot(x2 - x0) + mass * (-9.81) * (x1 - x0).z() + mass * (-4.0) * (x2 - x1).z();
  EXPECT_NEAR(b.external_work, by_hand, 1e-12 * by_hand);
  EXPECT_NEAR(b.external_work, e.total() - ke0, 1e-9 * (e.total() - ke0));
  EXPECT_NEAR(b.error(e), 0.0, 1e-9 * e.total());
}

TEST(EnergyBudget, LocalDampingIsInTheBudget) {
  // The vibrating block with PFC local damping alpha = 0.3: the energy it removes is all in
  // damping_dissipated (most of the initial energy), the balance to the shadow term.
  Simulation sim = vibrating_block(0.3);
  const double e0 = sim.energy().total(), s0 = shadow(sim);
  sim.run(20000);
  const EnergyBudget b = sim.energy_budget();
  const Energy e = sim.energy();
  std::printf("local damping: damping / E0 = %.4g, remaining / E0 = %.4g, error / E0 = %.3g, (S - S0) / E0 = %.3g\n",
              b.damping / e0, e.total() / e0, b.error(e) / e0, (shadow(sim) - s0) / e0);
  EXPECT_GT(b.damping, 0.5 * e0);
  EXPECT_NEAR(b.error(e), shadow(sim) - s0, 1e-3 * e0);
}

TEST(EnergyBudget, BreakingImpactBalancesWithinAPermille) {
  // The published coal set (published_coal()) on a simple cubic ball at 20 m/s, oblique: bonds
  // break, dashpots and friction work. The balance error is the shadow term and the open/close
  // terms of the contacts, O((omega dt)^2) of the energy in the springs, with omega dt of a
  // single spring about 0.2 / sqrt(number of springs on a particle) at the automatic step:
  // measured 1.3e-4 of the input energy at its largest; the test allows 1e-3.
  Simulation sim = lattice_ball_on_wall(published_coal(), 20.0, 3.2e-3);
  const double input = sim.energy_budget().input();
  double max_error = 0.0;
  const auto steps = static_cast<int>(1.2e-4 / sim.time_step());
  double strain_mismatch = 0.0;  // the kernels' strain sums against energy()'s pass
  for (int s = 0; s < steps; ++s) {
    sim.step();
    const EnergyBudget b = sim.energy_budget();
    const Energy e = sim.energy();
    max_error = std::max(max_error, std::abs(b.error(e)));
    strain_mismatch = std::max({strain_mismatch, std::abs(b.bond_strain - e.bond_strain),
                                std::abs(b.contact_strain - e.contact_strain),
                                std::abs(b.error(sim.kinetic_energy()) - b.error(e))});
  }
  EXPECT_LT(strain_mismatch, 1e-12 * input);
  const EnergyBudget b = sim.energy_budget();
  const Energy e = sim.energy();
  std::printf("breaking impact: %zu of %zu bonds broken; input %.4g J: kinetic %.3f, strain %.3f, damping %.3f, "
              "friction %.3f, broken %.3f; max |error| / input %.3g\n",
              sim.bonds_broken(), sim.bonds().size(), input,
              (e.kinetic_translational + e.kinetic_rotational) / input, (e.bond_strain + e.contact_strain) / input,
              b.damping / input, b.friction / input, b.bond_broken / input, max_error / input);
  EXPECT_GT(sim.bonds_broken(), 0u);
  EXPECT_GT(b.damping, 0.0);
  EXPECT_GT(b.friction, 0.0);
  EXPECT_GT(b.bond_broken, 0.0);
  EXPECT_LT(max_error, 1e-3 * input);
}

TEST(EnergyBudget, HertzMindlinImpactBalances) {
  // The same ball with Hertz-Mindlin contacts (restitution 0.5). Mindlin's stiffness follows the
  // overlap, so |F_s|^2 / (2 k_s) changes with k_s at a fixed F_s: 3.9e-3 of the input went
  // unaccounted at its largest before the spring was rescaled as the contact unloads (Di Renzo &
  // Di Maio 2004) and the change of its energy with k_s booked as lost (contact_law.hpp);
  // measured 8.6e-5 since. What remains: the Hertz spring is not linear over a step (the
  // trapezoid of F over the overlap increment is not its integral). The test allows 1e-3.
  Material m = published_coal();
  m.contact.model = ContactModel::hertz_mindlin;
  m.contact.youngs_modulus = 2.3e9;
  m.contact.poisson_ratio = 0.29;
  m.contact.restitution = 0.5;
  m.damping.viscous_ratio = 0.0;  // the restitution is this model's damping
  Simulation sim = lattice_ball_on_wall(m, 20.0, 3.2e-3);
  const double input = sim.energy_budget().input();
  const double max_error = max_balance_error(sim, 1.2e-4);
  const EnergyBudget b = sim.energy_budget();
  std::printf("hertz impact: %zu bonds broken; damping %.3f, friction %.3f, broken %.3f of input; max |error| / "
              "input %.3g\n",
              sim.bonds_broken(), b.damping / input, b.friction / input, b.bond_broken / input, max_error / input);
  EXPECT_GT(b.damping, 0.0);
  EXPECT_LT(max_error, 1e-3 * input);
}

TEST(EnergyBudget, BondDashpotsDampTheBondsOscillationsAtTheirRatio) {
  // A bonded pair, free in space, started with a stretch and a twist: the bond's normal and twist
  // springs ring against the pair's reduced mass m* = m / 2 and reduced inertia I* = I / 2. With
  // bond dashpots of ratio zeta each oscillation decays as a damped oscillator's: successive
  // maxima of the same sign fall by exp(-2 pi zeta / sqrt(1 - zeta^2)) (0.533 at zeta = 0.1), and
  // everything lost is booked as damping. The normal and twist modes do not couple (a straight
  // pair). 2 % on the ratio: the peak of a sampled oscillation at ~60 steps a period.
  Material m = elastic_linear(1e9, 1000.0);
  m.bond.installation_gap = 0.1e-3;
  m.bond.viscous_ratio_normal = 0.1;
  m.bond.viscous_ratio_rotational = 0.1;
  const double radius = 1e-3, d = 2 * radius + 0.05e-3;
  Particles p;
  p.add({-d / 2, 0, 0}, radius, m.density, Vec3::Zero(), Vec3::Zero());
  p.add({d / 2, 0, 0}, radius, m.density, Vec3::Zero(), Vec3::Zero());
  Bonds b = install_bonds(p, m.bond, 1);
  ASSERT_EQ(b.size(), 1u);
  p.position[1].x() += 1e-7;                 // stretch
  p.angular_velocity[0] = Vec3(-50.0, 0, 0);  // twist (opposite spins about the bond)
  p.angular_velocity[1] = Vec3(50.0, 0, 0);
  SimulationOptions o;
  o.track_energy = true;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  const double input = sim.energy_budget().input();
  std::vector<double> fn_peaks, mt_peaks;
  double fn1 = 0, fn2 = 0, mt1 = 0, mt2 = 0, max_error = 0;
  for (int s = 0; s < 2000; ++s) {
    sim.step();
    const double fn = sim.bonds().normal_force[0], mt = sim.bonds().twist_moment[0];
    if (s > 1 && fn1 > fn2 && fn1 > fn && fn1 > 0) fn_peaks.push_back(fn1);
    if (s > 1 && mt1 > mt2 && mt1 > mt && mt1 > 0) mt_peaks.push_back(mt1);
    fn2 = fn1, fn1 = fn, mt2 = mt1, mt1 = mt;
    max_error = std::max(max_error, std::abs(sim.energy_budget().error(sim.energy())));
  }
  const double expected = std::exp(-2 * std::acos(-1.0) * 0.1 / std::sqrt(1 - 0.01));
  ASSERT_GE(fn_peaks.size(), 3u);
  ASSERT_GE(mt_peaks.size(), 3u);
  EXPECT_NEAR(fn_peaks[2] / fn_peaks[1], expected, 0.02 * expected);
  EXPECT_NEAR(mt_peaks[2] / mt_peaks[1], expected, 0.02 * expected);
  const EnergyBudget e = sim.energy_budget();
  EXPECT_GT(e.damping, 0.9 * input);  // rung down: nearly all of it dissipated by now
  // the balance oscillates with the leapfrog's shadow energy, ~(w dt)^2 / 8 = 2.7e-3 of it at
  // w dt = 0.146 for the normal mode (measured 3.5e-3)
  EXPECT_LT(max_error, 1e-2 * input);
}

TEST(EnergyBudget, HeavyBondDashpotsStayStableAtTheEstimatedStep) {
  // The same pair with a bond dashpot of ratio 4 (overdamped) and the step at 0.8 of the
  // estimate. The central difference is stable for a damped oscillator below
  // (2 / omega)(sqrt(1 + zeta^2) - zeta): 0.25 / omega at zeta = 4, where an estimate of the
  // springs alone gives 1.1 / omega at this safety, and the pair's stretch grows each step. With
  // the dashpots in the estimate the stretch creeps back (overdamped) and nothing runs away.
  Material m = elastic_linear(1e9, 1000.0);
  m.bond.installation_gap = 0.1e-3;
  m.bond.viscous_ratio_normal = 4.0;
  const double radius = 1e-3, d = 2 * radius + 0.05e-3;
  Particles p;
  p.add({-d / 2, 0, 0}, radius, m.density, Vec3::Zero(), Vec3::Zero());
  p.add({d / 2, 0, 0}, radius, m.density, Vec3::Zero(), Vec3::Zero());
  Bonds b = install_bonds(p, m.bond, 1);
  ASSERT_EQ(b.size(), 1u);
  p.position[1].x() += 1e-7;
  SimulationOptions o;
  o.safety = 0.8;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  auto stretch = [&] { return sim.particles().position[1].x() - sim.particles().position[0].x() - d; };
  double previous = stretch();
  for (int s = 0; s < 3000; ++s) {
    ASSERT_NO_THROW(sim.step()) << s;
    const double now = stretch();
    ASSERT_TRUE(std::isfinite(now)) << s;
    // overdamped: the stretch creeps back to rest, never past it nor growing
    ASSERT_LE(std::abs(now), std::abs(previous) * (1.0 + 1e-9) + 1e-18) << s;
    previous = now;
  }
  EXPECT_LT(std::abs(previous), 0.9e-7);
}

TEST(EnergyBudget, CanBeSwitchedOff) {
  Material m = elastic_linear(1e9, 1500.0);
  m.damping.viscous_ratio = 0.5;
  SimulationOptions o;
  o.track_energy = false;
  Simulation off = lattice_ball_on_wall(m, 5.0, 2e-3, o);
  o.track_energy = true;
  Simulation on = lattice_ball_on_wall(m, 5.0, 2e-3, o);
  off.run(500);
  on.run(500);
  ASSERT_GT(on.energy_budget().damping, 0.0);
  EXPECT_FALSE(off.energy_budget().tracked);
  EXPECT_EQ(off.energy_budget().damping, 0.0);
  // tracking changes no result
  for (std::size_t i = 0; i < on.particles().size(); ++i) {
    EXPECT_EQ(off.particles().position[i], on.particles().position[i]);
    EXPECT_EQ(off.particles().velocity[i], on.particles().velocity[i]);
  }
}

TEST(EnergyBudget, AGripsWorkIsTheEnergyItPutsIn) {
  // Two bonded spheres along z; the lower one is driven down at 0.5 m/s (a grip), the upper one
  // free and undamped. Work done by the grip = -F . v summed over the steps. What it puts in
  // goes to the bond's strain energy and the free sphere's motion: the balance must hold to the
  // integrator's shadow term (as for the walls: far below 1e-3 of the input at safety 0.2), and
  // the grip's particle keeps its velocity and does not rotate. The pull by hand: the bond's
  // normal force is the grip's load, F_z on the grip = +k_n A (stretch) while stretched.
  Material m = elastic_linear(1e9, 1500.0);
  const double R = 0.5e-3, v = 0.5;
  Particles p;
  p.add(Vec3(0, 0, 0), R, m.density);
  p.add(Vec3(0, 0, 2 * R), R, m.density);
  Bonds b = install_bonds(p, m.bond, 1);
  ASSERT_EQ(b.size(), 1u);
  Simulation sim(std::move(p), std::move(b), {}, m, tracked());
  const std::size_t g = sim.drive({0}, Vec3(0, 0, -v));
  EXPECT_EQ(g, 0u);
  const double kn_area = m.bond.effective_modulus / (2 * R) * M_PI * R * R;
  double max_error = 0.0, max_input = 0.0, max_pull_deviation = 0.0;
  const auto steps = static_cast<int>(2e-5 / sim.time_step());
  for (int s = 0; s < steps; ++s) {
    sim.step();
    const EnergyBudget e = sim.energy_budget();
    max_error = std::max(max_error, std::abs(e.error(sim.energy())));
    max_input = std::max(max_input, e.wall_work);
    // stretched (the touching contact open): the bond alone pulls the grip up, k_n A x stretch
    const Particles& q = sim.particles();
    const double stretch = (q.position[1] - q.position[0]).norm() - 2 * R;
    if (stretch > 1e-3 * R)
      max_pull_deviation = std::max(max_pull_deviation, std::abs(sim.driven_force(0).z() / (kn_area * stretch) - 1.0));
  }
  ASSERT_GT(max_input, 0.0);
  EXPECT_LT(max_error / max_input, 1e-3);
  const Particles& q = sim.particles();
  EXPECT_EQ(q.velocity[0], Vec3(0, 0, -v));
  EXPECT_EQ(q.angular_velocity[0].norm(), 0.0);
  EXPECT_NEAR(q.position[0].z(), -v * sim.time(), 1e-12);
  // the incremental bond force lags the stretch by at most a step's increment: 2 %
  EXPECT_GT(max_pull_deviation, 0.0);
  EXPECT_LT(max_pull_deviation, 0.02);
  // misuse is an input error
  EXPECT_THROW(sim.drive({0}, Vec3::Zero()), InputError);
  EXPECT_THROW(sim.drive({7}, Vec3::Zero()), InputError);
  EXPECT_THROW(sim.set_gravity(Vec3(0, 0, -9.81)), InputError);
}
