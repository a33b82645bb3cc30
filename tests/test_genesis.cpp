// Specimen genesis as Potyondy & Cundall 2004 (sec. 3.1): a jammed packing at a small isotropic
// stress, floaters grown into contact, dense specimens only; the relative installation gap; the
// agglomerate settled at rest before the launch.
#include <gtest/gtest.h>

#include <cmath>

#include "agglo/bonds.hpp"
#include "agglo/impact_case.hpp"
#include "agglo/packing.hpp"
#include "agglo/specimen.hpp"
#include "helpers.hpp"

using namespace agglo;
using agglo::test::published_coal;

namespace {
bool deeper_than(const Vec3& x, const Vec3& lo, const Vec3& hi, double depth) {
  return ((x - lo).array() >= depth).all() && ((hi - x).array() >= depth).all();
}
}  // namespace

TEST(Genesis, IsotropicStressJamsTheBoxAtTheStressItReports) {
  // A 10 mm box of R 0.4-0.6 mm (~3,000 spheres). The stress and the contacts are recounted here
  // by brute force over all pairs (a second implementation of the reported numbers, exact to
  // rounding: 1e-9). Physics: a frictionless packing at a stress of 4e-5 E_c is jammed, its
  // contact coordination near the isostatic 6 less its rattlers (at least 5 away from the walls,
  // where the relaxed packing of the same porosity keeps ~4); the stress within the servo's
  // factor of 4 of the target; the overlaps of the order of stress / E_c (mean below 1e-3 R).
  PackingOptions o;
  o.seed = 11;
  o.genesis = Genesis::isotropic_stress;
  o.isotropic_stress = 1e5;
  const Vec3 lo = Vec3::Constant(-5e-3), hi = Vec3::Constant(5e-3);
  const PackingResult r = pack_box(lo, hi, o);
  const Particles& p = r.particles;
  const double depth = 4.0 * o.radius_max;
  double stress_sum = 0.0;
  std::size_t interior = 0, contacts = 0, floaters = 0;
  std::vector<int> count(p.size(), 0);
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double d = (p.position[j] - p.position[i]).norm();
      const double overlap = p.radius[i] + p.radius[j] - d;
      if (overlap <= 0.0) continue;
      ++count[i];
      ++count[j];
      if (deeper_than(p.position[i], lo, hi, depth) && deeper_than(p.position[j], lo, hi, depth)) {
        const double rmin = std::min(p.radius[i], p.radius[j]);
        stress_sum += 2.0 * M_PI * rmin * rmin * o.modulus / (p.radius[i] + p.radius[j]) * overlap * d;
      }
    }
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!deeper_than(p.position[i], lo, hi, depth)) continue;
    ++interior;
    contacts += static_cast<std::size_t>(count[i]);
    if (count[i] < o.min_contacts) ++floaters;
  }
  const double inner = std::pow(10e-3 - 2.0 * depth, 3);
  // the brute-force sum visits each pair once with both ends inside: sum over ordered pairs / 2
  const double stress = stress_sum / 2.0 / (3.0 * inner);
  ASSERT_GT(interior, 100u);
  EXPECT_NEAR(r.isotropic_stress, stress, 1e-9 * stress);
  EXPECT_NEAR(r.contact_coordination, static_cast<double>(contacts) / static_cast<double>(interior), 1e-12);
  EXPECT_EQ(r.floaters_left, floaters);
  EXPECT_GT(r.isotropic_stress, 0.5 * o.isotropic_stress);
  EXPECT_LT(r.isotropic_stress, 4.0 * o.isotropic_stress);
  EXPECT_GE(r.contact_coordination, 5.0);
  EXPECT_LE(static_cast<double>(floaters), 0.06 * static_cast<double>(interior));
  EXPECT_GT(r.floaters_grown, 0u);
  EXPECT_LT(r.mean_overlap, 1e-3);
}

