// Conservation, objectivity and determinism of the integrator and the bond law.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {

// A 4x4x4 bonded block vibrating freely in space: bonds span a gap of 0.1 % of 2R, so no
// contact ever forms and only the (elastic) bonds act.
Simulation vibrating_block(std::uint64_t seed, double speed = 0.01) {
  Material m = elastic_linear(1e9, 1000.0);
  m.bond.installation_gap = 1e-5;
  Particles p = cubic_block(4, 4, 4, 1e-3, 1e-3, m.density);
  shake(p, speed, seed);
  Bonds b = install_bonds(p, m.bond, seed);
  EXPECT_EQ(b.size(), 3u * 4 * 4 * 3);
  SimulationOptions o;
  o.safety = 0.2;
  return Simulation(std::move(p), std::move(b), {}, m, o);
}

}  // namespace

TEST(Conservation, UndampedBondedBlockConservesEnergyAndMomentum) {
  // Velocity Verlet is symplectic: energy oscillates by O((omega dt)^2) about a constant. The
  // secular drift of window means over 1e5 steps must stay below 1e-4 of the energy.
  Simulation sim = vibrating_block(11);
  const Vec3 p0 = sim.linear_momentum();
  const Vec3 l0 = sim.angular_momentum();
  const double e0 = sim.energy().total();
  ASSERT_GT(e0, 0.0);
  const int window = 1000, windows = 100;
  std::vector<double> means;
  for (int w = 0; w < windows; ++w) {
    double sum = 0.0;
    for (int s = 0; s < window; ++s) {
      sim.step();
      sum += sim.energy().total();
    }
    means.push_back(sum / window);
  }
  EXPECT_EQ(sim.step_count(), 100000u);
  EXPECT_EQ(sim.bonds_broken(), 0u);
  const double drift = std::abs(means.back() - means.front()) / e0;
  EXPECT_LT(drift, 1e-4);
  // strain energy was exchanged with kinetic energy: the test exercised the bonds
  EXPECT_GT(sim.energy().bond_strain, 0.01 * e0);
  // momentum: every bond force and moment acts equally and oppositely -> round-off only.
  const double p_scale = 64 * 4.19e-6 * 0.01;  // sum of |m v|, about
  EXPECT_LT((sim.linear_momentum() - p0).norm(), 1e-12 * p_scale);
  const double l_scale = p_scale * 8e-3;
  EXPECT_LT((sim.angular_momentum() - l0).norm(), 1e-12 * l_scale);
}

TEST(Objectivity, RotatedAndTranslatedCopyCarriesTheSameBondForces) {
  // The same vibrating block, once as built and once turned by an arbitrary rotation Q and
  // moving at a uniform extra velocity: after 20,000 steps every bond carries the same
  // normal force, shear force, twist and bending moment magnitudes (to 1e-6 of the largest).
  Simulation a = vibrating_block(5);
  Material m = a.material();
  Particles p = a.particles();
  const Eigen::Matrix3d q = Eigen::AngleAxisd(1.1, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 offset(0.3, -0.2, 0.1), drift_velocity(2.0, -1.0, 0.5);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.position[i] = q * p.position[i] + offset;
    p.velocity[i] = q * p.velocity[i] + drift_velocity;
    p.angular_velocity[i] = q * p.angular_velocity[i];
  }
  Bonds bb = install_bonds(p, m.bond, 5);
  SimulationOptions o;
  o.time_step = a.time_step();
  Simulation b(std::move(p), std::move(bb), {}, m, o);
  a.run(20000);
  b.run(20000);
  ASSERT_EQ(a.bonds().size(), b.bonds().size());
  double scale_f = 0.0, scale_m = 0.0;
  for (std::size_t k = 0; k < a.bonds().size(); ++k) {
    scale_f = std::max({scale_f, std::abs(a.bonds().normal_force[k]), a.bonds().shear_force[k].norm()});
    scale_m = std::max({scale_m, std::abs(a.bonds().twist_moment[k]), a.bonds().bending_moment[k].norm()});
  }
  ASSERT_GT(scale_f, 0.0);
  ASSERT_GT(scale_m, 0.0);
  for (std::size_t k = 0; k < a.bonds().size(); ++k) {
    EXPECT_NEAR(a.bonds().normal_force[k], b.bonds().normal_force[k], 1e-6 * scale_f);
    EXPECT_NEAR(a.bonds().shear_force[k].norm(), b.bonds().shear_force[k].norm(), 1e-6 * scale_f);
    EXPECT_NEAR(std::abs(a.bonds().twist_moment[k]), std::abs(b.bonds().twist_moment[k]), 1e-6 * scale_m);
    EXPECT_NEAR(a.bonds().bending_moment[k].norm(), b.bonds().bending_moment[k].norm(), 1e-6 * scale_m);
    // vectors turn with the body
    EXPECT_LT((q * a.bonds().shear_force[k] - b.bonds().shear_force[k]).norm(), 1e-6 * scale_f);
  }
}

