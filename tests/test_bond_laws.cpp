// Conformance tests of the bond-law catalogue (bond_laws.hpp): every law in BondLaw passes them
// without a line here naming it, but for the parameters it needs (conformance_material).
//   - a bonded specimen at rest stays at rest (no load without deformation);
//   - objectivity: the same motion seen in a turned frame gives the turned forces;
//   - energy: an elastic bonded pair's budget closes;
//   - breakage bookkeeping: a pair pulled apart breaks once, in tension, at a time, counts in
//     the damage ratio, stops acting, and the budget still closes with the released energy;
//   - the key of `[material.bond] model` selects the law.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "agglo/bond_laws.hpp"
#include "agglo/lattice.hpp"
#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {

// An elastic material that selects `Law`, with the parameters the law needs.
template <class Law>
Material conformance_material() {
  Material m = elastic_linear(1e9, 2500.0);
  m.bond.model = Law::model;
  if constexpr (Law::model == BondModel::flat_joint) m.bond.flat_joint_elements = 6;
  return m;
}

// Two spheres of radius r bonded across a surface gap of 0.5 um (below the installation gap of
// 1 um; wider than the motions of the tests, so no contact acts in parallel with the bond), b
// moving relative to a with `velocity` and the two spinning with `spin_a`, `spin_b`, all turned
// by `turn`.
struct Pair {
  Particles particles;
  Bonds bonds;
};
Pair bonded_pair(const Material& m, double r, const Vec3& velocity, const Vec3& spin_a, const Vec3& spin_b,
                 const Eigen::Matrix3d& turn = Eigen::Matrix3d::Identity()) {
  Pair out;
  out.particles.add(turn * Vec3(0, 0, 0), r, m.density, turn * (-0.5 * velocity), turn * spin_a);
  out.particles.add(turn * Vec3(2 * r + 5e-7, 0, 0), r, m.density, turn * (0.5 * velocity), turn * spin_b);
  out.bonds = install_bonds(out.particles, m.bond, 1);
  return out;
}

double max_force(const Particles& p) {
  double f = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) f = std::max(f, p.force[i].norm());
  return f;
}

}  // namespace

template <class Law>
class BondLawConformance : public ::testing::Test {};
TYPED_TEST_SUITE(BondLawConformance, AlternativesOf<BondLaw>::type);

TYPED_TEST(BondLawConformance, TheKeySelectsTheLaw) {
  using Law = TypeParam;
  const Material m = conformance_material<Law>();
  EXPECT_NO_THROW(validate(m));
  EXPECT_TRUE(std::holds_alternative<Law>(make_bond_law(m)));
  EXPECT_EQ(to_string(Law::model), Law::key);
  EXPECT_EQ(bond_model_from_key(Law::key), Law::model);
  bool listed = false;
  for (const LawEntry& e : bond_law_entries()) listed = listed || e.key == Law::key;
  EXPECT_TRUE(listed);
}

TYPED_TEST(BondLawConformance, ABondedBallAtRestStaysAtRest) {
  // A cubic lattice ball (R = 0.5 mm spheres, touching): every bond at its rest length, so no
  // law may load it. Exactly: the springs start at zero and no increment is non-zero.
  const Material m = conformance_material<TypeParam>();
  Particles p = cubic_ball(0.5e-3, 2.2e-3, m.density);
  Bonds b = install_bonds(p, m.bond, 3);
  ASSERT_GT(b.size(), 50u);
  const std::vector<Vec3> start = p.position;
  Simulation sim(std::move(p), std::move(b), {}, m, SimulationOptions{});
  sim.run(200);
  for (std::size_t i = 0; i < sim.particles().size(); ++i) {
    EXPECT_EQ(sim.particles().velocity[i].norm(), 0.0) << "particle " << i;
    EXPECT_EQ((sim.particles().position[i] - start[i]).norm(), 0.0) << "particle " << i;
  }
  EXPECT_EQ(sim.bonds_broken(), 0u);
}