TEST(Genesis, TheRelaxedPackingIsRefusedAtASmallGapTheIsotropicStressOneIsDense) {
  // The case of issue 17 scaled to the test suite: a 12 mm sphere of R 0.4-0.6 mm with a 1 um
  // installation gap. The relaxed packing (porosity 0.38, not jammed) keeps too few bonds: it is
  // refused, naming the cause and the genesis that fixes it; P&C's genesis gives a dense specimen
  // (solid fraction >= 0.5, bonded coordination >= 5, ~1,000 particles kept of ~1,070 carved).
  // The reported coordinations are recounted by brute force.
  const Shape shape = make_shape("sphere", 12e-3);
  SpecimenOptions o;
  o.seed = 2;
  o.installation_gap = 1e-6;
  try {
    build_specimen(shape, o);
    ADD_FAILURE() << "the relaxed genesis at a 1 um gap must be refused";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("not dense"), std::string::npos) << m;
    EXPECT_NE(m.find("specimen.genesis = \"isotropic_stress\""), std::string::npos) << m;
  }
  o.genesis = Genesis::isotropic_stress;
  const Specimen s = build_specimen(shape, o);
  const SpecimenReport& r = s.report;
  EXPECT_EQ(r.genesis, "isotropic_stress");
  EXPECT_GE(r.solid_fraction, 0.5);
  EXPECT_GE(r.bonded_coordination, 5.0);
  EXPECT_GT(r.particles, 900u);
  EXPECT_LT(r.particles_lost, r.carved / 10);
  EXPECT_EQ(r.carved, r.particles + r.particles_lost);
  const Particles& p = s.particles;
  std::size_t touching = 0, within = 0;
  double volume = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    volume += 4.0 / 3.0 * M_PI * std::pow(p.radius[i], 3);
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double gap = (p.position[j] - p.position[i]).norm() - p.radius[i] - p.radius[j];
      touching += gap < 0.0 ? 2 : 0;
      within += gap < o.installation_gap ? 2 : 0;
    }
  }
  const double n = static_cast<double>(p.size());
  EXPECT_NEAR(r.contact_coordination, static_cast<double>(touching) / n, 1e-12);
  EXPECT_NEAR(r.bonded_coordination, static_cast<double>(within) / n, 1e-12);
  EXPECT_NEAR(r.solid_fraction, volume / shape.volume, 1e-12);
  // the bonds install_bonds makes are the pairs counted
  BondParameters bp;
  bp.installation_gap = o.installation_gap;
  EXPECT_EQ(2 * install_bonds(p, bp, 2).size(), within);
}

TEST(Genesis, TheRelativeInstallationGapScalesWithTheSmallerRadius) {
  // Hand-worked: gap threshold = 1e-5 m + 0.1 x min(R_a, R_b). Pair (0, 1): R = 1 mm and
  // 0.5 mm, surface gap 5e-5 m < 1e-5 + 5e-5 = 6e-5: bonded. Pair (2, 3): R = 0.1 mm both, gap
  // 3e-5 m > 1e-5 + 1e-5 = 2e-5: not bonded (the absolute gap alone would bond neither).
  Particles p;
  p.add({0, 0, 0}, 1e-3, 1000.0);
  p.add({1.5e-3 + 5e-5, 0, 0}, 0.5e-3, 1000.0);
  p.add({0, 10e-3, 0}, 0.1e-3, 1000.0);
  p.add({0.2e-3 + 3e-5, 10e-3, 0}, 0.1e-3, 1000.0);
  BondParameters bp;
  bp.installation_gap = 1e-5;
  bp.installation_gap_ratio = 0.1;
  const Bonds b = install_bonds(p, bp, 1);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b.a[0], 0u);
  EXPECT_EQ(b.b[0], 1u);
  const std::vector<int> counts = neighbour_counts(p, 1e-5, 0.1);
  EXPECT_EQ(counts, (std::vector<int>{1, 1, 0, 0}));
  bp.installation_gap_ratio = 0.2;  // 1e-5 + 2e-5 = 3e-5: the small pair's 3e-5 is still not below
  EXPECT_EQ(install_bonds(p, bp, 1).size(), 1u);
  bp.installation_gap_ratio = 0.25;
  EXPECT_EQ(install_bonds(p, bp, 1).size(), 2u);
}

TEST(Genesis, ASettledAgglomerateStaysAtRestTheUnsettledOneRings) {
  // An 8 mm cube of the relaxed genesis keeps its packing's overlaps (~2e-3 R): bonded as they
  // are, they push the particles apart at the start. Settled (local damping 0.7 until the
  // unbalanced force is below 1e-4 of the mean bond load), the same agglomerate run undamped for
  // 300 steps gains less than 1 % of the kinetic energy the unsettled one does: the second
  // method, a free run of each state, measures the transient the settling removed.
  const Shape shape = make_shape("cube", 8e-3);
  SpecimenOptions o;
  o.seed = 4;
  const Specimen s = build_specimen(shape, o);
  Material m = published_coal();
  m.damping = {};
  m.bond.tensile_strength = m.bond.cohesion = 1e12;  // nothing breaks: the transient alone
  Particles p = s.particles;
  Bonds b = install_bonds(p, m.bond, 4);
  SimulationOptions so;
  so.safety = 0.2;
  Particles settled_p = p;
  Bonds settled_b = b;
  const SettleReport r = settle_agglomerate(settled_p, settled_b, m, so, 1e-4, 50000);
  EXPECT_TRUE(r.settled);
  EXPECT_LT(r.force_ratio, 1e-4);
  EXPECT_EQ(r.bonds_broken, 0u);
  for (const auto& v : settled_p.velocity) EXPECT_EQ(v.norm(), 0.0);
  auto ringing = [&](Particles particles, Bonds bonds) {
    Simulation sim(std::move(particles), std::move(bonds), {}, m, so);
    double peak = 0.0;
    for (int k = 0; k < 300; ++k) {
      sim.step();
      peak = std::max(peak, sim.kinetic_energy());
    }
    return peak;
  };
  const double unsettled = ringing(p, b), after = ringing(settled_p, settled_b);
  EXPECT_GT(unsettled, 0.0);
  EXPECT_LT(after, 1e-2 * unsettled) << "unsettled " << unsettled << " J, settled " << after << " J";
}
