// The model extensions of issue #8, each against hand-computed numbers: Weibull bond strengths,
// rate-dependent bond strength, rolling resistance at unbonded contacts, flat-jointed bonds.
#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

#include "agglo/flat_joint.hpp"
#include "agglo/lattice.hpp"
#include "agglo/rolling_resistance.hpp"
#include "agglo/strength.hpp"
#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

TEST(WeibullStrength, ScaleMeanAndVarianceByHand) {
  // m = 3, mean 10 MPa: Gamma(4/3) = 0.8929795, scale = 11.19847 MPa; Gamma(5/3) = 0.9027453,
  // variance = scale^2 (0.9027453 - 0.8929795^2) = 13.2093 MPa^2 (std 3.6345 MPa, CV 0.363).
  const WeibullStrength w(10e6, 3.0, 7);
  EXPECT_NEAR(w.scale(), 11.19847e6, 20.0);
  EXPECT_NEAR(WeibullStrength::mean_of(w.scale(), 3.0), 10e6, 1e-3);
  EXPECT_NEAR(WeibullStrength::variance_of(w.scale(), 3.0), 13.2093e12, 0.0005e12);
  // 200,000 keyed samples: the sample mean within 4 standard errors (4 x 3.63e6 / sqrt(2e5) =
  // 32.5 kPa), the variance within 2 % (its standard error is about 0.3 % here)
  const int n = 200000;
  double sum = 0.0, sum2 = 0.0, lo = 1e300;
  for (int k = 0; k < n; ++k) {
    const double x = w.sample(static_cast<std::uint64_t>(k));
    sum += x;
    sum2 += x * x;
    lo = std::min(lo, x);
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 10e6, 32.5e3);
  EXPECT_NEAR(var, 13.2093e12, 0.02 * 13.2093e12);
  EXPECT_GT(lo, 0.0);
  // a second modulus: m = 10, CV = sqrt(Gamma(1.2) / Gamma(1.1)^2 - 1) = 0.1203
  const WeibullStrength w10(1.0, 10.0, 1);
  EXPECT_NEAR(std::sqrt(WeibullStrength::variance_of(w10.scale(), 10.0)), 0.1203, 5e-4);
}

TEST(WeibullStrength, InstalledBondsShareOneQuantileForBothStrengths) {
  Material m = elastic_linear(1e9, 2000.0);
  m.bond.strength_distribution = "weibull";
  m.bond.weibull_modulus = 5.0;
  m.bond.tensile_strength = 8e6;
  m.bond.cohesion = 4e6;
  Particles p;
  const double r = 1e-3;
  for (int i = 0; i < 4001; ++i) p.add({2.0 * r * i, 0, 0}, r, m.density);
  const Bonds b = install_bonds(p, m.bond, 3);
  ASSERT_EQ(b.size(), 4000u);
  double sum = 0.0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    sum += b.tensile_strength[k];
    EXPECT_NEAR(b.cohesion[k], 0.5 * b.tensile_strength[k], 1e-9 * b.tensile_strength[k]);
  }
  // m = 5: CV = 0.2291; mean within 4 standard errors (4 x 0.2291 x 8 MPa / sqrt(4000) = 116 kPa)
  EXPECT_NEAR(sum / 4000.0, 8e6, 116e3);
  // the normal law is unchanged by the new keys
  m.bond.strength_distribution = "normal";
  const Bonds c = install_bonds(p, m.bond, 3);
  for (std::size_t k = 0; k < c.size(); ++k) EXPECT_EQ(c.tensile_strength[k], 8e6);
}