TYPED_TEST(BondLawConformance, ATurnedFrameGivesTurnedForces) {
  // The same stretch, shear, bending and twist seen from a frame turned by 40 degrees about
  // (1, 2, 3): after 300 steps every force and torque is the turned one. Tolerance 1e-9 of the
  // largest force: the two runs differ by rounding only (the motion is elastic and smooth).
  const Material m = conformance_material<TypeParam>();
  const double r = 1e-3;
  const Vec3 v(0.02, 0.015, -0.01), wa(3.0, -2.0, 5.0), wb(-4.0, 1.0, 2.0);
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(40.0 * M_PI / 180.0, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  Pair a = bonded_pair(m, r, v, wa, wb), b = bonded_pair(m, r, v, wa, wb, turn);
  ASSERT_EQ(a.bonds.size(), 1u);
  SimulationOptions o;
  o.time_step = 2e-8;
  Simulation sa(std::move(a.particles), std::move(a.bonds), {}, m, o);
  Simulation sb(std::move(b.particles), std::move(b.bonds), {}, m, o);
  sa.run(300);
  sb.run(300);
  const double scale = max_force(sa.particles());
  ASSERT_GT(scale, 1e-3);  // the bond is loaded
  double torque_scale = 0.0;
  for (const Vec3& t : sa.particles().torque) torque_scale = std::max(torque_scale, t.norm());
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_LT((sb.particles().force[i] - turn * sa.particles().force[i]).norm(), 1e-9 * scale) << "particle " << i;
    EXPECT_LT((sb.particles().torque[i] - turn * sa.particles().torque[i]).norm(), 1e-9 * torque_scale) << "particle " << i;
  }
  EXPECT_NEAR(sb.bonds().normal_force[0], sa.bonds().normal_force[0], 1e-9 * scale);
}

TYPED_TEST(BondLawConformance, AnElasticPairKeepsItsEnergy) {
  // Stretch, shear and spin oscillating in the bond for 20 periods, no damping. The budget closes
  // but for the leapfrog's shadow term, (dt^2 / 8) sum |F|^2 / m: bounded (no drift from one half
  // of the run to the other), below 1e-2 of the input at 0.2 of the critical step ((omega dt)^2 / 8
  // for the pair's mode, sqrt(2) omega, is 1 %), and second order: halving the step divides it
  // by 4 (the test takes 3 to 5).
  const Material m = conformance_material<TypeParam>();
  const auto run = [&](double safety, double* drift) {
    Pair pair = bonded_pair(m, 1e-3, Vec3(0.05, 0.03, 0.0), Vec3(0, 0, 10.0), Vec3(5.0, 0, -10.0));
    SimulationOptions o;
    o.track_energy = true;
    o.safety = safety;
    Simulation sim(std::move(pair.particles), std::move(pair.bonds), {}, m, o);
    const double input = sim.energy_budget().input();
    const int steps = static_cast<int>(2e-4 / sim.time_step());
    double first = 0.0, second = 0.0, max_strain = 0.0;
    for (int s = 0; s < steps; ++s) {
      sim.step();
      const double e = std::abs(sim.energy_budget().error(sim.energy()));
      (s < steps / 2 ? first : second) = std::max(s < steps / 2 ? first : second, e);
      max_strain = std::max(max_strain, sim.energy().bond_strain);
    }
    EXPECT_GT(max_strain, 0.3 * input);  // the bond took part
    EXPECT_EQ(sim.bonds_broken(), 0u);
    if (drift) *drift = second / first;
    return std::max(first, second) / input;
  };
  double drift = 0.0;
  const double coarse = run(0.2, &drift), fine = run(0.1, nullptr);
  std::printf("max |error| / input: %.3g at 0.2 critical, %.3g at 0.1 (ratio %.2f); second half / first %.2f\n", coarse,
              fine, coarse / fine, drift);
  EXPECT_LT(coarse, 1e-2);
  EXPECT_GT(coarse / fine, 3.0);
  EXPECT_LT(coarse / fine, 5.0);
  EXPECT_LT(drift, 1.5);
}