TEST(Objectivity, RigidSpinOfABondedPairAcrossAGapCreatesNoShearOrMoment) {
  // A bonded pair with a gap of 5 % of R, spun as a rigid body about an axis across the bond
  // through its centre, turned by a full radian. A spin cannot load the shear, twist or bending
  // springs; it only stretches the bond to supply the centripetal force m w^2 d/2, which
  // oscillates between 0 and twice that (it starts unloaded).
  Material m = elastic_linear(1e9, 1000.0);
  m.bond.installation_gap = 0.1e-3;
  const double radius = 1e-3, gap = 0.05e-3, d = 2 * radius + gap, omega = 50.0;
  Particles p;
  const Vec3 axis = Vec3(0, 1, 1).normalized();
  p.add({-d / 2, 0, 0}, radius, m.density, omega * axis.cross(Vec3(-d / 2, 0, 0)), omega * axis);
  p.add({d / 2, 0, 0}, radius, m.density, omega * axis.cross(Vec3(d / 2, 0, 0)), omega * axis);
  const double mass = p.mass[0];
  Bonds b = install_bonds(p, m.bond, 1);
  ASSERT_EQ(b.size(), 1u);
  SimulationOptions o;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  const auto steps = static_cast<int>(1.0 / omega / sim.time_step());
  double max_fn = 0.0, max_fs = 0.0, max_m = 0.0;
  for (int s = 0; s < steps; ++s) {
    sim.step();
    max_fn = std::max(max_fn, std::abs(sim.bonds().normal_force[0]));
    max_fs = std::max(max_fs, sim.bonds().shear_force[0].norm());
    max_m = std::max({max_m, std::abs(sim.bonds().twist_moment[0]), sim.bonds().bending_moment[0].norm()});
  }
  const double centripetal = mass * omega * omega * d / 2;
  EXPECT_LT(max_fn, 2.05 * centripetal);
  EXPECT_GT(max_fn, 1.5 * centripetal);
  // The stretch slows the orbit (angular momentum) while the spins stay put, which loads the
  // shear spring a little, for real: ~1e-4 of the centripetal force. Arms that ignored the gap
  // would add a spurious slip of w * gap, a shear force of k_s A * gap ~ 20 N = 1e6 times the
  // centripetal force. 1 % separates the two by four orders of magnitude.
  EXPECT_LT(max_fs, 1e-2 * centripetal);
  EXPECT_LT(max_m, 1e-2 * centripetal * radius);
}

namespace {

// A bonded pair along x launched as a rigid body turning at `tumble` about z (across the bond)
// and `spin` about x (along it), for `turns` tumbles at `safety` x the critical step; returns
// the largest relative drift of the mechanical energy (kinetic + bond strain, no damping) and the
// largest shear force. The bond starts stretched by the tumble's centripetal force,
// k-bar_n A delta = m w^2 (d + delta) / 2, so that a pure tumble is a steady rotation (an unloaded
// start breathes, and the breathing slows and speeds the orbit while the spins stay put: real shear).
struct TumbleResult {
  double energy_drift = 0.0;
  double max_shear = 0.0, centripetal = 0.0;
};

TumbleResult tumbling_pair(double tumble, double spin, int turns, double safety) {
  Material m = elastic_linear(1e9, 1000.0);
  m.bond.installation_gap = 0.1e-3;
  const double radius = 1e-3, gap = 0.05e-3, d = 2 * radius + gap;
  const Vec3 omega(spin, 0, tumble);
  Particles p;
  for (double side : {-0.5, 0.5}) p.add(Vec3(side * d, 0, 0), radius, m.density, Vec3::Zero(), omega);
  Bonds b = install_bonds(p, m.bond, 1);
  EXPECT_EQ(b.size(), 1u);
  const double kn_area = m.bond.effective_modulus / (2 * radius) * std::acos(-1.0) * radius * radius;
  const double mass = p.mass[0], w2 = tumble * tumble;
  const double delta = mass * w2 * d / 2 / (kn_area - mass * w2 / 2);
  for (std::size_t i = 0; i < 2; ++i) {
    p.position[i] *= (d + delta) / d;
    p.velocity[i] = omega.cross(p.position[i]);
  }
  SimulationOptions o;
  o.safety = safety;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  TumbleResult out;
  out.centripetal = mass * w2 * (d + delta) / 2;
  const double e0 = sim.energy().total();
  const auto steps = static_cast<long>(turns * 2 * std::acos(-1.0) / tumble / sim.time_step());
  for (long s = 0; s < steps; ++s) {
    sim.step();
    out.energy_drift = std::max(out.energy_drift, std::abs(sim.energy().total() / e0 - 1.0));
    out.max_shear = std::max(out.max_shear, sim.bonds().shear_force[0].norm());
  }
  return out;
}

}  // namespace

