// The parallel bond against hand-worked and beam-theory values.
#include <gtest/gtest.h>

#include <cmath>

#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {

// Two touching particles of radius R on the x axis, bonded, moving apart along x at +-v/2.
Simulation bonded_pair(const Material& m, double radius, const Vec3& vb_minus_va, double dt,
                       const Vec3& wb_minus_wa = Vec3::Zero()) {
  Particles p;
  p.add({0, 0, 0}, radius, m.density, -0.5 * vb_minus_va, -0.5 * wb_minus_wa);
  p.add({2 * radius, 0, 0}, radius, m.density, 0.5 * vb_minus_va, 0.5 * wb_minus_wa);
  Bonds b = install_bonds(p, m.bond, 1);
  EXPECT_EQ(b.size(), 1u);
  SimulationOptions o;
  o.time_step = dt;
  return Simulation(std::move(p), std::move(b), {}, m, o);
}

struct PairValues {
  double mass, reduced_mass, area, kn_area, period;
};

PairValues pair_values(const Material& m, double radius) {
  PairValues v{};
  v.mass = 4.0 / 3.0 * M_PI * m.density * radius * radius * radius;
  v.reduced_mass = 0.5 * v.mass;
  const double rbar = m.bond.radius_multiplier * radius;
  v.area = M_PI * rbar * rbar;
  v.kn_area = m.bond.effective_modulus / (2.0 * radius) * v.area;
  v.period = 2.0 * M_PI * std::sqrt(v.reduced_mass / v.kn_area);
  return v;
}

}  // namespace

TEST(ParallelBond, AxialStiffnessIsModulusTimesAreaOverLength) {
  // Pulled apart at relative speed v, the pair oscillates with mu x'' = -k x, k = E-bar A / L:
  // peak tension v sqrt(mu k). Hand-worked, 0.5 % (discrete sampling of the peak at T/4000).
  Material m = elastic_linear(1e9, 2000.0);
  const double radius = 1e-3, v = 0.1;
  const PairValues pv = pair_values(m, radius);
  Simulation sim = bonded_pair(m, radius, {v, 0, 0}, pv.period / 4000.0);
  double peak = 0.0;
  for (int s = 0; s < 2000; ++s) {  // half a period
    sim.step();
    peak = std::max(peak, sim.bonds().normal_force[0]);
  }
  const double expected = v * std::sqrt(pv.reduced_mass * pv.kn_area);
  EXPECT_NEAR(peak, expected, 0.005 * expected);
}

TEST(ParallelBond, BreaksInTensionAtStrengthTimesArea) {
  // The pair pulled at relative speed v reaches F_n = v sqrt(mu k); it breaks iff that reaches
  // sigma_c A, so the critical speed is sigma_c A / sqrt(mu k). 1 % either side must split it.
  Material m = elastic_linear(1e9, 2000.0);
  m.bond.tensile_strength = 2e6;
  m.bond.cohesion = 1e12;
  const double radius = 1e-3;
  const PairValues pv = pair_values(m, radius);
  const double v_crit = m.bond.tensile_strength * pv.area / std::sqrt(pv.reduced_mass * pv.kn_area);
  for (double factor : {0.99, 1.01}) {
    Simulation sim = bonded_pair(m, radius, {factor * v_crit, 0, 0}, pv.period / 4000.0);
    sim.run(2500);
    const auto status = sim.bonds().status[0];
    if (factor < 1.0) {
      EXPECT_EQ(status, BondStatus::intact) << "below the critical speed";
    } else {
      EXPECT_EQ(status, BondStatus::broken_tensile) << "above the critical speed";
      // it broke near the quarter period, when the stretch peaks: t = (T/4) asin(1/1.01)
      const double t_break = pv.period / (2.0 * M_PI) * std::asin(1.0 / 1.01);
      EXPECT_NEAR(sim.bonds().break_time[0], t_break, 0.02 * pv.period);
      EXPECT_EQ(sim.bonds_broken(), 1u);
      EXPECT_DOUBLE_EQ(sim.damage_ratio(), 1.0);
    }
  }
}

TEST(ParallelBond, BreaksInShearWhenSheared) {
  // Sliding the pair sideways loads the shear spring; with a tensile strength far above any
  // bending stress the failure must be recorded as shear.
  Material m = elastic_linear(1e9, 2000.0);
  m.bond.tensile_strength = 1e12;
  m.bond.cohesion = 1e6;
  m.bond.friction_angle = 30.0;
  const double radius = 1e-3;
  const PairValues pv = pair_values(m, radius);
  Simulation sim = bonded_pair(m, radius, {0, 10.0, 0}, pv.period / 4000.0);
  sim.run(20000);
  EXPECT_EQ(sim.bonds().status[0], BondStatus::broken_shear);
  EXPECT_GT(sim.bonds().break_time[0], 0.0);
}