TEST(RateDependentStrength, FactorByHand) {
  BondParameters bp;
  bp.rate_coefficient = 0.1;
  bp.rate_reference = 1.0;
  const ParallelBondLaw law(bp);
  EXPECT_DOUBLE_EQ(law.strength_factor(0.5), 1.0);   // below the reference rate: static
  EXPECT_DOUBLE_EQ(law.strength_factor(1.0), 1.0);
  EXPECT_NEAR(law.strength_factor(10.0), 1.1, 1e-12);
  EXPECT_NEAR(law.strength_factor(1000.0), 1.3, 1e-12);
  // the filter: tau = 1e-5 s, dt = 1e-6 s, from 0 toward 10 /s: 10 x 1e-6 / 1.1e-5 = 0.90909 /s
  bp.rate_time_constant = 1e-5;
  EXPECT_NEAR(ParallelBondLaw(bp).filtered_rate(0.0, 10.0, 1e-6), 0.9090909, 1e-6);
  bp.rate_time_constant = 0.0;
  EXPECT_DOUBLE_EQ(ParallelBondLaw(bp).filtered_rate(3.0, 10.0, 1e-6), 10.0);
  bp.rate_coefficient = 0.0;
  EXPECT_DOUBLE_EQ(ParallelBondLaw(bp).strength_factor(1e6), 1.0);
}

TEST(RateDependentStrength, PulledPairBreaksAtTheFactorOfItsOwnRate) {
  // Two heavy particles (R = 1 mm, L = 2 mm) pulled apart at a constant relative speed u: the
  // bond's strain rate is u / L and it breaks when F_n = sigma_c A (1 + C log10(u / L / rate_0)).
  // C = 0.1, rate_0 = 1 /s: u = 0.02 m/s (10 /s) gives 1.1, u = 2 m/s (1000 /s) gives 1.3.
  // The particles are so heavy (1e12 kg/m^3) that the bond does not slow them before it breaks.
  // Unfiltered (tau = 0), and for the slow pull filtered with tau = 1e-5 s, 1/22 of the time to
  // break (the filtered rate has then reached u / L to e^-22).
  Material m = elastic_linear(1e9, 1e12);
  m.bond.tensile_strength = 2e6;
  m.bond.cohesion = 1e15;
  m.bond.rate_coefficient = 0.1;
  m.bond.rate_reference = 1.0;
  const double r = 1e-3, area = M_PI * r * r, kn_area = 1e9 / (2 * r) * area;
  for (auto [u, factor, tau] : {std::tuple{0.02, 1.1, 0.0}, std::tuple{2.0, 1.3, 0.0}, std::tuple{0.02, 1.1, 1e-5}}) {
    m.bond.rate_time_constant = tau;
    Particles p;
    p.add({0, 0, 0}, r, m.density, {-0.5 * u, 0, 0});
    p.add({2 * r, 0, 0}, r, m.density, {0.5 * u, 0, 0});
    Bonds b = install_bonds(p, m.bond, 1);
    const double t_break = factor * m.bond.tensile_strength * area / (kn_area * u);
    SimulationOptions o;
    o.time_step = t_break / 2000.0;
    Simulation sim(std::move(p), std::move(b), {}, m, o);
    sim.run(2100);
    ASSERT_EQ(sim.bonds().status[0], BondStatus::broken_tensile) << "u = " << u;
    // the force it broke under: within one step's increment (0.05 %) of the dynamic strength
    EXPECT_NEAR(sim.bonds().normal_force[0] / (m.bond.tensile_strength * area), factor, 1e-3) << "u = " << u;
  }
}

TEST(RollingResistance, SpringAndMomentLimitByHand) {
  // k_n = 1e6 N/m, R* = 1 mm, mu_r = 0.1: k_r = 2.25 x 1e6 x 0.01 x 1e-6 = 0.0225 N m/rad;
  // the limit at F_n = 1 N is mu_r R* F_n = 1e-4 N m.
  const RollingResistanceLaw law{0.1};
  EXPECT_NEAR(law.stiffness(1e6, 1e-3), 0.0225, 1e-15);
  Vec3 m = Vec3::Zero();
  const Vec3 n = Vec3::UnitZ();
  Vec3 out = law.update(m, n, {1e-3, 0, 5e-3}, 1e6, 1e-3, 1.0);  // the twist part (z) is not resisted
  EXPECT_NEAR(out.x(), -2.25e-5, 1e-18);
  EXPECT_EQ(out.z(), 0.0);
  out = law.update(m, n, {1e-2, 0, 0}, 1e6, 1e-3, 1.0);  // -2.475e-4 > 1e-4: capped
  EXPECT_NEAR(out.norm(), 1e-4, 1e-16);
  EXPECT_NEAR(out.x(), -1e-4, 1e-16);
  out = law.update(m, n, Vec3::Zero(), 1e6, 1e-3, 0.0);  // no normal force, no moment
  EXPECT_EQ(out.norm(), 0.0);
}

