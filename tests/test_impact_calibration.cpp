// The impact step of the calibration (validation/include/agglo/impact_calibration.hpp): the
// unknowns' mapping onto the material, the ensemble statistics by hand, and the fit against
// synthetic ensembles whose truth is known (no simulation: the statistics of the fit itself).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "agglo/impact_calibration.hpp"
#include "agglo/types.hpp"

namespace agglo {
namespace {

TEST(ImpactCalibration, WeibullScatterByHand) {
  // m = 1 is the exponential law (CV 1); m = 2 the Rayleigh law, CV^2 = 4 / pi - 1
  EXPECT_NEAR(weibull_cv(1.0), 1.0, 1e-12);
  EXPECT_NEAR(weibull_cv(2.0), std::sqrt(4.0 / pi - 1.0), 1e-12);
  for (double m : {1.5, 3.0, 7.3, 20.0}) EXPECT_NEAR(weibull_modulus_of_cv(weibull_cv(m)), m, 1e-9 * m) << m;
  EXPECT_THROW(weibull_modulus_of_cv(0.0), InputError);
}

TEST(ImpactCalibration, TheUnknownsSetTheirParameters) {
  Material m;
  m.bond.tensile_strength = 8e6;
  m.bond.cohesion = 4e6;
  Material a = apply_impact_unknown(m, "strength_cv", 0.25);
  EXPECT_DOUBLE_EQ(a.bond.tensile_strength_std, 2e6);
  EXPECT_DOUBLE_EQ(a.bond.cohesion_std, 1e6);
  EXPECT_DOUBLE_EQ(a.bond.tensile_strength, 8e6);  // the level is not the scatter
  EXPECT_NEAR(impact_unknown_of("strength_cv", a).start, 0.25, 1e-15);
  m.bond.strength_distribution = "weibull";
  Material w = apply_impact_unknown(m, "strength_cv", 0.25);
  EXPECT_NEAR(weibull_cv(w.bond.weibull_modulus), 0.25, 1e-9);
  EXPECT_NEAR(impact_unknown_of("strength_cv", w).start, 0.25, 1e-9);
  Material d = apply_impact_unknown(m, "viscous_ratio", 0.4);
  EXPECT_DOUBLE_EQ(d.damping.normal_ratio(), 0.4);
  EXPECT_DOUBLE_EQ(d.damping.shear_ratio(), 0.4);
  Material b = apply_impact_unknown(m, "bond_viscous_ratio", 0.3);
  EXPECT_DOUBLE_EQ(b.bond.viscous_ratio_normal, 0.3);
  EXPECT_DOUBLE_EQ(b.bond.viscous_ratio_shear, 0.3);
  EXPECT_DOUBLE_EQ(b.bond.viscous_ratio_rotational, 0.3);
  EXPECT_EQ(default_impact_unknown("restitution"), "viscous_ratio");
  EXPECT_EQ(default_impact_unknown("damage_ratio"), "strength_cv");
  EXPECT_THROW(impact_unknown_of("density", m), InputError);
}

TEST(ImpactCalibration, EnsembleStatisticsByHand) {
  const EnsembleValue v = ensemble_value("damage_ratio", {0.1, 0.2, 0.3});
  EXPECT_NEAR(v.mean, 0.2, 1e-15);
  EXPECT_NEAR(v.standard_error, 0.1 / std::sqrt(3.0), 1e-15);
  // 2 of 4 broken: (2 + 1/2) / (4 + 1) = 0.5, binomial se sqrt(0.25 / 4)
  const EnsembleValue p = ensemble_value("breakage_probability", {1, 0, 0, 1});
  EXPECT_DOUBLE_EQ(p.mean, 0.5);
  EXPECT_NEAR(p.standard_error, 0.25, 1e-15);
  // none broken keeps a spread: (0 + 1/2) / 5 = 0.1
  EXPECT_NEAR(ensemble_value("breakage_probability", {0, 0, 0, 0}).standard_error, std::sqrt(0.1 * 0.9 / 4.0), 1e-15);
}

// A synthetic impact quantity: per replicate, a smooth function of the unknown plus the
// replicate's own offset (its packing), the same at every evaluation (common random numbers, as
// the calibration's packings are). The "measurement" is the mean of other replicates at the truth.
struct Synthetic {
  std::vector<double> offsets;
  static double curve(double u) { return 0.30 - 0.35 * u + 0.15 * u * u; }
  std::vector<double> values(double u) const {
    std::vector<double> x;
    for (double o : offsets) x.push_back(curve(u) + o);
    return x;
  }
};

std::vector<double> offsets(std::mt19937_64& rng, int n, double sd) {
  std::normal_distribution<double> g(0.0, sd);
  std::vector<double> o;
  for (int i = 0; i < n; ++i) o.push_back(g(rng));
  return o;
}

// The stated 95 % interval of the fitted unknown covers the truth about 19 times in 20 over
// independent packings: the fit's uncertainty (the simulated and the measured ensembles' standard
// errors, through the slope) is honest. 400 trials: the coverage's own binomial sd is 1.1 %.
TEST(ImpactCalibration, TheFittedUnknownsIntervalCoversTheTruthNineteenTimesInTwenty) {
  const double truth = 0.4;
  int covered = 0, converged = 0;
  const int trials = 400;
  for (int trial = 0; trial < trials; ++trial) {
    std::mt19937_64 rng(1000 + static_cast<unsigned>(trial));
    const Synthetic simulated{offsets(rng, 8, 0.05)};
    const Synthetic measured{offsets(rng, 8, 0.05)};
    const EnsembleValue m = ensemble_value("damage_ratio", measured.values(truth));
    const ImpactFitTarget target{"damage_ratio", m.mean, m.standard_error, 0.0};
    const ImpactUnknown unknown{"strength_cv", 0.0, 0.0, 1.0, 0.15};
    const ImpactFitResult r = fit_impact(
        [&](const std::vector<double>& u) {
          return std::vector<EnsembleValue>{ensemble_value("damage_ratio", simulated.values(u[0]))};
        },
        {unknown}, {target});
    converged += r.converged;
    ASSERT_EQ(r.interval, "profile");
    ASSERT_TRUE(std::isfinite(r.standard_error[0]));
    covered += r.low[0] <= truth && truth <= r.high[0];
  }
  const double coverage = static_cast<double>(covered) / trials;
  EXPECT_GT(coverage, 0.90) << coverage;
  EXPECT_LT(coverage, 0.985) << coverage;
  EXPECT_GE(converged, trials * 95 / 100);
}

// A response that saturates (a damping beyond which the damage hardly moves, as the bond
// dashpots' at 8 m/s): the data bound the unknown from below only. The profile interval says so
// (open up to the bound, and holding the truth); a slope taken near the start would have claimed
// a narrow interval about a point far below the truth.
TEST(ImpactCalibration, ASaturatingResponseGetsAnOpenProfileInterval) {
  auto curve = [](double u) { return 0.15 + 0.06 * std::exp(-u / 0.06); };
  const double truth = 0.5;
  const ImpactFitResult r = fit_impact(
      [&](const std::vector<double>& u) {
        const double y = curve(u[0]);
        return std::vector<EnsembleValue>{{y, 0.01, {y}}};
      },
      {{"bond_viscous_ratio", 0.0, 0.0, 1.0, 0.15}}, {{"damage_ratio", curve(truth), 0.01, 0.0}});
  EXPECT_LE(r.low[0], truth);
  EXPECT_GE(r.high[0], truth);
  EXPECT_TRUE(r.open_high[0]);
  EXPECT_DOUBLE_EQ(r.high[0], 1.0);
  EXPECT_FALSE(r.open_low[0]);
  EXPECT_GT(r.low[0], 0.0);  // the lowest ratios give too much damage: bounded below
}

// Two unknowns, two exact targets of a smooth coupled map: recovered to the tolerance.
TEST(ImpactCalibration, TwoUnknownsOfACoupledMapAreRecovered) {
  auto map = [](double a, double b) {
    return std::vector<double>{0.2 + 0.5 * a - 0.2 * b + 0.1 * a * b, 0.6 - 0.1 * a - 0.4 * b * b - 0.1 * b};
  };
  const std::vector<double> truth = map(0.35, 0.55);
  const std::vector<ImpactFitTarget> targets = {{"a", truth[0], 0.0, 1e-5}, {"b", truth[1], 0.0, 1e-5}};
  const std::vector<ImpactUnknown> unknowns = {{"strength_cv", 0.1, 0.0, 1.0, 0.15},
                                               {"viscous_ratio", 0.1, 0.0, 1.0, 0.15}};
  ImpactFitOptions o;
  o.iterations = 20;
  const ImpactFitResult r = fit_impact(
      [&](const std::vector<double>& u) {
        const std::vector<double> y = map(u[0], u[1]);
        return std::vector<EnsembleValue>{{y[0], 0.0, {y[0]}}, {y[1], 0.0, {y[1]}}};
      },
      unknowns, targets, o);
  ASSERT_TRUE(r.converged);
  EXPECT_NEAR(r.final().unknowns[0], 0.35, 1e-3);
  EXPECT_NEAR(r.final().unknowns[1], 0.55, 1e-3);
}

// A target beyond what the unknown reaches within its bounds: the fit ends at the bound and says so.
TEST(ImpactCalibration, ATargetOutOfReachEndsAtTheBound) {
  const ImpactFitResult r = fit_impact(
      [](const std::vector<double>& u) {
        const double y = Synthetic::curve(u[0]);
        return std::vector<EnsembleValue>{{y, 0.01, {y}}};
      },
      {{"strength_cv", 0.3, 0.0, 0.6, 0.15}}, {{"damage_ratio", 0.9, 0.01, 0.0}});
  EXPECT_FALSE(r.converged);
  EXPECT_DOUBLE_EQ(r.final().unknowns[0], 0.0);  // the curve falls with u: its highest value at 0
  EXPECT_TRUE(r.at_bound[0]);
}

TEST(ImpactCalibration, MoreUnknownsThanTargetsIsRefused) {
  EXPECT_THROW(fit_impact([](const std::vector<double>&) { return std::vector<EnsembleValue>(1); },
                          {{"strength_cv", 0.1, 0.0, 1.0, 0.1}, {"viscous_ratio", 0.1, 0.0, 1.0, 0.1}},
                          {{"damage_ratio", 0.2, 0.01, 0.0}}),
               InputError);
}

}  // namespace
}  // namespace agglo
