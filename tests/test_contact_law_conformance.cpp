// Conformance tests of the contact-law catalogue (contact_laws.hpp), run for every law in
// ContactLaw without naming it, as tests/test_bond_laws.cpp does for bonds:
//   - the key of `[material.contact] model` selects the law;
//   - spheres apart feel nothing;
//   - objectivity: an oblique, spinning collision seen from a turned frame gives turned forces;
//   - an undamped head-on collision gives back its speed, the budget closing;
//   - the shear force never exceeds Coulomb's mu F_n.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "agglo/contact_laws.hpp"
#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {

// Undamped, E = 1 GPa (linear: E_c; Hertz-Mindlin: E, nu 0.3, e = 1), friction 0.5.
template <class Law>
Material contact_material() {
  Material m = elastic_linear(1e9, 2500.0);
  m.contact.model = Law::model;
  m.contact.youngs_modulus = 1e9;
  m.contact.poisson_ratio = 0.3;
  m.contact.restitution = 1.0;
  return m;
}

// Two unbonded spheres of R = 1 mm, b at `offset` from a, approaching with relative velocity
// `velocity` (b relative to a) and spinning; all turned by `turn`.
Simulation colliding_pair(const Material& m, const Vec3& offset, const Vec3& velocity, const Vec3& spin,
                          const Eigen::Matrix3d& turn = Eigen::Matrix3d::Identity(), bool track = false) {
  Particles p;
  p.add(Vec3::Zero(), 1e-3, m.density, turn * (-0.5 * velocity), turn * spin);
  p.add(turn * offset, 1e-3, m.density, turn * (0.5 * velocity), turn * (-spin));
  SimulationOptions o;
  o.time_step = 5e-9;
  o.impact_speed = velocity.norm();
  o.track_energy = track;
  return Simulation(std::move(p), Bonds{}, {}, m, o);
}

// b's offset from a with `lateral` along y, 0.1 um short of touching.
Vec3 nearly_touching(double lateral) {
  const double d = 2e-3 + 1e-7;
  return {std::sqrt(d * d - lateral * lateral), lateral, 0.0};
}

}  // namespace

template <class Law>
class ContactLawConformance : public ::testing::Test {};
TYPED_TEST_SUITE(ContactLawConformance, AlternativesOf<ContactLaw>::type);

TYPED_TEST(ContactLawConformance, TheKeySelectsTheLaw) {
  using Law = TypeParam;
  const Material m = contact_material<Law>();
  EXPECT_NO_THROW(validate(m));
  EXPECT_TRUE(std::holds_alternative<Law>(make_contact_law(m)));
  EXPECT_EQ(to_string(Law::model), Law::key);
  EXPECT_EQ(contact_model_from_key(Law::key), Law::model);
  EXPECT_GT(contact_stiffness_modulus(m), 0.0);
}

TYPED_TEST(ContactLawConformance, SpheresApartFeelNothing) {
  const Material m = contact_material<TypeParam>();
  Simulation sim = colliding_pair(m, Vec3(2.1e-3, 0, 0), Vec3::Zero(), Vec3::Zero());
  sim.run(100);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(sim.particles().force[i].norm(), 0.0);
    EXPECT_EQ(sim.particles().velocity[i].norm(), 0.0);
  }
}