TEST(RollingResistance, BallRollingOnTheFloorDeceleratesAtFiveSeventhsMuRG) {
  // A sphere rolling without slip on a wall under gravity g: the plastic rolling moment
  // mu_r R m g decelerates it at a = mu_r g / (1 + I/(m R^2)) = (5/7) mu_r g (uniform sphere).
  // mu_r = 0.1, g = 9.81: a = 0.7007 m/s^2; after 0.03 s from 0.1 m/s: 0.078979 m/s.
  for (double mu_r : {0.0, 0.1}) {
    Material m = elastic_linear(1e8, 2500.0);
    m.contact.rolling_friction = mu_r;
    m.contact.rolling_at_walls = true;
    const double r = 1e-3, g = 9.81, v0 = 0.1;
    Particles p = sphere_on_floor(m, r, g, {v0, 0, 0});
    p.angular_velocity[0] = Vec3(0, v0 / r, 0);
    SimulationOptions o;
    Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
    sim.set_gravity({0, 0, -g});
    const auto steps = static_cast<std::uint64_t>(0.03 / sim.time_step());
    sim.run(steps);
    const double t = sim.time();
    const double expected = v0 - 5.0 / 7.0 * mu_r * g * t;
    EXPECT_NEAR(sim.particles().velocity[0].x(), expected, 2e-3 * v0) << "mu_r = " << mu_r;
    // still rolling, not sliding: v = omega R
    EXPECT_NEAR(sim.particles().angular_velocity[0].y() * r, sim.particles().velocity[0].x(), 2e-3 * v0);
  }
}

namespace {

// Springs and broken-element histories for the hand checks (the loads do not depend on them).
const FlatJointSprings springs{1e6, 1e6, 1.0};
Vec3 element_shear[FlatJointLaw::max_elements];

FlatJointLaw flat_joint(int elements, double friction = 0.5) {
  FlatJointLaw j;
  j.elements = elements;
  j.friction = friction;
  j.tan_friction_angle = std::tan(28.0 * M_PI / 180.0);
  return j;
}

}  // namespace

TEST(FlatJoint, WholeJointCarriesTheParallelBondsLoads) {
  // Every element bonded: the elements' forces sum to the bond's normal force, their moments
  // about the centre to its bending moment (sum A_e w_e w_e^T = I at rho = R / sqrt 2), the
  // shear and twist pass through; exact but for rounding.
  const FlatJointLaw j = flat_joint(5);
  std::uint8_t bonded = j.all_bonded();
  const Vec3 n(0, 0, 1), axis(1, 0, 0), fs(1.0, 2.0, 0.0), mb(2e-4, -5e-4, 0.0);
  FlatJointLoads out;
  const BondStatus st = j.update(bonded, axis, n, 3.0, fs, Vec3::Zero(), 1e-4, mb, 1e-3, springs, 1e15, 1e15, element_shear, out);
  EXPECT_EQ(st, BondStatus::intact);
  EXPECT_EQ(bonded, 0x1f);
  EXPECT_NEAR(out.normal, 3.0, 1e-12);
  EXPECT_NEAR((out.bending - mb).norm(), 0.0, 1e-15);
  EXPECT_NEAR((out.shear - fs).norm(), 0.0, 1e-12);
  EXPECT_NEAR(out.twist, 1e-4, 1e-18);
}