TEST(Objectivity, ASpinningTumblingBondedPairKeepsItsEnergy) {
  // Tumbling about an axis across the bond and spinning about the bond itself at 2e4 rad/s each,
  // for 20 tumbles, at 0.05 x the critical step (w dt = 8.4e-4 rad). The free pair precesses (its
  // inertia about the bond is not the one across), so the bond carries real shear; nothing does
  // work on it, so the kinetic + strain energy stays what it was. Measured: 3.9e-4 with the
  // increments about the mid-step normal (contact_plane.hpp);
  // 1.8e-2 with the end-of-step normal (the v_b - v_a = w x d_mid of the turn read as shear).
  // What remains grows as dt^3 (8e-3 at twice the step): the tolerance 2e-3 is 5 x the measured
  // drift and a ninth of the old one.
  const TumbleResult r = tumbling_pair(2e4, 2e4, 20, 0.05);
  EXPECT_LT(r.energy_drift, 2e-3);
}

TEST(Objectivity, ARigidlyTumblingBondedPairCarriesNoShear) {
  // Tumbling alone at 2e4 rad/s (about a principal axis of the pair: a steady rigid rotation,
  // the bond stretched for the centripetal force) the shear spring must stay unloaded for 20
  // tumbles at the default step (w dt = 3.4e-3 rad a step). Measured ~1e-6 N (round-off
  // accumulating) against a centripetal force of 1.7 N, with the end-of-step normal as with the
  // mid-step one; a shear velocity of first order in w dt would load it by k_s A |d| (w dt)^2
  // (0.02 N) a step. 1e-4 of the centripetal force.
  const TumbleResult r = tumbling_pair(2e4, 0.0, 20, 0.2);
  EXPECT_LT(r.max_shear, 1e-4 * r.centripetal);
}

#ifdef _OPENMP
TEST(Determinism, OneAndTwoThreadsGiveBitIdenticalResults) {
  // An FCC ball of ~4,200 particles (above the parallel threshold) breaking on the wall: the
  // whole state after the impact, and the energy budget, must be the same bit for bit on 1
  // and 2 threads. Its particles in a shuffled order, as a packing leaves them: the half lists
  // then hold most pairs at low indices and the kernels cut the threads' shares by pairs, far
  // from the middle (thread_share in simulation.cpp).
  auto run = [](int threads) {
    omp_set_num_threads(threads);
    Material m = elastic_linear(2.5e9, 1400.0);
    m.bond.tensile_strength = 5e6;
    m.bond.cohesion = 5e6;
    m.bond.friction_angle = 0.0;
    m.bond.installation_gap = 0.05 * 0.5e-3;
    m.damping.viscous_ratio = 0.3;  // every path of the energy budget, the dashpot slots included
    const Particles ordered = fcc_ball(0.5e-3, 8.6e-3, m.density);
    std::vector<std::size_t> order(ordered.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::mt19937_64 shuffle(7);
    std::shuffle(order.begin(), order.end(), shuffle);
    Particles p;
    for (std::size_t i : order) p.add(ordered.position[i], ordered.radius[i], m.density);
    place_above_floor(p, Vec3(0.3, 0, -10.0));
    Bonds b = install_bonds(p, m.bond, 3);
    SimulationOptions o;
    o.time_step = 1e-7;
    o.track_energy = true;
    Simulation sim(std::move(p), std::move(b), floor_wall(), m, o);
    sim.run(1500);
    return sim;
  };
  const int saved = omp_get_max_threads();
  const Simulation one = run(1);
  const Simulation two = run(2);
  omp_set_num_threads(saved);
  ASSERT_GT(one.particles().size(), 2048u);
  EXPECT_GT(one.bonds_broken(), 0u) << "the impact should break bonds";
  EXPECT_EQ(one.bonds_broken(), two.bonds_broken());
  const auto n = one.particles().size();
  EXPECT_EQ(0, std::memcmp(one.particles().position.data(), two.particles().position.data(), n * sizeof(Vec3)));
  EXPECT_EQ(0, std::memcmp(one.particles().velocity.data(), two.particles().velocity.data(), n * sizeof(Vec3)));
  EXPECT_EQ(0, std::memcmp(one.particles().angular_velocity.data(), two.particles().angular_velocity.data(),
                           n * sizeof(Vec3)));
  EXPECT_EQ(one.wall_force(0), two.wall_force(0));
  // the energy budget too: per-particle accumulators summed in index order
  const EnergyBudget b1 = one.energy_budget(), b2 = two.energy_budget();
  EXPECT_GT(b1.damping + b1.friction + b1.bond_broken, 0.0);
  EXPECT_EQ(b1.damping, b2.damping);
  EXPECT_EQ(b1.friction, b2.friction);
  EXPECT_EQ(b1.bond_broken, b2.bond_broken);
  EXPECT_EQ(b1.wall_work, b2.wall_work);
}
#endif