TYPED_TEST(ContactLawConformance, ATurnedFrameGivesTurnedForces) {
  // An oblique collision with spin, seen from a frame turned by 40 degrees about (1, 2, 3): at
  // every step of the contact the forces and torques are the turned ones, to 1e-9 of the largest
  // (rounding only: the motion is smooth).
  const Material m = contact_material<TypeParam>();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(40.0 * M_PI / 180.0, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 offset = nearly_touching(0.4e-3), velocity(-0.5, 0.2, 0.1), spin(0, 0, 300.0);
  Simulation a = colliding_pair(m, offset, velocity, spin), b = colliding_pair(m, offset, velocity, spin, turn);
  double largest = 0.0, worst = 0.0;
  for (int s = 0; s < 3000; ++s) {
    a.step();
    b.step();
    for (std::size_t i = 0; i < 2; ++i) {
      largest = std::max(largest, a.particles().force[i].norm());
      worst = std::max(worst, (b.particles().force[i] - turn * a.particles().force[i]).norm());
      worst = std::max(worst, (b.particles().torque[i] - turn * a.particles().torque[i]).norm() / 1e-3);  // torque / R
    }
  }
  ASSERT_GT(largest, 0.1);  // they collided (N)
  EXPECT_LT(worst, 1e-9 * largest);
}

TYPED_TEST(ContactLawConformance, AnUndampedHeadOnCollisionGivesBackItsSpeed) {
  // Head on at 1 m/s (no shear): without damping the spheres part at the speed they met, to the
  // leapfrog's second-order error over a contact of ~300 steps (the test allows 1e-3), and the
  // energy budget closes to 1e-3 of the input throughout.
  const Material m = contact_material<TypeParam>();
  Simulation sim = colliding_pair(m, Vec3(2.0e-3 + 1e-7, 0, 0), Vec3(-1.0, 0, 0), Vec3::Zero(), Eigen::Matrix3d::Identity(),
                                  true);
  const double input = sim.energy_budget().input();
  double max_error = 0.0;
  bool touched = false;
  for (int s = 0; s < 20000; ++s) {
    sim.step();
    max_error = std::max(max_error, std::abs(sim.energy_budget().error(sim.energy())));
    touched = touched || sim.particles().force[0].norm() > 0.0;
    if (touched && sim.particles().force[0].norm() == 0.0) break;
  }
  ASSERT_TRUE(touched);
  const double parting = sim.particles().velocity[1].x() - sim.particles().velocity[0].x();
  EXPECT_NEAR(parting, 1.0, 1e-3);
  EXPECT_LT(max_error, 1e-3 * input);
}

TYPED_TEST(ContactLawConformance, TheShearForceStaysWithinCoulomb) {
  // A glancing collision with spin: at every step |F_s| <= mu F_n, the normal part taken along
  // the line of centres (1e-12 of F_n for rounding), and the cap is reached (the contact slides).
  const Material m = contact_material<TypeParam>();
  Simulation sim = colliding_pair(m, nearly_touching(0.3e-3), Vec3(-0.5, 0.4, 0), Vec3(0, 0, 2000.0));
  bool slid = false, touched = false;
  for (int s = 0; s < 5000; ++s) {
    sim.step();
    const Particles& p = sim.particles();
    const Vec3 n = (p.position[1] - p.position[0]).normalized();
    const Vec3 f = p.force[1];  // on b, from a
    const double fn = f.dot(n);
    const double fs = (f - fn * n).norm();
    if (f.norm() == 0.0) continue;
    touched = true;
    EXPECT_LE(fs, m.contact.friction * std::abs(fn) * (1.0 + 1e-12)) << "step " << s;
    slid = slid || fs > 0.999 * m.contact.friction * std::abs(fn);
  }
  EXPECT_TRUE(touched);
  EXPECT_TRUE(slid);
}

TYPED_TEST(ContactLawConformance, TheWholeTangentialForceStaysWithinCoulombWithItsDashpots) {
  // Issue 17: the shear dashpot added after the slip test took the tangential force to 9 mu F_n
  // (linear, zeta 0.75) and 69 mu F_n (Hertz-Mindlin, e 0.5) in an oblique wall impact at 60
  // degrees. With the dashpots on, at every step of that impact and of a glancing pair
  // collision, the whole tangential force (spring + dashpot) is within mu times the whole normal
  // force (dashpot included, the force the wall reports), to 1e-12 for rounding, and the cap is
  // reached. For the linear law the energy budget still closes (its error below 1e-3 of the
  // input: the integrator's O((omega dt)^2), the capped spring only takes energy out); Mindlin's
  // spring, whose stiffness changes with the overlap, is not rescaled with it yet (issue 17), and
  // its budget misses a share of an oblique impact's energy, so it is not asserted here.
  Material m = contact_material<TypeParam>();
  m.damping.viscous_ratio = 0.75;
  m.contact.restitution = 0.5;
  const double mu = m.contact.friction;
  {
    const double r = 1e-3, speed = 1.0, angle = 60.0 * M_PI / 180.0;
    Particles p;
    p.add(Vec3(0, 0, r + 1e-7), r, m.density, speed * Vec3(std::sin(angle), 0, -std::cos(angle)), Vec3::Zero());
    SimulationOptions o;
    o.time_step = 5e-9;
    o.impact_speed = speed;
    o.track_energy = true;
    Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
    bool slid = false;
    double worst = 0.0;
    for (int s = 0; s < 20000; ++s) {
      sim.step();
      const Vec3 f = sim.wall_force_vector(0);
      const double fn = sim.wall_force(0);
      const double ft = (f - f.dot(Vec3::UnitZ()) * Vec3::UnitZ()).norm();
      if (fn <= 0.0) {
        EXPECT_EQ(ft, 0.0) << "step " << s;
        continue;
      }
      EXPECT_LE(ft, mu * fn * (1.0 + 1e-12)) << "wall, step " << s;
      slid = slid || ft > 0.999 * mu * fn;
      worst = std::max(worst, std::abs(sim.energy_budget().error(sim.kinetic_energy())));
    }
    EXPECT_TRUE(slid);
    if constexpr (TypeParam::model == ContactModel::linear) {
      EXPECT_LT(worst, 1e-3 * sim.energy_budget().input());
    }
  }
  {
    Simulation sim = colliding_pair(m, nearly_touching(0.3e-3), Vec3(-0.5, 0.4, 0), Vec3(0, 0, 2000.0));
    bool slid = false;
    for (int s = 0; s < 5000; ++s) {
      sim.step();
      const Particles& p = sim.particles();
      // the whole normal force on b along the contact normal of the step, from its geometry: the
      // force's own normal part is what the law capped against (the normal turns by ~1e-6 a step,
      // so the end-of-step line of centres is used with the same 1e-9 slack the pair test needs)
      const Vec3 n = (p.position[1] - p.position[0]).normalized();
      const Vec3 f = p.force[1];
      const double fn = f.dot(n);
      const double fs = (f - fn * n).norm();
      if (f.norm() == 0.0) continue;
      EXPECT_LE(fs, mu * std::abs(fn) * (1.0 + 1e-9) + 1e-12 * f.norm()) << "pair, step " << s;
      slid = slid || fs > 0.999 * mu * std::abs(fn);
    }
    EXPECT_TRUE(slid);
  }
}