TEST(FlatJoint, TheMostStretchedElementBreaksAloneAndTheRestStillBend) {
  // N = 4, axis x, n = z, pure bending M = (0, -m, 0): element 0 at r = rho (1, 0, 0) has w =
  // r x n = (0, -rho, 0), so F_0 = A_e rho m / I = m / (2 rho) (tension), element 2 the same in
  // compression, 1 and 3 none. sigma_0 = rho m / I; the strength is set at sigma_0 / 1.1: element
  // 0 breaks alone. Then the joint applies element 2's compression: F_n = -F_0 and M_b = F_2 w_2
  // = (0, -m / 2, 0), half the moment. A parallel bond's periphery stress m R / I is sqrt 2
  // times the element's: at 0.9 of that strength the flat joint holds while the parallel bond
  // breaks.
  const double radius = 1e-3, area = M_PI * radius * radius, inertia = 0.25 * area * radius * radius;
  const double rho = radius / std::sqrt(2.0), m = 1e-3;
  const double sigma0 = rho * m / inertia, f0 = m / (2 * rho);
  const FlatJointLaw j = flat_joint(4);
  const Vec3 n(0, 0, 1), axis(1, 0, 0), mb(0, -m, 0);
  std::uint8_t bonded = j.all_bonded();
  FlatJointLoads out;
  EXPECT_EQ(j.update(bonded, axis, n, 0.0, Vec3::Zero(), Vec3::Zero(), 0.0, mb, radius, springs, sigma0 / 1.1, 1e15, element_shear, out), BondStatus::intact);
  EXPECT_EQ(bonded, 0b1110);
  EXPECT_NEAR(out.normal, -f0, 1e-9 * f0);
  EXPECT_NEAR((out.bending - Vec3(0, -0.5 * m, 0)).norm(), 0.0, 1e-12 * m);

  bonded = j.all_bonded();
  EXPECT_EQ(j.update(bonded, axis, n, 0.0, Vec3::Zero(), Vec3::Zero(), 0.0, mb, radius, springs, sigma0 / 0.9, 1e15, element_shear, out), BondStatus::intact);
  EXPECT_EQ(bonded, 0b1111);
  const ParallelBondLaw pb(BondParameters{});
  const BondSection s = pb.section(radius, radius);  // lambda-bar = 1: R-bar = radius
  EXPECT_EQ(pb.failure(s, 0.0, 0.0, 0.0, m * m, sigma0 / 0.9, 1e15), BondStatus::broken_tensile);
}

TEST(FlatJoint, BrokenElementsCarryCompressionAndFrictionNotTension) {
  // N = 4 with elements 2 and 3 broken (slit): in tension F only the two bonded quarters pull,
  // F / 2; in compression all four push, -F. A shear increment of 4 s with the joint's shear
  // F_s = 4 s: the bonded elements carry s each, the broken ones take s each into their own
  // history, capped at mu F / 4 (mu = 0.5, F = 1 N: 0.125 N against s = 1 N), and lose in slip
  // (1 - lambda) F_trial . (F_prev + F_new) / (2 k_s,e) each, k_s,e = k_s A / 4.
  const FlatJointLaw j = flat_joint(4, 0.5);
  const Vec3 n(0, 0, 1), axis(1, 0, 0);
  FlatJointLoads out;
  std::uint8_t bonded = 0b0011;
  Vec3 history[4] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  j.update(bonded, axis, n, 1.0, Vec3::Zero(), Vec3::Zero(), 0.0, Vec3::Zero(), 1e-3, springs, 1e15, 1e15, history, out);
  EXPECT_NEAR(out.normal, 0.5, 1e-15);
  EXPECT_FALSE(out.compressed);
  j.update(bonded, axis, n, -1.0, Vec3(4.0, 0, 0), Vec3(4.0, 0, 0), 0.0, Vec3::Zero(), 1e-3, springs, 1e15, 1e15,
           history, out);
  EXPECT_NEAR(out.normal, -1.0, 1e-15);
  EXPECT_TRUE(out.compressed);
  EXPECT_NEAR(out.shear.x(), 2 * 1.0 + 2 * 0.125, 1e-12);
  EXPECT_NEAR(history[2].x(), 0.125, 1e-15);
  const double ks_e = springs.ks_area / 4, lambda = 0.125;
  EXPECT_NEAR(out.slip, 2 * (1 - lambda) * 1.0 * (0.0 + 0.125) / (2 * ks_e), 1e-18);
  EXPECT_EQ(bonded, 0b0011);
  // the last elements break in tension: the joint is broken, and open
  EXPECT_EQ(j.update(bonded, axis, n, 1e6, Vec3::Zero(), Vec3::Zero(), 0.0, Vec3::Zero(), 1e-3, springs, 1.0, 1e15,
                     history, out),
            BondStatus::broken_tensile);
  EXPECT_EQ(bonded, 0);
  EXPECT_FALSE(out.compressed);
  // the two bonded elements' tension energy (F / 4)^2 / (2 k_n,e) each went with them
  EXPECT_NEAR(out.released, 2 * 0.5 * (1e6 / 4) * (1e6 / 4) / (springs.kn_area / 4), 1e-6);
}