TEST(ParallelBond, CompressionStrengthensTheShearResistance) {
  // Mohr–Coulomb: tau_c = c - sigma_n tan(phi) (tension positive). Evaluate the criterion of the
  // law directly against the hand-computed limit.
  BondParameters bp;
  bp.friction_angle = 30.0;
  ParallelBondLaw law(bp);
  const BondSection s = law.section(1e-3, 1e-3);
  const double c = 1e6, sigma_n = -2e6;  // 2 MPa compression
  const double tau_c = c - sigma_n * std::tan(M_PI / 6.0);
  const double fn = sigma_n * s.area;
  auto sq = [](double x) { return x * x; };
  EXPECT_EQ(law.failure(s, fn, sq(0.999 * tau_c * s.area), 0, 0, 1e12, c), BondStatus::intact);
  EXPECT_EQ(law.failure(s, fn, sq(1.001 * tau_c * s.area), 0, 0, 1e12, c), BondStatus::broken_shear);
  // in tension of c / tan(phi) or more, no shear strength is left: with the tension cut-off (the
  // default) the bond fails there in tension, without it in shear
  EXPECT_EQ(law.failure(s, 1.001 * c / std::tan(M_PI / 6.0) * s.area, 1e-18, 0, 0, 1e12, c), BondStatus::broken_tensile);
  BondParameters no_cutoff = bp;
  no_cutoff.tension_cutoff = false;
  EXPECT_EQ(ParallelBondLaw(no_cutoff).failure(s, 1.001 * c / std::tan(M_PI / 6.0) * s.area, 1e-18, 0, 0, 1e12, c),
            BondStatus::broken_shear);
  // twist adds beta-bar |M_t| R / J to the shear stress: 0.4 MPa of twist leaves 0.6 MPa for shear
  const double m_t = 0.4e6 * s.polar / s.radius;
  EXPECT_EQ(law.failure(s, 0, sq(0.599e6 * s.area), -m_t, 0, 1e12, 1e6), BondStatus::intact);
  EXPECT_EQ(law.failure(s, 0, sq(0.601e6 * s.area), -m_t, 0, 1e12, 1e6), BondStatus::broken_shear);
  // bending adds beta-bar |M_b| R / I to the tensile stress
  const double m_b = 0.5 * 1e6 * s.inertia / s.radius;  // 0.5 MPa from bending
  EXPECT_EQ(law.failure(s, 0.501e6 * s.area, 0, 0, sq(m_b), 1e6, 1e12), BondStatus::broken_tensile);
  EXPECT_EQ(law.failure(s, 0.499e6 * s.area, 0, 0, sq(m_b), 1e6, 1e12), BondStatus::intact);
  // the section itself, by hand: A = pi R^2, I = pi R^4 / 4, J = 2 I, k_n = E / (2R)
  EXPECT_DOUBLE_EQ(s.area, M_PI * 1e-6);
  EXPECT_DOUBLE_EQ(s.inertia, M_PI * 1e-12 / 4.0);
  EXPECT_NEAR(s.kn_area, bp.effective_modulus / 2e-3 * M_PI * 1e-6, 1e-12 * s.kn_area);
  EXPECT_NEAR(s.ks_polar, bp.effective_modulus / 2e-3 / bp.stiffness_ratio * M_PI * 1e-12 / 2.0, 1e-12 * s.ks_polar);
}

namespace {

struct Cantilever {
  double tip_deflection;
  double tip_axial;
};

// A straight chain of n+1 touching spheres along x; particle 0 is clamped (mass and inertia
// made enormous), a small force pulls the tip; local damping brings it to rest.
Cantilever cantilever(int links, double radius, const Vec3& tip_force) {
  Material m = elastic_linear(1e9, 1000.0);
  m.damping.local = 0.7;
  Particles p;
  for (int k = 0; k <= links; ++k) p.add({2.0 * radius * k, 0, 0}, radius, m.density);
  p.mass[0] *= 1e20;
  p.inertia[0] *= 1e20;
  Bonds b = install_bonds(p, m.bond, 1);
  EXPECT_EQ(b.size(), static_cast<std::size_t>(links));
  SimulationOptions o;
  o.safety = 0.2;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  sim.add_load(static_cast<Index>(links), tip_force);
  const Vec3 x0(2.0 * radius * links, 0, 0);
  double last = 0.0;
  for (int block = 0; block < 200; ++block) {
    sim.run(2000);
    const double now = (sim.particles().position[links] - x0).norm();
    if (block > 10 && std::abs(now - last) < 1e-7 * std::abs(now)) break;
    last = now;
  }
  const Vec3 d = sim.particles().position[links] - x0;
  return {std::abs(d.z()), d.x()};
}

}  // namespace

TEST(ParallelBond, CantileverTipDeflectionFollowsEulerBernoulli) {
  // delta = F L^3 / (3 E-bar I), L = clamp centre to tip centre, I = pi R-bar^4 / 4. The chain of
  // 20 links is a beam with its bending springs at the joints: the discrete sum is
  // F L^3/(3EI) (1 - 1/(4 n^2)) plus shear compliance 3 kappa / (16 n^2) of it, both < 0.1 % here;
  // 3 % as the issue asks.
  const int links = 20;
  const double radius = 1e-3, force = 1e-4;
  const double length = 2.0 * radius * links;
  const double inertia = M_PI * std::pow(radius, 4) / 4.0;
  const double expected = force * std::pow(length, 3) / (3.0 * 1e9 * inertia);
  const Cantilever c = cantilever(links, radius, {0, 0, -force});
  EXPECT_NEAR(c.tip_deflection, expected, 0.03 * expected);
}

TEST(ParallelBond, ChainStretchFollowsHookesLaw) {
  // Axial: F L / (E-bar A), each of the n bonds stretching F / (k-bar_n A). 1 %.
  const int links = 20;
  const double radius = 1e-3, force = 1e-2;
  const double length = 2.0 * radius * links;
  const double expected = force * length / (1e9 * M_PI * radius * radius);
  const Cantilever c = cantilever(links, radius, {force, 0, 0});
  EXPECT_NEAR(c.tip_axial, expected, 0.01 * expected);
}
