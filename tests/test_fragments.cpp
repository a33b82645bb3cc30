// Fragment detection on hand-built graphs, stable ids, mass conservation and shape measures.
#include <gtest/gtest.h>

#include <cmath>

#include "agglo/fragments.hpp"

using namespace agglo;

namespace {
// n particles on the x axis, 1 mm apart, radius 0.5 mm, mass 1/8 kg each (dyadic: sums exact)
Particles line_of(std::size_t n) {
  Particles p;
  for (std::size_t i = 0; i < n; ++i) p.add({1e-3 * static_cast<double>(i), 0, 0}, 0.5e-3, 1000.0);
  for (auto& m : p.mass) m = 0.125;
  return p;
}
Bonds bonds_of(const Particles& p, const std::vector<std::pair<Index, Index>>& pairs) {
  Bonds b;
  for (auto [i, j] : pairs) add_bond(b, p, i, j, 1e6, 1e6);
  finalize_bonds(b, p.size());
  return b;
}
void break_bond(Bonds& b, Index i, Index j) {
  for (std::size_t k = 0; k < b.size(); ++k)
    if ((b.a[k] == i && b.b[k] == j) || (b.a[k] == j && b.b[k] == i)) b.status[k] = BondStatus::broken_tensile;
}
std::size_t distinct(const std::vector<std::int64_t>& v) {
  std::vector<std::int64_t> s = v;
  std::sort(s.begin(), s.end());
  return static_cast<std::size_t>(std::unique(s.begin(), s.end()) - s.begin());
}
}  // namespace

TEST(Fragments, ChainRingAndLoneParticleGiveTheirComponents) {
  // 0-1-2-3 a chain, 4-5-6-4 a ring, 7 alone: three components
  Particles p = line_of(8);
  Bonds b = bonds_of(p, {{0, 1}, {1, 2}, {2, 3}, {4, 5}, {5, 6}, {6, 4}});
  const auto root = connected_components(8, b);
  EXPECT_EQ(root, (std::vector<Index>{0, 0, 0, 0, 4, 4, 4, 7}));
  // a ring survives one broken bond, a chain does not
  break_bond(b, 5, 6);
  break_bond(b, 1, 2);
  EXPECT_EQ(connected_components(8, b), (std::vector<Index>{0, 0, 2, 2, 4, 4, 4, 7}));
}

TEST(Fragments, TwoCliquesJoinedByOneBondSplitWhenItBreaks) {
  Particles p = line_of(8);
  std::vector<std::pair<Index, Index>> pairs;
  for (Index i = 0; i < 4; ++i)
    for (Index j = i + 1; j < 4; ++j) {
      pairs.emplace_back(i, j);
      pairs.emplace_back(i + 4, j + 4);
    }
  pairs.emplace_back(3, 4);
  Bonds b = bonds_of(p, pairs);
  FragmentLabeller labeller;
  const auto first = labeller.label(p, b);
  EXPECT_EQ(distinct(first), 1u);
  // a frame where nothing breaks keeps every id
  EXPECT_EQ(labeller.label(p, b), first);
  // make the second clique heavier, then cut the bridge: it keeps the old id
  for (Index i = 4; i < 8; ++i) p.mass[i] = 0.25;
  break_bond(b, 3, 4);
  const auto second = labeller.label(p, b);
  EXPECT_EQ(distinct(second), 2u);
  for (Index i = 4; i < 8; ++i) EXPECT_EQ(second[i], first[0]);
  for (Index i = 0; i < 4; ++i) EXPECT_NE(second[i], first[0]);
  // and the ids stay put afterwards
  EXPECT_EQ(labeller.label(p, b), second);
}

TEST(Fragments, ReportCountsMassesAndSizes) {
  Particles p = line_of(6);
  Bonds b = bonds_of(p, {{0, 1}, {1, 2}, {3, 4}});  // fragments {0,1,2}, {3,4}; debris {5}
  FragmentLabeller labeller;
  const FragmentReport r = fragment_report(p, labeller.label(p, b), 0.012);
  EXPECT_EQ(r.fragment_count, 2u);
  EXPECT_EQ(r.debris_count, 1u);
  ASSERT_EQ(r.fragments.size(), 3u);
  EXPECT_EQ(r.fragments[0].particles, 3u);  // largest first
  // dyadic masses: the sum is exact
  double sum = 0.0;
  for (const auto& f : r.fragments) sum += f.mass;
  EXPECT_EQ(sum, 0.75);
  EXPECT_EQ(r.total_mass, 0.75);
  EXPECT_DOUBLE_EQ(r.largest_fragment_mass_fraction, 0.5);
  // equal-volume diameter of three spheres of R: (3)^{1/3} 2R
  EXPECT_NEAR(r.fragments[0].equivalent_diameter, std::cbrt(3.0) * 1e-3, 1e-15);
  // centre of mass of the chain 0-1-2 at x = 1 mm
  EXPECT_NEAR(r.fragments[0].centroid.x(), 1e-3, 1e-18);
  // a straight chain: no hull volume, aspect ratios ~0 across
  EXPECT_EQ(r.fragments[0].hull_volume, 0.0);
  EXPECT_LT(r.fragments[0].aspect_short, 0.5);
  // mass passing: debris (2R = 1 mm) and the pair (2^{1/3} mm) are finer than 1.3 mm
  EXPECT_DOUBLE_EQ(mass_fraction_finer(r, 1.3e-3), 0.5);
  EXPECT_DOUBLE_EQ(r.d50, std::cbrt(2.0) * 1e-3);
  EXPECT_DOUBLE_EQ(r.d90, std::cbrt(3.0) * 1e-3);
  // t10 against a 12 mm original: only the 1 mm debris is finer than 1.2 mm
  EXPECT_DOUBLE_EQ(r.t10, 0.125 / 0.75);
}

