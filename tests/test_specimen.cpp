// Shapes, packing, carving and impact orientation.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include "agglo/agglomerate_file.hpp"
#include "agglo/bonds.hpp"
#include "agglo/material.hpp"
#include "agglo/packing.hpp"
#include "agglo/specimen.hpp"
#include "helpers.hpp"

using namespace agglo;

TEST(Shapes, SphericitiesMatchTheSixValuesToThreeDecimals) {
  // Wadell sphericity from the CGAL hull's volume and area; the reference values are
  // pi^{1/3} (6V)^{2/3} / A of the regular solids, as tabulated by Wadell and in PHYSICS.md.
  const std::vector<std::pair<std::string, double>> expected = {
      {"sphere", 1.000}, {"tetrahedron", 0.671}, {"cube", 0.806},
      {"octahedron", 0.846}, {"dodecahedron", 0.910}, {"icosahedron", 0.939}};
  for (const auto& [name, value] : expected) {
    const Shape s = make_shape(name, 0.01);
    EXPECT_NEAR(s.sphericity, value, 0.0005) << name;
    // equal volume: that of the 10 mm sphere
    EXPECT_NEAR(s.volume, M_PI / 6.0 * 1e-6, 1e-12 * 1e-6) << name;
  }
}

TEST(Shapes, PlatonicTopologyAndEuler) {
  const std::vector<std::tuple<std::string, std::size_t, std::size_t, std::size_t>> expected = {
      {"tetrahedron", 4, 6, 4}, {"cube", 6, 12, 8}, {"octahedron", 8, 12, 6},
      {"dodecahedron", 12, 30, 20}, {"icosahedron", 20, 30, 12}};
  for (const auto& [name, f, e, v] : expected) {
    const Shape s = make_shape(name, 0.01);
    EXPECT_EQ(s.faces.size(), f) << name;
    EXPECT_EQ(s.edges.size(), e) << name;
    EXPECT_EQ(s.vertices.size(), v) << name;
    EXPECT_TRUE(s.contains(Vec3::Zero()));
    // every vertex lies on the boundary: inside, but not after a push outward
    for (const auto& x : s.vertices) {
      EXPECT_TRUE(s.contains(0.999 * x)) << name;
      EXPECT_FALSE(s.contains(1.001 * x)) << name;
    }
  }
  // the cube of equal volume to a 10 mm sphere has side (pi/6)^{1/3} 10 mm
  const Shape cube = make_shape("cube", 0.01);
  EXPECT_NEAR(2.0 * cube.half_extent().x(), std::cbrt(M_PI / 6.0) * 0.01, 1e-12);
  EXPECT_THROW(make_shape("torus", 0.01), InputError);
}

TEST(Packing, ReachesTheTargetPorosityWithSmallOverlapsInSeconds) {
  PackingOptions o;
  o.seed = 7;
  const auto t0 = std::chrono::steady_clock::now();
  const PackingResult r = pack_box(Vec3::Constant(-6e-3), Vec3::Constant(6e-3), o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(r.particles.size(), 1500u);
  // the target, 0.36-0.40, away from the walls; their looser layers raise the whole box
  EXPECT_GT(r.interior_porosity, 0.36);
  EXPECT_LT(r.interior_porosity, 0.40);
  EXPECT_GT(r.porosity, r.interior_porosity);
  // small locked-in overlaps: the relaxation shrank radii until the mean was below 0.2 %
  EXPECT_LT(r.mean_overlap, 2e-3);
  EXPECT_GT(r.radius_factor, 0.97);
  EXPECT_LT(seconds, 60.0) << "packing ~2,000 particles must take seconds";
  for (std::size_t i = 0; i < r.particles.size(); ++i) {
    EXPECT_GE(r.particles.radius[i], o.radius_min * r.radius_factor * (1 - 1e-12));
    EXPECT_LE(r.particles.radius[i], o.radius_max * r.radius_factor * (1 + 1e-12));
  }
}

namespace {
SpecimenOptions small_options(std::uint64_t seed = 3) {
  SpecimenOptions o;
  o.seed = seed;
  return o;
}

// Each shape is packed once per test run (12 mm, ~1,000 particles) and shared by the tests.
const Specimen& shared_specimen(const std::string& name) {
  static std::map<std::string, Specimen> cache;
  auto it = cache.find(name);
  if (it == cache.end()) it = cache.emplace(name, build_specimen(make_shape(name, 12e-3), small_options())).first;
  return it->second;
}
}  // namespace

class CarvedShape : public ::testing::TestWithParam<std::string> {};

TEST_P(CarvedShape, VolumeFractionAndCentroidMatchTheShape) {
  const Specimen& s = shared_specimen(GetParam());
  const Shape& shape = s.shape;
  ASSERT_GT(s.particles.size(), 500u);
  double volume = 0.0;
  Vec3 centroid = Vec3::Zero();
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    const double v = 4.0 / 3.0 * M_PI * std::pow(s.particles.radius[i], 3);
    volume += v;
    centroid += v * s.particles.position[i];
  }
  centroid /= volume;
  // the reported porosity is the one of the carved particles
  EXPECT_NEAR(volume / shape.volume, 1.0 - s.report.porosity, 1e-12);
  // and it is close to the packing's: carving by centres cuts as much as it adds (5 %)
  EXPECT_NEAR(volume / shape.volume, 1.0 - s.report.packing_porosity, 0.05 * (1.0 - s.report.packing_porosity));
  EXPECT_LT(centroid.norm(), 0.5e-3) << "centroid within one particle radius";
}