TEST(FlatJoint, IntactJointsMoveExactlyLikeParallelBonds) {
  // A second method: an oblique elastic impact of a bonded lattice ball with unbreakable
  // bonds, parallel bonds against flat joints of 6 elements. While every element is bonded the
  // two are the same model, so the trajectories agree to rounding (1e-12 of the ball's size).
  Material m = elastic_linear(2e9, 1500.0);
  m.bond.installation_gap = 1e-4;
  auto run = [&](int elements) {
    m.bond.flat_joint_elements = elements;
    Particles p = cubic_ball(0.5e-3, 3.2e-3, m.density);
    place_above_floor(p, Vec3(1.0, 0.3, -5.0));
    Bonds b = install_bonds(p, m.bond, 3);
    SimulationOptions o;
    o.impact_speed = 5.0;
    Simulation sim(std::move(p), std::move(b), floor_wall(), m, o);
    sim.run(3000);
    return sim.particles();
  };
  const Particles pb = run(0), fj = run(6);
  double worst = 0.0, rotation = 0.0;
  for (std::size_t i = 0; i < pb.size(); ++i) {
    worst = std::max(worst, (pb.position[i] - fj.position[i]).norm());
    rotation = std::max(rotation, pb.angular_velocity[i].norm());
  }
  EXPECT_GT(rotation, 1.0);  // the bonds were bent and twisted
  EXPECT_LT(worst, 1e-12 * 3.2e-3);
}

TEST(FlatJoint, PulledPairBreaksAtTheTensileStrength) {
  // Pure tension stresses every element alike: all break in the same step, at F_n = sigma_c A,
  // like a parallel bond (two heavy spheres pulled apart at 0.02 m/s, as above).
  Material m = elastic_linear(1e9, 1e12);
  m.bond.tensile_strength = 2e6;
  m.bond.cohesion = 1e15;
  m.bond.flat_joint_elements = 4;
  const double r = 1e-3, area = M_PI * r * r, kn_area = 1e9 / (2 * r) * area, u = 0.02;
  Particles p;
  p.add({0, 0, 0}, r, m.density, {-0.5 * u, 0, 0});
  p.add({2 * r, 0, 0}, r, m.density, {0.5 * u, 0, 0});
  Bonds b = install_bonds(p, m.bond, 1);
  SimulationOptions o;
  o.time_step = m.bond.tensile_strength * area / (kn_area * u) / 2000.0;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  sim.run(2100);
  ASSERT_EQ(sim.bonds().status[0], BondStatus::broken_tensile);
  EXPECT_NEAR(sim.bonds().normal_force[0] / (m.bond.tensile_strength * area), 1.0, 1e-3);
}

