// Laboratory tests (uniaxial, Brazilian), their analysis, the calibration and the new keys.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "agglo/calibration.hpp"
#include "agglo/case_config.hpp"
#include "agglo/impact_case.hpp"
#include "agglo/lab_test.hpp"
#include "agglo/shapes.hpp"

using namespace agglo;

namespace {

// A small cylinder (6 mm x 12 mm, R 0.4-0.6 mm: about 300 particles) of the default coal
// material, loaded at the default strain rate; `elastic` makes the bonds unbreakable.
CaseConfig small_uniaxial(bool elastic, std::int64_t seed = 1) {
  CaseConfig c;
  c.source = "small_uniaxial";
  c.specimen.shape = "cylinder";
  c.specimen.diameter = 6e-3;
  c.specimen.height = 12e-3;
  c.specimen.seed = seed;
  c.test.kind = TestKind::uniaxial;
  c.time.safety = 0.4;
  if (elastic) {
    c.material.bond.tensile_strength = 1e15;
    c.material.bond.cohesion = 1e15;
    c.test.max_strain = 5e-3;  // elastic: the modulus window is the whole record
  }
  return c;
}

// Each specimen packed once per process.
const Particles& small_specimen(std::int64_t seed) {
  static std::map<std::int64_t, Particles> cache;
  auto it = cache.find(seed);
  if (it == cache.end()) it = cache.emplace(seed, lab_specimen(small_uniaxial(false, seed)).particles).first;
  return it->second;
}

// The small specimen of seed 1 as a calibration's one-seed specimen set.
LabSpecimens small_specimens() {
  LabSpecimens s;
  s.config = small_uniaxial(false);
  s.seeds = {1};
  s.particles = {small_specimen(1)};
  return s;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace

TEST(LabShapes, CylinderAndDiscGeometry) {
  const Shape c = make_cylinder("cylinder", 0.01, 0.02, 2);
  EXPECT_NEAR(c.volume, M_PI * 0.005 * 0.005 * 0.02, 1e-15);
  // Wadell sphericity of a cylinder of height 2D: pi^(1/3) (6V)^(2/3) / A = 0.832 (hand computed:
  // V = 1.5708e-6 m^3, A = 7.854e-4 m^2)
  EXPECT_NEAR(c.sphericity, 0.8320, 5e-4);
  EXPECT_TRUE(c.contains(Vec3(0.0049, 0, 0.0099)));
  EXPECT_FALSE(c.contains(Vec3(0.0051, 0, 0)));
  EXPECT_FALSE(c.contains(Vec3(0, 0, 0.0101)));
  const Shape d = make_cylinder("disc", 0.01, 0.005, 1);  // axis y
  EXPECT_TRUE(d.contains(Vec3(0.0049, 0.0024, 0)));
  EXPECT_FALSE(d.contains(Vec3(0, 0.0026, 0)));
  EXPECT_EQ(d.half_extent(), Vec3(0.005, 0.0025, 0.005));
}

TEST(LabSpecimen, PackedCylinderFillsItsShapeWithFlatEnds) {
  const Particles& p = small_specimen(1);
  const double d = 6e-3, h = 12e-3;
  double volume = 0.0, lo = 1, hi = -1;
  for (std::size_t i = 0; i < p.size(); ++i) {
    volume += 4.0 / 3.0 * M_PI * std::pow(p.radius[i], 3);
    lo = std::min(lo, p.position[i].z() - p.radius[i]);
    hi = std::max(hi, p.position[i].z() + p.radius[i]);
    EXPECT_LE(std::hypot(p.position[i].x(), p.position[i].y()), 0.5 * d + 1e-12);
  }
  // the ends were packed against walls at +-h/2: the extreme surfaces lie within a particle's
  // shrinkage (0.2 % of a radius) of them
  EXPECT_NEAR(lo, -0.5 * h, 2e-5);
  EXPECT_NEAR(hi, 0.5 * h, 2e-5);
  // solid fraction of the cylinder: a dense random packing, loosened at the walls and the carved
  // side (0.50-0.64 for this small a specimen)
  const double solid = volume / (M_PI * 0.25 * d * d * h);
  EXPECT_GT(solid, 0.50);
  EXPECT_LT(solid, 0.64);
  EXPECT_GT(p.size(), 200u);
}

TEST(LabAnalysis, BrazilianFormulaAndPlatenStress) {
  // ISRM: sigma_t = 2F / (pi D t); F = 1 kN on a 50 mm x 25 mm disc gives 509.2958 kPa
  EXPECT_NEAR(brazilian_tensile_strength(1000.0, 0.05, 0.025), 509295.8, 0.1);
  // mean of the two platen forces over the section: (100 + 300) / 2 / 1e-4 = 2 MPa
  EXPECT_DOUBLE_EQ(platen_stress(100.0, 300.0, 1e-4), 2e6);
}

TEST(LabAnalysis, ElasticFitOfAHandMadeCurve) {
  // stress = 2 GPa x strain, lateral = 0.25 x strain up to the peak at strain 1e-2, then a drop:
  // the window 30-70 % holds samples 30..70, slopes exactly 2e9 and 0.25
  std::vector<LabSample> curve;
  for (int i = 0; i <= 100; ++i) curve.push_back({0, i * 1e-4, 2e9 * i * 1e-4, 0.25 * i * 1e-4, 0, 0, 0, 0});
  curve.push_back({0, 1.01e-2, 1e6, 0, 0, 0, 0, 0});
  const ElasticFit f = fit_elastic(curve, 100, 0.3, 0.7);
  EXPECT_EQ(f.points, 41u);
  EXPECT_NEAR(f.youngs_modulus, 2e9, 1.0);
  EXPECT_NEAR(f.poisson_ratio, 0.25, 1e-12);
}

TEST(LabTest, BondedChainBetweenPlatensGivesTheSeriesStiffness) {
  // Three bonded spheres in a column along z between the platens. Quasi-statically the load
  // path is the two wall contacts (k_w = pi R E_c, PHYSICS.md) in series with two bonded pairs,
  // each a bond (E-bar pi R^2 / 2R) in parallel with its overlapping contact (E_c pi R^2 / 2R).
  // Axial stress F / (pi D^2 / 4) over strain closure / H0 must be H0 / (A C), C the compliance.
  const double R = 0.5e-3;
  Particles p;
  for (int k = 0; k < 3; ++k) p.add(Vec3(0, 0, (2 * k - 2) * R), R, 1540.0);
  CaseConfig c;
  c.source = "chain";
  c.specimen.shape = "cylinder";
  c.specimen.diameter = 2 * R;
  c.specimen.height = 6 * R;
  c.test.kind = TestKind::uniaxial;
  c.test.max_strain = 1e-3;
  c.material.bond.tensile_strength = c.material.bond.cohesion = 1e15;
  c.material.bond.installation_gap = 1e-9;
  c.material.damping.viscous_ratio = 0.0;
  const LabResult r = run_lab_test(c, p);
  ASSERT_EQ(r.bonds_initial, 2u);
  const double Ec = c.material.contact.effective_modulus, Eb = c.material.bond.effective_modulus;
  const double k_wall = M_PI * R * Ec, k_pair = (Eb + Ec) * M_PI * R * R / (2 * R);
  const double compliance = 2.0 / k_wall + 2.0 / k_pair;
  const double area = M_PI * R * R, h0 = 6 * R;
  const double expected = h0 / (area * compliance);
  // 1 %: the quasi-static response up to the inertia of 20 /s loading, far below it
  EXPECT_NEAR(r.youngs_modulus / expected, 1.0, 0.01) << r.youngs_modulus << " vs " << expected;
  EXPECT_NEAR(r.initial_length, h0, 1e-15);
  // the last sample: the stress of the strain through the same stiffness
  const LabSample& last = r.curve.back();
  EXPECT_NEAR(last.stress / (expected * last.strain), 1.0, 0.01);
}

TEST(LabTest, DirectTensionOfABondedChainGivesTheBondsInSeries) {
  // Four touching spheres in a column along z (centres 0, 2R, 4R, 6R; length 8R), the grips
  // the outer 20 % at each end: the end spheres. Pulled apart, the contacts open and three
  // bonds (E-bar pi R^2 / 2R each) carry the load in series: F = k_b / 3 x 8R eps, so the stress
  // F / (pi R^2) over the strain is 4/3 E-bar. 1 %: the quasi-static response up to the inertia
  // of the two free spheres at 20 /s.
  const double R = 0.5e-3;
  Particles p;
  for (int k = 0; k < 4; ++k) p.add(Vec3(0, 0, 2 * k * R), R, 1540.0);
  CaseConfig c;
  c.source = "pull";
  c.specimen.shape = "cylinder";
  c.specimen.diameter = 2 * R;
  c.specimen.height = 8 * R;
  c.test.kind = TestKind::tension;
  c.test.grip_fraction = 0.2;
  c.test.max_strain = 1e-3;
  c.material.bond.tensile_strength = c.material.bond.cohesion = 1e15;
  c.material.bond.installation_gap = 1e-9;
  c.material.damping.viscous_ratio = 0.0;
  const LabResult r = run_lab_test(c, p);
  ASSERT_EQ(r.bonds_initial, 3u);
  EXPECT_EQ(r.grip_particles, 2u);
  EXPECT_NEAR(r.initial_length, 8 * R, 1e-15);
  const LabSample& last = r.curve.back();
  EXPECT_NEAR(last.stress / (4.0 / 3.0 * c.material.bond.effective_modulus * last.strain), 1.0, 0.01);
  EXPECT_NEAR(last.force_bottom / last.force_top, 1.0, 0.01);  // the two grips carry the same pull
  EXPECT_EQ(r.tensile_strength, r.peak_stress);
  EXPECT_EQ(r.stop_reason, "max_strain");

  // breakable bonds: the chain fails once the bond stress F / (pi R^2) reaches sigma-bar_c
  // (a straight chain carries no moment), so sigma_t = sigma-bar_c to 2 %: the peak row averages
  // the force over its strain interval (half an interval of the rise is 0.9 % of sigma-bar_c
  // here) and the free spheres' inertia
  c.material.bond.tensile_strength = 5e6;
  c.test.max_strain = 0.05;
  const LabResult broken = run_lab_test(c, p);
  EXPECT_NEAR(broken.tensile_strength / 5e6, 1.0, 0.02);
  EXPECT_EQ(broken.bonds_broken_tensile, 1u);
  EXPECT_EQ(broken.stop_reason, "post_peak");
}

TEST(LabTest, SingleSphereBrazilianStressIsTwoFOverPiDt) {
  // One sphere between two platens closing at strain rate e: each wall overlaps by e R at
  // closure 2 e R, so F = k_w e R with k_w = pi R E_c, and the recorded stress is 2F / (pi D t).
  const double R = 0.5e-3;
  Particles p;
  p.add(Vec3::Zero(), R, 1540.0);
  CaseConfig c;
  c.source = "sphere";
  c.specimen.shape = "disc";
  c.specimen.diameter = 2 * R;
  c.specimen.thickness = R;
  c.test.kind = TestKind::brazilian;
  c.test.max_strain = 1e-3;
  c.time.step = 1e-8;
  const LabResult r = run_lab_test(c, p);
  const LabSample& last = r.curve.back();
  const double force = M_PI * R * c.material.contact.effective_modulus * last.strain * R;
  EXPECT_NEAR(last.stress / (2 * force / (M_PI * 2 * R * R)), 1.0, 0.01);
  EXPECT_NEAR(r.tensile_strength, r.peak_stress, 0.0);
  EXPECT_EQ(r.stop_reason, "max_strain");
}

TEST(LabTest, CurvedJawsTouchTheDiscWithoutOverlapAndLoadItLikePlatens) {
  // One sphere between ISRM jaws: at the jaws' deepest points it sees what flat platens give
  // (2F / (pi D t), to 1 %). Two spheres side by side at x = -1.5R and +1.5R (the right one
  // 0.05R higher), a disc of 6R: flat platens would touch them, but a jaw of radius 1.5 x 3R =
  // 4.5R centred between them rises away from its deepest point more slowly than a sphere's
  // bottom, so each would stand in it. A jaw touches a sphere at (x, z) when the sphere's centre
  // lies rj - R from the jaw's axis: the lower jaw's deepest point z_l = z - rj + S, the upper
  // one's z_u = z + rj - S, S = sqrt((rj - R)^2 - x^2), and each jaw backs off to the sphere
  // that stands out most toward it: z_l from the left sphere, z_u from the right one.
  const double R = 0.5e-3;
  CaseConfig c;
  c.source = "jaws";
  c.specimen.shape = "disc";
  c.specimen.thickness = 2 * R;
  c.test.kind = TestKind::brazilian;
  c.test.platen = "curved";
  c.test.max_strain = 1e-3;
  c.time.step = 1e-8;
  {
    Particles p;
    p.add(Vec3::Zero(), R, 1540.0);
    c.specimen.diameter = 2 * R;
    const LabResult r = run_lab_test(c, p);
    EXPECT_NEAR(r.initial_length, 2 * R, 1e-15);
    const LabSample& last = r.curve.back();
    const double force = M_PI * R * c.material.contact.effective_modulus * last.strain * R;
    EXPECT_NEAR(last.stress / (2 * force / (M_PI * 2 * R * 2 * R)), 1.0, 0.01);
  }
  {
    Particles p;
    p.add(Vec3(-1.5 * R, 0, 0), R, 1540.0);
    p.add(Vec3(1.5 * R, 0, 0.05 * R), R, 1540.0);
    c.specimen.diameter = 6 * R;
    c.test.max_strain = 1e-5;
    const LabResult r = run_lab_test(c, p);
    const double rj = 4.5 * R, S = std::sqrt(3.5 * 3.5 * R * R - 1.5 * 1.5 * R * R);
    const double zl = 0.0 - rj + S, zu = 0.05 * R + rj - S;
    EXPECT_NEAR(r.initial_length, zu - zl, 1e-9 * R);
    EXPECT_GT(r.initial_length, 2.05 * R);  // wider apart than flat platens would be
    EXPECT_LT(std::abs(r.curve.front().force_bottom), 1e-6);  // N: nothing pressed at the start (44 N without the back-off)
  }
}

TEST(LabTest, ElasticSpecimenModulusAndPoissonRatioIndependentOfRateAndSeed) {
  // Unbreakable bonds: E and nu are properties of the packing alone. Halving the strain rate
  // must not change them by more than 1 % and 0.005 (quasi-static; measured 0.1 % and 0.0002),
  // another packing (seed) E by more than 5 % (measured 3 %) and nu by more than 0.04: nu is
  // set by each packing's fabric (measured 0.199 vs 0.173 here on P&C's genesis, 0.172 vs 0.157
  // on the relaxed one, which packed more alike; about 2 sigma of this small specimen; the 1,800-particle reference
  // cylinder over five seeds: E std 2.1 %, nu std 4.9 %, rate effect 0.01 % and 0.03 %, by
  // scripts/elastic-check, see README).
  CaseConfig c = small_uniaxial(true);
  const LabResult fast = run_lab_test(c, small_specimen(1));
  c.test.strain_rate *= 0.5;
  const LabResult slow = run_lab_test(c, small_specimen(1));
  CaseConfig c2 = small_uniaxial(true, 2);
  const LabResult other = run_lab_test(c2, small_specimen(2));
  std::printf("elastic: E %.5g / %.5g / %.5g Pa, nu %.5f / %.5f / %.5f (fast, slow, seed 2)\n", fast.youngs_modulus,
              slow.youngs_modulus, other.youngs_modulus, fast.poisson_ratio, slow.poisson_ratio, other.poisson_ratio);
  EXPECT_EQ(fast.bonds_broken, 0u);
  EXPECT_GT(fast.fit_points, 20u);
  EXPECT_NEAR(slow.youngs_modulus / fast.youngs_modulus, 1.0, 0.01);
  EXPECT_NEAR(slow.poisson_ratio, fast.poisson_ratio, 0.005);
  EXPECT_NEAR(other.youngs_modulus / fast.youngs_modulus, 1.0, 0.05);
  EXPECT_NEAR(other.poisson_ratio, fast.poisson_ratio, 0.04);
  // a bonded packing of coordination ~7 with E-bar = E_c = 2.3 GPa, kappa 2.17: E near 2 GPa
  EXPECT_GT(fast.youngs_modulus, 1.0e9);
  EXPECT_LT(fast.youngs_modulus, 3.0e9);
  EXPECT_GT(fast.poisson_ratio, 0.05);
  EXPECT_LT(fast.poisson_ratio, 0.35);
}

TEST(Calibration, RecoversHiddenMicroParameters) {
  // Targets made by the hidden micro-parameters on the small specimen (one seed), then fitted
  // from a start off by factors 1.5-2. The map is deterministic (same specimen), so the fit
  // converges to the tolerances below and the micro-parameters come back within 3 % (moduli,
  // strengths: E and UCS scale about linearly with them, 0.5 % tolerances) and 8 % (kappa:
  // dnu/dln(kappa) ~ 0.08, so the 0.003 tolerance on nu allows ~4 %, doubled for the coupling).
  const LabSpecimens s = small_specimens();
  const Material base = s.config.material;
  const MicroParameters hidden{1.6e9, 3.0, 20e6, std::nullopt};
  const std::vector<LabResult> truth = run_on_specimens(s, with_micro(base, hidden), 0);
  CalibrationOptions o;
  o.target = {truth[0].youngs_modulus, truth[0].poisson_ratio, truth[0].peak_stress};
  o.tolerance_youngs_modulus = 0.005;
  o.tolerance_poisson_ratio = 0.003;
  o.tolerance_ucs = 0.005;
  o.iterations = 10;
  const Material start = with_micro(base, {2.4e9, 2.0, 10e6, std::nullopt});
  const CalibrationResult r = calibrate(s, start, o);
  EXPECT_TRUE(r.converged) << r.history.size() << " evaluations";
  const MicroParameters fit = micro_of(r.material);
  EXPECT_NEAR(fit.modulus / hidden.modulus, 1.0, 0.03);
  EXPECT_NEAR(fit.stiffness_ratio / hidden.stiffness_ratio, 1.0, 0.08);
  EXPECT_NEAR(fit.strength / hidden.strength, 1.0, 0.03);
  // the contact modulus and cohesion followed in proportion
  EXPECT_NEAR(r.material.contact.effective_modulus / r.material.bond.effective_modulus,
              base.contact.effective_modulus / base.bond.effective_modulus, 1e-12);
  EXPECT_NEAR(r.material.bond.cohesion / r.material.bond.tensile_strength, base.bond.cohesion / base.bond.tensile_strength,
              1e-12);
}

TEST(Calibration, ATargetMetAtItsBoundIsReachable) {
  // seam 13 (2026-12-22): phi-bar at its 80-degree bound, sigma_t 0.3 % off with a 3 % tolerance,
  // was reported out of reach because an earlier step had stood at the bound 3.3 % off. Here
  // `want` is ln(target / achieved) signed so that > 0 asks the unknown to rise; tolerance 0.03.
  const double tol = 0.03;
  EXPECT_EQ(bounded_target_reachable(false, true, 0.0035, tol, true), std::optional<bool>(true));   // met at the max
  EXPECT_EQ(bounded_target_reachable(true, false, -0.0035, tol, false), std::optional<bool>(true)); // met at the min
  EXPECT_EQ(bounded_target_reachable(false, true, 0.033, tol, false), std::optional<bool>(false));  // must rise past the max
  EXPECT_EQ(bounded_target_reachable(true, false, -0.033, tol, true), std::optional<bool>(false));  // must fall past the min
  // at the max but asked to fall: inside reach, though not yet met (left as it was)
  EXPECT_EQ(bounded_target_reachable(false, true, -0.033, tol, true), std::nullopt);
  // inside the bounds: reachable while iterating, the final state alone leaves it as it was
  EXPECT_EQ(bounded_target_reachable(false, false, 0.2, tol, false), std::optional<bool>(true));
  EXPECT_EQ(bounded_target_reachable(false, false, 0.2, tol, true), std::nullopt);
}

TEST(Calibration, RecoversAHiddenBondFrictionAngleFromTheDirectTensileStrength) {
  // Four targets (E, nu, UCS and the direct tensile strength) made by hidden micro-parameters
  // with a bond friction angle of 55 degrees on the small cylinder, in compression and pulled
  // apart (one seed), then fitted from a start off by factors 1.5-2 and at the material's 28
  // degrees. The friction angle is what moves sigma_t against the UCS (d ln(sigma_t/UCS) /
  // d ln tan(phi-bar) ~ -0.4), so the 0.5 % tolerances on both allow ~2.5 % on tan(phi-bar),
  // about 1 degree at 55: 2 degrees allowed; the others as in the test above.
  const LabSpecimens s = small_specimens();
  LabSpecimens t = s;
  t.config.test.kind = TestKind::tension;
  Material base = s.config.material;
  // without the tension cut-off: with it a bond at 55 degrees fails in tension at c-bar / tan
  // phi-bar (7 MPa, below sigma-bar_c = 20 MPa), and the direct tensile strength then sees c-bar /
  // tan phi-bar only, which a lower strength at a lower angle gives too (fitted: 0.87 x the
  // strength at 50 degrees): the two are not separable from these four targets
  base.bond.tension_cutoff = false;
  const MicroParameters hidden{1.6e9, 3.0, 20e6, 55.0};
  const std::vector<LabResult> truth = run_on_specimens(s, with_micro(base, hidden), 0);
  const std::vector<LabResult> pulled = run_on_specimens(t, with_micro(base, hidden), 0);
  ASSERT_GT(pulled[0].tensile_strength, 0.0);
  CalibrationOptions o;
  o.target = {truth[0].youngs_modulus, truth[0].poisson_ratio, truth[0].peak_stress, pulled[0].tensile_strength};
  o.tolerance_youngs_modulus = 0.005;
  o.tolerance_poisson_ratio = 0.003;
  o.tolerance_ucs = 0.005;
  o.tolerance_direct_tensile_strength = 0.005;
  o.iterations = 14;
  const Material start = with_micro(base, {2.4e9, 2.0, 10e6, std::nullopt});
  ASSERT_EQ(start.bond.friction_angle, 28.0);
  // a direct tensile target without the tension specimens is refused
  EXPECT_THROW(calibrate(s, start, o), InputError);
  const CalibrationResult r = calibrate(s, start, o, &t);
  EXPECT_TRUE(r.converged) << r.history.size() << " evaluations";
  EXPECT_TRUE(r.tension_reachable);
  const MicroParameters fit = micro_of(r.material);
  EXPECT_NEAR(*fit.friction_angle, 55.0, 2.0);
  EXPECT_NEAR(fit.modulus / hidden.modulus, 1.0, 0.03);
  EXPECT_NEAR(fit.stiffness_ratio / hidden.stiffness_ratio, 1.0, 0.08);
  EXPECT_NEAR(fit.strength / hidden.strength, 1.0, 0.03);
  ASSERT_EQ(r.tension_runs.size(), 1u);
  EXPECT_NEAR(r.final().mean.direct_tensile_strength / pulled[0].tensile_strength, 1.0, 0.005);
  EXPECT_EQ(r.final().mean.direct_tensile_strength, r.tension_runs[0].tensile_strength);
}

TEST(LabConfig, NewKeysAreReadCheckedAndResolved) {
  const std::string path = write_temp("agglo_lab_ok.toml",
                                      "[specimen]\nshape = \"cylinder\"\ndiameter = 0.01\n[test]\nkind = \"uniaxial\"\n");
  const CaseConfig c = read_case_config(path);
  EXPECT_EQ(c.test.kind, TestKind::uniaxial);
  EXPECT_DOUBLE_EQ(c.specimen.height, 0.02);  // default 2 x diameter
  EXPECT_DOUBLE_EQ(c.test.strain_rate, 20.0);
  EXPECT_DOUBLE_EQ(c.test.stop_fraction, 0.7);
  const std::string resolved = resolved_toml(c);
  EXPECT_NE(resolved.find("height = 0.02"), std::string::npos);
  EXPECT_NE(resolved.find("kind = \"uniaxial\""), std::string::npos);
  // the resolved file reads back to the same case
  const CaseConfig again = read_case_config(write_temp("agglo_lab_resolved.toml", resolved));
  EXPECT_EQ(again.test.kind, TestKind::uniaxial);
  EXPECT_DOUBLE_EQ(again.specimen.diameter, 0.01);
  const CaseConfig disc = read_case_config(
      write_temp("agglo_lab_disc.toml", "[specimen]\nshape = \"disc\"\ndiameter = 0.01\n[test]\nkind = \"brazilian\"\n"));
  EXPECT_DOUBLE_EQ(disc.specimen.thickness, 0.005);  // default diameter / 2
}

TEST(LabConfig, ErrorsNameFileLineAndKey) {
  auto message = [](const std::string& name, const std::string& text) {
    try {
      read_case_config(write_temp(name, text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // unknown kind: file, line 5, the key and the choices
  std::string m = message("agglo_lab_kind.toml", "[specimen]\nshape = \"cylinder\"\ndiameter = 0.01\n[test]\nkind = \"triaxial\"\n");
  EXPECT_NE(m.find("agglo_lab_kind.toml:5:"), std::string::npos) << m;
  EXPECT_NE(m.find("test.kind"), std::string::npos) << m;
  EXPECT_NE(m.find("impact|uniaxial|brazilian"), std::string::npos) << m;
  // missing diameter: named at the shape's line
  m = message("agglo_lab_nodia.toml", "[specimen]\nshape = \"cylinder\"\nheight = 0.02\n");
  EXPECT_NE(m.find("agglo_lab_nodia.toml:2:"), std::string::npos) << m;
  EXPECT_NE(m.find("specimen.diameter"), std::string::npos) << m;
  // a key of the other shape
  m = message("agglo_lab_thick.toml", "[specimen]\nshape = \"cylinder\"\ndiameter = 0.01\nthickness = 0.005\n");
  EXPECT_NE(m.find("agglo_lab_thick.toml:4:"), std::string::npos) << m;
  EXPECT_NE(m.find("specimen.thickness"), std::string::npos) << m;
  // out of range
  m = message("agglo_lab_rate.toml",
              "[specimen]\nshape = \"cylinder\"\ndiameter = 0.01\n[test]\nkind = \"uniaxial\"\nstrain_rate = -1\n");
  EXPECT_NE(m.find("agglo_lab_rate.toml:6:"), std::string::npos) << m;
  EXPECT_NE(m.find("test.strain_rate"), std::string::npos) << m;
  // ISRM jaws for a uniaxial test; a jaw narrower than the disc
  m = message("agglo_lab_jaw.toml",
              "[specimen]\nshape = \"cylinder\"\ndiameter = 0.01\n[test]\nkind = \"uniaxial\"\nplaten = \"curved\"\n");
  EXPECT_NE(m.find("agglo_lab_jaw.toml:6:"), std::string::npos) << m;
  EXPECT_NE(m.find("brazilian"), std::string::npos) << m;
  m = message("agglo_lab_grip.toml",
              "[specimen]\nshape = \"cylinder\"\ndiameter = 0.01\n[test]\nkind = \"tension\"\ngrip_fraction = 0.5\n");
  EXPECT_NE(m.find("agglo_lab_grip.toml:6:"), std::string::npos) << m;
  EXPECT_NE(m.find("test.grip_fraction"), std::string::npos) << m;
  m = message("agglo_lab_jawr.toml",
              "[specimen]\nshape = \"disc\"\ndiameter = 0.01\n[test]\nkind = \"brazilian\"\njaw_radius_ratio = 0.8\n");
  EXPECT_NE(m.find("agglo_lab_jawr.toml:6:"), std::string::npos) << m;
  EXPECT_NE(m.find("test.jaw_radius_ratio"), std::string::npos) << m;
  // a direct tensile target for the calibration without a tension case: file, line and key
  {
    const std::string dir = std::filesystem::path(write_temp("agglo_cal_case.toml", "[specimen]\nshape = \"cylinder\"\n"
                                                                                   "diameter = 0.006\n[test]\nkind = \"uniaxial\"\n"))
                                .parent_path()
                                .string();
    const std::string cal = write_temp("agglo_cal_direct.toml",
                                       "[calibration]\nuniaxial = \"" + dir + "/agglo_cal_case.toml\"\n[calibration.targets]\n"
                                       "youngs_modulus = 2e9\npoisson_ratio = 0.3\nucs = 8e6\ndirect_tensile_strength = 6e5\n");
    try {
      read_calibration_config(cal);
      m = "no error";
    } catch (const InputError& e) {
      m = e.what();
    }
    EXPECT_NE(m.find("agglo_cal_direct.toml:7:"), std::string::npos) << m;
    EXPECT_NE(m.find("calibration.targets.direct_tensile_strength"), std::string::npos) << m;
    EXPECT_NE(m.find("tension"), std::string::npos) << m;
  }
  // a locked-in overlap above the packing's own
  m = message("agglo_lab_locked.toml", "[specimen]\nshape = \"cylinder\"\ndiameter = 0.01\nlocked_in_overlap = 0.05\n");
  EXPECT_NE(m.find("agglo_lab_locked.toml:4:"), std::string::npos) << m;
  EXPECT_NE(m.find("specimen.locked_in_overlap"), std::string::npos) << m;
  // a uniaxial test of a sphere
  m = message("agglo_lab_shape.toml", "[specimen]\nshape = \"sphere\"\n[test]\nkind = \"uniaxial\"\n");
  EXPECT_NE(m.find("agglo_lab_shape.toml:4:"), std::string::npos) << m;
  EXPECT_NE(m.find("cylinder"), std::string::npos) << m;
}

// Repeated impacts (issue 18): the relaunched fragment is the members alone, at rest but for the
// impact velocity, its lowest surface at the gap, with its bonds as they ended (a broken one stays
// broken), rigidly turned: the centre distances among its particles are those it ended with.
TEST(RepeatedImpact, TheRelaunchedFragmentIsItsMembersTurnedSettledAndLaunched) {
  const double R = 0.5e-3;
  Particles p;
  // a bonded triangle (0, 1, 2), a fourth particle flying off, all moving
  p.add(Vec3(0, 0, 0), R, 1540.0, Vec3(3, 0, 1), Vec3(0, 50, 0));
  p.add(Vec3(2 * R, 0, 0), R, 1540.0, Vec3(3, 0, 1));
  p.add(Vec3(R, std::sqrt(3.0) * R, 0), R, 1540.0, Vec3(3, 0, 1));
  p.add(Vec3(9 * R, 0, 0), R, 1540.0, Vec3(-8, 0, 0));
  Bonds b;
  add_bond(b, p, 0, 1, 1e15, 1e15);
  add_bond(b, p, 0, 2, 1e15, 1e15);
  add_bond(b, p, 1, 2, 1e15, 1e15);
  finalize_bonds(b, p.size());
  b.status[1] = BondStatus::broken_shear;  // (0, 2) broke in the impact before
  CaseConfig c;
  c.source = "relaunch";
  c.material.bond.tensile_strength = c.material.bond.cohesion = 1e15;
  c.impact.velocity = 7.0;
  c.impact.gap = 2e-5;
  for (const std::string orientation : {"kept", "random"}) {
    c.impact.relaunch_orientation = orientation;
    const ImpactSetup s = prepare_relaunch(c, p, b, {0, 1, 2}, 11);
    ASSERT_EQ(s.particles.size(), 3u);
    ASSERT_EQ(s.bonds.size(), 3u);
    EXPECT_EQ(s.bonds.status[1], BondStatus::broken_shear);
    EXPECT_EQ(s.bonds.broken_count(), 1u);
    EXPECT_TRUE(s.relaunch);
    EXPECT_TRUE(s.settle.requested);
    double lowest = 1e300;
    for (std::size_t i = 0; i < 3; ++i) {
      lowest = std::min(lowest, s.particles.position[i].z() - s.particles.radius[i]);
      // at rest, then launched straight down (angle 0)
      EXPECT_NEAR((s.particles.velocity[i] - Vec3(0, 0, -7.0)).norm(), 0.0, 1e-12) << orientation;
      EXPECT_EQ(s.particles.angular_velocity[i], Vec3::Zero());
    }
    EXPECT_NEAR(lowest, 2e-5, 1e-15);
    // the unloaded, touching triangle settles where it is: its distances stay 2R (1e-9 relative:
    // the settling's residual motion of springs that start unloaded)
    for (auto [i, j] : {std::pair{0, 1}, {0, 2}, {1, 2}})
      EXPECT_NEAR((s.particles.position[i] - s.particles.position[j]).norm(), 2 * R, 2e-9 * R) << orientation;
    ASSERT_EQ(s.walls.size(), 1u);
    if (orientation == std::string("kept")) {
      // kept: the triangle still lies in a horizontal plane, as it came to rest
      EXPECT_NEAR(s.particles.position[0].z() - s.particles.position[2].z(), 0.0, 1e-12);
    } else {
      // random: seed 11's rotation tilts it (a plane left horizontal would be a rotation about z)
      EXPECT_GT(std::abs(s.particles.position[0].z() - s.particles.position[2].z()), 1e-3 * R);
    }
  }
  // members must be ascending indices of the particles
  EXPECT_THROW(prepare_relaunch(c, p, b, {2, 1}, 1), std::invalid_argument);
}