INSTANTIATE_TEST_SUITE_P(AllShapes, CarvedShape,
                         ::testing::Values("sphere", "tetrahedron", "cube", "octahedron", "dodecahedron",
                                           "icosahedron"));

TEST(Specimen, SameSeedSameAgglomerateBitForBitOtherSeedOther) {
  const Shape shape = make_shape("cube", 8e-3);
  const Specimen a = build_specimen(shape, small_options(5));
  const Specimen b = build_specimen(shape, small_options(5));
  const Specimen c = build_specimen(shape, small_options(6));
  ASSERT_EQ(a.particles.size(), b.particles.size());
  EXPECT_EQ(0, std::memcmp(a.particles.position.data(), b.particles.position.data(), a.particles.size() * sizeof(Vec3)));
  EXPECT_EQ(a.particles.radius, b.particles.radius);
  EXPECT_TRUE(a.particles.size() != c.particles.size() || a.particles.radius != c.particles.radius);
}

TEST(Specimen, FloatersAreRemoved) {
  const SpecimenOptions o = small_options();
  ASSERT_EQ(o.min_neighbours, 3);
  const Specimen& s = shared_specimen("octahedron");
  const auto counts = neighbour_counts(s.particles, o.installation_gap);
  for (int c : counts) EXPECT_GE(c, 3);
  EXPECT_EQ(s.report.carved, s.report.particles + s.report.floaters_removed);
}

TEST(Specimen, LockedInOverlapShrinksTheRadiiUniformlyAndKeepsTheBondNetwork) {
  // The same packing without and with specimen.locked_in_overlap = 2e-5: the centres are the
  // same bit for bit, every radius is scaled by one factor (to 1e-12), the mean overlap of the
  // pairs that touched, recounted here by brute force over all pairs, is the target (within the
  // bisection's 1e-9), and the bonds (pairs within the 1e-4 m installation gap, 0.2 R) are the
  // same pairs but those whose gap was within the shrink (~0.2 % of a radius, ~2e-6 m on a gap)
  // of the installation gap: under 1 % of them.
  const Shape shape = make_shape("cube", 8e-3);
  const Specimen a = build_specimen(shape, small_options(5));
  SpecimenOptions o = small_options(5);
  o.locked_in_overlap = 2e-5;
  const Specimen b = build_specimen(shape, o);
  ASSERT_EQ(a.particles.size(), b.particles.size());
  EXPECT_EQ(0, std::memcmp(a.particles.position.data(), b.particles.position.data(), a.particles.size() * sizeof(Vec3)));
  const double f = b.report.locked_in_radius_factor;
  EXPECT_LT(f, 1.0);
  EXPECT_GT(f, 0.99);
  auto pair_overlaps = [](const Particles& p, double factor_of_a) {
    double sum = 0.0;
    int touching = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = i + 1; j < p.size(); ++j) {
        const double d = (p.position[j] - p.position[i]).norm();
        if (d >= p.radius[i] + p.radius[j]) continue;  // pairs that touch in the unshrunk packing
        ++touching;
        const double r = factor_of_a * std::min(p.radius[i], p.radius[j]);
        sum += std::max(0.0, factor_of_a * (p.radius[i] + p.radius[j]) - d) / r;
      }
    return std::make_pair(sum / touching, touching);
  };
  const auto [mean_before, touching] = pair_overlaps(a.particles, 1.0);
  ASSERT_GT(touching, 100);
  EXPECT_GT(mean_before, 1e-4);  // the packing's own, about 1e-3
  EXPECT_NEAR(a.report.mean_overlap, mean_before, 1e-12);
  EXPECT_NEAR(pair_overlaps(a.particles, f).first, 2e-5, 1e-9);
  EXPECT_NEAR(b.report.mean_overlap, 2e-5, 1e-9);
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    EXPECT_NEAR(b.particles.radius[i] / a.particles.radius[i], f, 1e-12);
    EXPECT_NEAR(b.particles.mass[i] / a.particles.mass[i], f * f * f, 1e-12);
  }
  BondParameters bp;
  const Bonds ba = install_bonds(a.particles, bp, 5), bb = install_bonds(b.particles, bp, 5);
  EXPECT_LE(bb.size(), ba.size());
  EXPECT_GE(static_cast<double>(bb.size()), 0.99 * static_cast<double>(ba.size()));
  std::set<std::pair<Index, Index>> before;
  for (std::size_t k = 0; k < ba.size(); ++k) before.emplace(ba.a[k], ba.b[k]);
  for (std::size_t k = 0; k < bb.size(); ++k) EXPECT_TRUE(before.count({bb.a[k], bb.b[k]})) << bb.a[k] << "-" << bb.b[k];
}