TYPED_TEST(BondLawConformance, APairPulledApartBreaksOnceInTension) {
  // Spheres of R = 1 mm parting at 0.2 m/s against bonds of 0.1 MPa (F = 0.31 N at a stretch of
  // 0.2 um, ~100 steps of 10 ns): the bond breaks in tension, is counted once (damage ratio 1),
  // stops acting once the faces have parted, and the particles fly apart unloaded with the
  // kinetic energy the bond did not take. The budget closes within 1e-2 of the input with the
  // released strain energy counted (the breaking step's energy is taken by the law's rule, an
  // error of F du / 2, du / u ~ 1 % of the bond's energy).
  Material m = conformance_material<TypeParam>();
  m.bond.tensile_strength = 1e5;
  m.bond.cohesion = 1e5;
  Pair pair = bonded_pair(m, 1e-3, Vec3(0.2, 0, 0), Vec3::Zero(), Vec3::Zero());
  SimulationOptions o;
  o.track_energy = true;
  o.time_step = 1e-8;
  Simulation sim(std::move(pair.particles), std::move(pair.bonds), {}, m, o);
  const double input = sim.energy_budget().input();
  double max_error = 0.0;
  for (int s = 0; s < 3000; ++s) {
    sim.step();
    max_error = std::max(max_error, std::abs(sim.energy_budget().error(sim.energy())));
  }
  const Bonds& b = sim.bonds();
  EXPECT_EQ(b.status[0], BondStatus::broken_tensile);
  EXPECT_GT(b.break_time[0], 0.0);
  EXPECT_LT(b.break_time[0], 2e-6);  // 0.2 um at 0.2 m/s is 1 us
  EXPECT_EQ(sim.bonds_broken(), 1u);
  EXPECT_DOUBLE_EQ(sim.damage_ratio(), 1.0);
  EXPECT_FALSE(b.acts(0));
  EXPECT_EQ(max_force(sim.particles()), 0.0);
  const EnergyBudget e = sim.energy_budget();
  EXPECT_GT(e.bond_broken, 0.05 * input);  // the bond took a share of the motion
  EXPECT_LT(max_error, 1e-2 * input);
  EXPECT_NEAR(sim.kinetic_energy(), input - e.bond_broken, 1e-2 * input);
}

TYPED_TEST(BondLawConformance, TheTensionCutOffBreaksABondWhereItsMohrCoulombLineEnds) {
  // Issue 17: with a steep friction angle the Mohr-Coulomb line tau_c = c - sigma tan phi
  // reaches zero at c / tan phi, far below sigma_c, so sigma_c is inert and the failure is
  // logged as shear. Hand-worked: sigma_c = 100 kPa, c = 50 kPa, phi = 60 degrees, so
  // c / tan phi = 28.87 kPa. A pair pulled apart at 0.2 m/s (its kinetic energy three times what
  // the bond stores at sigma_c), with a lateral 1 % so a small shear acts, breaks at 28.87 kPa
  // either way: without the cut-off in shear (the line's end leaves no shear strength), with it
  // in tension. The stress at failure is the bond's recorded normal force over its area (the
  // flat joint's elements all carry the same normal stress), within 2 % (a step's stretch is
  // under 1 % of the failure's; the shear adds no bending).
  for (const bool cutoff : {false, true}) {
    Material m = conformance_material<TypeParam>();
    m.bond.tensile_strength = 1e5;
    m.bond.cohesion = 5e4;
    m.bond.friction_angle = 60.0;
    m.bond.tension_cutoff = cutoff;
    const double r = 1e-3;
    Pair pair = bonded_pair(m, r, Vec3(0.2, 0.002, 0), Vec3::Zero(), Vec3::Zero());
    SimulationOptions o;
    o.time_step = 2e-9;
    Simulation sim(std::move(pair.particles), std::move(pair.bonds), {}, m, o);
    for (int s = 0; s < 20000 && sim.bonds_broken() == 0; ++s) sim.step();
    const Bonds& b = sim.bonds();
    ASSERT_EQ(sim.bonds_broken(), 1u) << "cut-off " << cutoff;
    EXPECT_EQ(b.status[0], cutoff ? BondStatus::broken_tensile : BondStatus::broken_shear) << "cut-off " << cutoff;
    const double area = M_PI * r * r;  // radius_multiplier 1, equal spheres
    const double expected = 5e4 / std::tan(M_PI / 3.0);
    EXPECT_NEAR(b.normal_force[0] / area, expected, 0.02 * expected) << "cut-off " << cutoff;
    // element-level damage: the six elements of the flat joint all broke, in the bond's mode
    const FlatJointDamage d = flat_joint_damage(b.flat_joint);
    if constexpr (TypeParam::model == BondModel::flat_joint) {
      EXPECT_EQ(d.initial, 6u);
      EXPECT_EQ(cutoff ? d.broken_tensile : d.broken_shear, 6u) << "cut-off " << cutoff;
      EXPECT_EQ(cutoff ? d.broken_shear : d.broken_tensile, 0u) << "cut-off " << cutoff;
      EXPECT_DOUBLE_EQ(d.ratio(), 1.0);
    } else {
      EXPECT_EQ(d.initial, 0u);
    }
  }
  Material m = conformance_material<TypeParam>();
  m.bond.tensile_strength = 1e5;
  m.bond.cohesion = 5e4;
  m.bond.friction_angle = 60.0;
  EXPECT_NEAR(m.bond.effective_tensile_strength(), 5e4 / std::tan(M_PI / 3.0), 1e-9);
}