TEST(Fragments, HullOfARegularTetrahedronOfCentres) {
  // four particles at alternate cube corners (edge a = 2 sqrt 2 mm): V = a^3 / (6 sqrt 2),
  // A = sqrt(3) a^2, sphericity 0.671
  Particles p;
  for (Vec3 x : {Vec3(1, 1, 1), Vec3(1, -1, -1), Vec3(-1, 1, -1), Vec3(-1, -1, 1)}) p.add(1e-3 * x, 0.1e-3, 1000.0);
  Bonds b = bonds_of(p, {{0, 1}, {1, 2}, {2, 3}});
  FragmentLabeller labeller;
  const FragmentReport r = fragment_report(p, labeller.label(p, b), 0.01);
  ASSERT_EQ(r.fragments.size(), 1u);
  const double a = 2.0 * std::sqrt(2.0) * 1e-3;
  EXPECT_NEAR(r.fragments[0].hull_volume, a * a * a / (6.0 * std::sqrt(2.0)), 1e-20);
  EXPECT_NEAR(r.fragments[0].hull_area, std::sqrt(3.0) * a * a, 1e-16);
  EXPECT_NEAR(r.fragments[0].hull_sphericity, 0.671, 0.0005);
  // a regular tetrahedron of equal masses is isotropic: aspect ratios 1
  EXPECT_NEAR(r.fragments[0].aspect_intermediate, 1.0, 1e-9);
  EXPECT_NEAR(r.fragments[0].aspect_short, 1.0, 1e-9);
}

// Repeated impacts relaunch the largest fragment with the bonds among its particles (issue 18):
// the bonds are remapped to the subset's indices with every field kept, by hand.
TEST(RepeatedImpacts, TheBondsAmongAFragmentKeepTheirStateUnderNewIndices) {
  const Particles p = line_of(4);
  Bonds b = bonds_of(p, {{0, 1}, {0, 2}, {1, 2}, {2, 3}});
  for (std::size_t k = 0; k < b.size(); ++k) {
    b.normal_force[k] = 10.0 * static_cast<double>(k + 1);
    b.shear_force[k] = Vec3(1.0, 2.0, 3.0) * static_cast<double>(k + 1);
    b.tensile_strength[k] = 1e6 + static_cast<double>(k);
  }
  break_bond(b, 1, 2);
  b.break_time[2] = 3e-5;
  // keep particles 1, 2, 3 as 0, 1, 2: bonds (1,2) -> (0,1), broken; (2,3) -> (1,2), intact
  const std::vector<Index> new_index = {Bonds::no_pair, 0, 1, 2};
  const Bonds s = bonds_among(b, new_index, 3);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.initial_count, 2u);
  EXPECT_EQ(s.a[0], 0u);
  EXPECT_EQ(s.b[0], 1u);
  EXPECT_EQ(s.a[1], 1u);
  EXPECT_EQ(s.b[1], 2u);
  EXPECT_EQ(s.status[0], BondStatus::broken_tensile);
  EXPECT_EQ(s.status[1], BondStatus::intact);
  EXPECT_EQ(s.break_time[0], 3e-5);
  EXPECT_EQ(s.normal_force[0], 30.0);  // the third bond of the original, (1, 2)
  EXPECT_EQ(s.normal_force[1], 40.0);
  EXPECT_EQ(s.shear_force[1], Vec3(4.0, 8.0, 12.0));
  EXPECT_EQ(s.tensile_strength[0], 1e6 + 2.0);
  EXPECT_EQ(s.rest_length[1], b.rest_length[3]);
  EXPECT_EQ(s.broken_count(), 1u);
  // the CSR tables of the subset: particle 0 owns bond 0 as a, particle 1 bond 1
  ASSERT_EQ(s.start.size(), 4u);
  EXPECT_EQ(s.start[1] - s.start[0], 1u);
  EXPECT_EQ(s.start[2] - s.start[1], 1u);
  EXPECT_EQ(s.start[3] - s.start[2], 0u);
  // and the fragments of the subset are those of its intact bonds: {0} debris, {1, 2}
  EXPECT_EQ(count_fragments(3, s), 1u);
}

TEST(RepeatedImpacts, RotatingTheBondsTurnsTheirVectorLoads) {
  const Particles p = line_of(2);
  Bonds b = bonds_of(p, {{0, 1}});
  b.shear_force[0] = Vec3(1.0, 0.0, 0.0);
  b.bending_moment[0] = Vec3(0.0, 2.0, 0.0);
  b.normal_force[0] = 5.0;
  const Eigen::Matrix3d quarter_turn_z = Eigen::AngleAxisd(pi / 2, Vec3::UnitZ()).toRotationMatrix();
  rotate_bonds(b, quarter_turn_z);
  EXPECT_NEAR((b.shear_force[0] - Vec3(0.0, 1.0, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((b.bending_moment[0] - Vec3(-2.0, 0.0, 0.0)).norm(), 0.0, 1e-15);
  EXPECT_EQ(b.normal_force[0], 5.0);  // a scalar along the bond's own axis
}