namespace {
// Particles whose lowest point is within `depth` of the oriented shape's lowest point. The
// datum is the polyhedron's own lowest point, not the lowest particle's: carving by centres
// leaves a surface rough by a radius, and one protruding particle would move the datum.
std::size_t near_lowest(const Particles& p, const Shape& shape, const Eigen::Matrix3d& rotation, double depth) {
  double lowest = 1e9;
  for (const auto& v : shape.vertices) lowest = std::min(lowest, (rotation * v).z());
  std::size_t count = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.position[i].z() - p.radius[i] < lowest + depth) ++count;
  return count;
}
}  // namespace

TEST(Orientation, FaceLandsFlatEdgeOnALineVertexOnAPoint) {
  // Counting the particles within one diameter (1 mm) of the lowest point: a face puts a whole
  // layer there, an edge a row, a vertex a few. The contrast between face and edge shrinks as
  // the dihedral angle opens (70.5 deg for the tetrahedron, 138.2 deg for the icosahedron, whose
  // edge-first landing is nearly flat): at least 1.3 times for all five; an edge at least 1.5
  // times a vertex (the dodecahedron's vertex, three faces at 116.6 deg, is the bluntest).
  for (const std::string name : {"tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron"}) {
    const Specimen& s = shared_specimen(name);
    const Shape& shape = s.shape;
    std::size_t count[3];
    int k = 0;
    for (const std::string mode : {"face", "edge", "vertex"}) {
      Particles p = s.particles;
      const Eigen::Matrix3d rotation = impact_orientation(shape, mode);
      rotate_particles(p, rotation);
      count[k++] = near_lowest(p, shape, rotation, 1e-3);
    }
    EXPECT_GT(static_cast<double>(count[0]), 1.3 * static_cast<double>(count[1]))
        << name << ": face " << count[0] << ", edge " << count[1];
    EXPECT_GT(static_cast<double>(count[1]), 1.5 * static_cast<double>(count[2]))
        << name << ": edge " << count[1] << ", vertex " << count[2];
  }
}

TEST(Orientation, TheFeatureEndsUpPointingAtTheWall) {
  const Shape cube = make_shape("cube", 10e-3);
  const Vec3 down = -Vec3::UnitZ();
  EXPECT_NEAR((impact_orientation(cube, "face") * cube.faces[0].normal - down).norm(), 0.0, 1e-12);
  const auto& e = cube.edges[0];
  const Vec3 mid = 0.5 * (cube.vertices[e[0]] + cube.vertices[e[1]]);
  EXPECT_NEAR((impact_orientation(cube, "edge") * mid.normalized() - down).norm(), 0.0, 1e-12);
  EXPECT_NEAR((impact_orientation(cube, "vertex") * cube.vertices[0].normalized() - down).norm(), 0.0, 1e-12);
  const Shape sphere = make_shape("sphere", 10e-3);
  EXPECT_NO_THROW(impact_orientation(sphere, "face"));
  EXPECT_THROW(impact_orientation(sphere, "edge"), InputError);
  EXPECT_THROW(impact_orientation(sphere, "vertex"), InputError);
  // random rotations are rotations and depend on the seed
  const Eigen::Matrix3d r1 = random_rotation(1), r2 = random_rotation(2);
  EXPECT_NEAR((r1 * r1.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(r1.determinant(), 1.0, 1e-12);
  EXPECT_GT((r1 - r2).norm(), 1e-3);
}

TEST(Specimen, SavedAgglomeratesReloadExactlyInCsvAndHdf5) {
  const Specimen& s = shared_specimen("icosahedron");
  for (const std::string ext : {".csv", ".h5"}) {
    const auto path = (std::filesystem::temp_directory_path() / ("agglo_specimen" + ext)).string();
    save_agglomerate(path, s.particles, "icosahedron test");
    const Particles q = load_agglomerate(path, 1540.0);
    ASSERT_EQ(q.size(), s.particles.size()) << ext;
    EXPECT_EQ(0, std::memcmp(q.position.data(), s.particles.position.data(), q.size() * sizeof(Vec3))) << ext;
    EXPECT_EQ(q.radius, s.particles.radius) << ext;
    if (ext == ".h5") {
      EXPECT_EQ(agglomerate_description(path), "icosahedron test");
    }
  }
}