TEST(FlatJoint, BreakingImpactBalancesItsEnergy) {
  // The published coal's breaking impact (tests/test_energy_budget.cpp) with flat joints of 6
  // elements: elements break one by one, broken ones slip and keep pressing, joints open and
  // retire; the budget must close. Measured 3.6e-4 of the input energy at its largest (the
  // elements' released energy is taken at the failing step, not by the parallel bond's
  // geometric mean, an error of F du / 2 per element); the test allows 2e-3.
  Material m = published_coal();
  m.bond.flat_joint_elements = 6;
  Particles p = cubic_ball(0.5e-3, 3.2e-3, m.density);
  place_above_floor(p, Vec3(2.0, 0.0, -20.0));
  Bonds b = install_bonds(p, m.bond, 7);
  SimulationOptions o;
  o.track_energy = true;
  o.impact_speed = 20.0;
  Simulation sim(std::move(p), std::move(b), floor_wall(), m, o);
  const double input = sim.energy_budget().input();
  double max_error = 0.0;
  const auto steps = static_cast<int>(1.2e-4 / sim.time_step());
  for (int s = 0; s < steps; ++s) {
    sim.step();
    max_error = std::max(max_error, std::abs(sim.energy_budget().error(sim.energy())));
  }
  const EnergyBudget e = sim.energy_budget();
  std::printf("flat-joint impact: %zu of %zu bonds broken; friction %.3f, broken %.3f of input; max |error| / input %.3g\n",
              sim.bonds_broken(), sim.bonds().size(), e.friction / input, e.bond_broken / input, max_error / input);
  EXPECT_GT(sim.bonds_broken(), 0u);
  EXPECT_LT(max_error, 2e-3 * input);
}

TEST(FlatJoint, ABrokenJointStillPressedPushesBackUntilItOpens) {
  // Two spheres (R = 1 mm) bonded across a 50 um gap, approaching at 2u = 2 mm/s, their flat
  // joint broken in every element from the start: they never touch (the joint's compression,
  // 2u / omega ~ 4 nm, is far below the gap), yet the broken joint's compressed elements push
  // them back, k = E A / L, omega = sqrt(2 k / m), and after half a period they part at 2u (no
  // damping), the joint then open and retired. The bond counts as broken from the first step.
  Material m = elastic_linear(1e9, 2500.0);
  m.bond.flat_joint_elements = 4;
  m.bond.installation_gap = 1e-4;
  const double r = 1e-3, gap = 5e-5, u = 1e-3;
  Particles p;
  p.add({0, 0, 0}, r, m.density, {u, 0, 0});
  p.add({2 * r + gap, 0, 0}, r, m.density, {-u, 0, 0});
  Bonds b = install_bonds(p, m.bond, 1);
  ASSERT_EQ(b.size(), 1u);
  b.flat_joint.axis = {Vec3(0, 1, 0)};
  b.flat_joint.bonded = {0};  // every element broken
  b.acting = {1};
  const double k = 1e9 * M_PI * r * r / (2 * r), mass = p.mass[0];
  const double half_period = M_PI / std::sqrt(2 * k / mass);
  SimulationOptions o;
  o.time_step = half_period / 500.0;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  sim.run(1);
  EXPECT_NE(sim.bonds().status[0], BondStatus::intact);
  EXPECT_TRUE(sim.bonds().acts(0));
  sim.run(600);
  const auto& q = sim.particles();
  EXPECT_NEAR(q.velocity[1].x() - q.velocity[0].x(), 2 * u, 0.01 * 2 * u);
  EXPECT_FALSE(sim.bonds().acts(0));
  EXPECT_EQ(sim.bonds_broken(), 1u);
}

TEST(FlatJoint, BadElementCountsAndSlitFractionsAreInputErrors) {
  Material m = elastic_linear();
  m.bond.flat_joint_elements = 2;
  EXPECT_THROW(validate(m), InputError);
  m.bond.flat_joint_elements = 9;
  EXPECT_THROW(validate(m), InputError);
  m.bond.flat_joint_elements = 4;
  m.bond.flat_joint_slit_fraction = 1.0;
  EXPECT_THROW(validate(m), InputError);
  m.bond.flat_joint_slit_fraction = 0.5;
  EXPECT_NO_THROW(validate(m));
}
