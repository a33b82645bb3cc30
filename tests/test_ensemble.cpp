// The replicate statistics of a campaign's conditions against hand-computed ensembles.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "agglo/breakage.hpp"
#include "agglo/ensemble.hpp"

using namespace agglo;

TEST(Ensemble, StudentsCriticalValuesAreTheTablesOnes) {
  // t_{0.975} of the tables (Abramowitz & Stegun 26.10; any statistics text) to 1e-9
  EXPECT_NEAR(student_t_critical(0.05, 1), 12.706204736174698, 1e-9);
  EXPECT_NEAR(student_t_critical(0.05, 2), 4.302652729749464, 1e-9);
  EXPECT_NEAR(student_t_critical(0.05, 4), 2.7764451051977934, 1e-9);
  EXPECT_NEAR(student_t_critical(0.05, 9), 2.2621571628540993, 1e-9);
  EXPECT_NEAR(student_t_critical(0.05, 1e6), 1.959966, 1e-5);  // the normal's 1.96
  EXPECT_NEAR(student_t_critical(0.01, 4), 4.604094871415897, 1e-9);
  EXPECT_TRUE(std::isnan(student_t_critical(0.05, 0)));
}

TEST(Ensemble, FiveReplicatesByHand) {
  // 1, 2, 3, 4, 5: mean 3; squares 4 + 1 + 0 + 1 + 4 = 10, std sqrt(10 / 4) = 1.5811388300841898;
  // sem 1.5811388300841898 / sqrt 5 = 0.7071067811865476; 95 %: 3 -+ 2.7764451051977934 x sem
  const EnsembleSummary e = summarize_ensemble({3, 1, 5, 2, 4});
  EXPECT_EQ(e.n, 5u);
  EXPECT_DOUBLE_EQ(e.mean, 3.0);
  EXPECT_NEAR(e.std, 1.5811388300841898, 1e-15);
  EXPECT_NEAR(e.sem, 0.7071067811865476, 1e-15);
  EXPECT_NEAR(e.ci95_low, 3.0 - 1.9632431614775572, 1e-9);
  EXPECT_NEAR(e.ci95_high, 3.0 + 1.9632431614775572, 1e-9);
}

TEST(Ensemble, MissingReplicatesAreLeftOutAndOneReplicateHasNoSpread) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // 0.012 and 0.0174 (two damage ratios): mean 0.0147, std |a - b| / sqrt 2, 95 %: 12.706 x std / sqrt 2
  const EnsembleSummary two = summarize_ensemble({0.012, nan, 0.0174});
  EXPECT_EQ(two.n, 2u);
  EXPECT_NEAR(two.mean, 0.0147, 1e-17);
  EXPECT_NEAR(two.std, 0.0054 / std::sqrt(2.0), 1e-17);
  EXPECT_NEAR(two.ci95_high - two.mean, 12.706204736174698 * 0.0027, 1e-11);
  const EnsembleSummary one = summarize_ensemble({nan, 7.5});
  EXPECT_EQ(one.n, 1u);
  EXPECT_DOUBLE_EQ(one.mean, 7.5);
  EXPECT_TRUE(std::isnan(one.std));
  EXPECT_TRUE(std::isnan(one.ci95_low));
  const EnsembleSummary none = summarize_ensemble({nan});
  EXPECT_EQ(none.n, 0u);
  EXPECT_TRUE(std::isnan(none.mean));
}

TEST(Ensemble, APairedDifferenceByHand) {
  // a - b seed by seed: 1, 2, 3 (the third pair has a NaN in b: left out) -> differences 1, 2:
  // mean 1.5, std 1 / sqrt 2, sem 0.5, 95 %: 1.5 -+ 12.7062 x 0.5 = [-4.853, 7.853], unresolved.
  // Needed at this scatter: the fewest n with t_{n-1} x 0.7071 / sqrt n < 1.5: n = 4 gives
  // 3.1824 x 0.3536 = 1.125, n = 3 gives 4.3027 x 0.4082 = 1.757.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const DifferenceSummary d = paired_difference({2, 5, 9}, {1, 3, nan});
  EXPECT_TRUE(d.paired);
  EXPECT_EQ(d.n_a, 2u);
  EXPECT_DOUBLE_EQ(d.mean, 1.5);
  EXPECT_NEAR(d.ci95_low, 1.5 - 12.706204736174698 * 0.5, 1e-9);
  EXPECT_NEAR(d.ci95_high, 1.5 + 12.706204736174698 * 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(d.dof, 1.0);
  EXPECT_FALSE(d.resolved);
  EXPECT_EQ(d.replicates_needed, 4u);
  // a constant shift pairs out exactly: resolved with two pairs
  const DifferenceSummary shift = paired_difference({10, 20, 30}, {9, 19, 29});
  EXPECT_TRUE(shift.resolved);
  EXPECT_DOUBLE_EQ(shift.mean, 1.0);
}

TEST(Ensemble, WelchsDifferenceByHand) {
  // a = 1, 2, 3 (mean 2, s^2 1), b = 5, 7, 9, 11 (mean 8, s^2 20/3): q_a = 1/3, q_b = 5/3,
  // se = sqrt 2; Welch dof = 4 / ((1/9) / 2 + (25/9) / 3) = 4 / (1/18 + 25/27) = 4.0755;
  // t_0.975(4.0755) = 2.7596 (between 2.7764 at 4 and 2.5706 at 5); -6 -+ 2.7596 x 1.4142.
  const DifferenceSummary d = welch_difference({1, 2, 3}, {5, 7, 9, 11});
  EXPECT_FALSE(d.paired);
  EXPECT_EQ(d.n_a, 3u);
  EXPECT_EQ(d.n_b, 4u);
  EXPECT_DOUBLE_EQ(d.mean, -6.0);
  EXPECT_NEAR(d.dof, 4.0 / (1.0 / 18.0 + 25.0 / 27.0), 1e-12);
  const double t = student_t_critical(0.05, d.dof);
  EXPECT_GT(t, 2.5706);
  EXPECT_LT(t, 2.7764);
  EXPECT_NEAR(d.ci95_high, -6.0 + t * std::sqrt(2.0), 1e-12);
  EXPECT_TRUE(d.resolved);
  EXPECT_EQ(d.replicates_needed, 3u);  // already resolved at 3 and 4: 3 each suffices (n = 2 does not)
  // a mean difference of exactly zero never resolves and says no number
  const DifferenceSummary zero = welch_difference({1, 2, 3}, {3, 2, 1});
  EXPECT_FALSE(zero.resolved);
  EXPECT_EQ(zero.replicates_needed, 0u);
}

TEST(Ensemble, SpearmansRankCorrelationByHand) {
  // x = 1..6, y with one swap and a tie: ranks y = 1, 3, 2, 4.5, 4.5, 6; rank deviations from 3.5:
  // x -2.5 -1.5 -0.5 0.5 1.5 2.5, y -2.5 -0.5 -1.5 1 1 2.5: sxy = 6.25 + 0.75 + 0.75 + 0.5 + 1.5 +
  // 6.25 = 16, sxx = 17.5, syy = 6.25 + 0.25 + 2.25 + 1 + 1 + 6.25 = 17 -> rho = 16 / sqrt(297.5).
  // Interval: tanh(atanh(rho) -+ 1.96 sqrt(1.06 / 3)).
  const RankCorrelation c = spearman_correlation({1, 2, 3, 4, 5, 6}, {10, 30, 20, 40, 40, 60});
  EXPECT_EQ(c.n, 6u);
  const double rho = 16.0 / std::sqrt(297.5);
  EXPECT_NEAR(c.rho, rho, 1e-15);
  const double half = 1.959963984540054 * std::sqrt(1.06 / 3.0);
  EXPECT_NEAR(c.ci95_low, std::tanh(std::atanh(rho) - half), 1e-12);
  EXPECT_NEAR(c.ci95_high, std::tanh(std::atanh(rho) + half), 1e-12);
  EXPECT_TRUE(c.resolved);  // 0.9277: the interval stays above 0 even at n = 6
  // a monotone decreasing relation is -1 whatever its shape; NaN pairs are left out
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const RankCorrelation d = spearman_correlation({0.67, 0.81, 0.85, 0.91, 0.94, 1.0, nan}, {9, 4, 3, 1, 0.5, 0.1, 2});
  EXPECT_EQ(d.n, 6u);
  EXPECT_NEAR(d.rho, -1.0, 1e-15);
  EXPECT_TRUE(d.resolved);
  // three points: a rho, no interval
  const RankCorrelation e = spearman_correlation({1, 2, 3}, {3, 1, 2});
  EXPECT_NEAR(e.rho, -0.5, 1e-15);
  EXPECT_TRUE(std::isnan(e.ci95_low));
  EXPECT_FALSE(e.resolved);
}

// The JK drop-weight fit (issue 19): t10 = A (1 - exp(-b Ecs)).
namespace {
struct JkData {
  std::vector<double> e, t;
};
// Two repeats at each of six energies from the linear part to the plateau, normal noise of
// `sigma` percent (t10 points) drawn from `seed`.
JkData jk_data(double A, double b, const std::vector<double>& energies, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  JkData d;
  for (double e : energies)
    for (int k = 0; k < 2; ++k) {
      d.e.push_back(e);
      d.t.push_back(A * (1.0 - std::exp(-b * e)) + noise(rng));
    }
  return d;
}
const std::vector<double> resolved_energies = {0.1, 0.25, 0.5, 1.0, 2.0, 3.5};  // kWh/t, b E up to 3
}  // namespace

TEST(JkDropWeight, SpecificEnergyIsHalfTheSquaredSpeedInKilowattHoursPerTonne) {
  // 20 m/s: 200 J/kg; 1 kWh/t = 3.6e6 J / 1000 kg = 3600 J/kg
  EXPECT_DOUBLE_EQ(specific_impact_energy_kwh_per_t(20.0), 200.0 / 3600.0);
}

TEST(JkDropWeight, AnExactCurveIsRecoveredToRoundOff) {
  const JkData d = jk_data(55.0, 0.9, resolved_energies, 0.0, 1);
  const JkFit f = fit_jk_drop_weight(d.e, d.t);
  EXPECT_EQ(f.n, 12u);
  EXPECT_NEAR(f.A, 55.0, 1e-6);
  EXPECT_NEAR(f.b, 0.9, 1e-8);
  EXPECT_NEAR(f.Ab, 55.0 * 0.9, 1e-6);
  EXPECT_LT(f.residual_std, 1e-6);
}

TEST(JkDropWeight, ProfileIntervalsCoverTheTruthNineteenTimesInTwenty) {
  // 300 noisy data sets of a known curve (noise 1.5 % t10): the 95 % profile intervals of A, b
  // and A b each cover the truth in 95 % of them. Tolerance: the binomial spread of 300 trials is
  // 1.3 %, and the profile interval is exact only asymptotically (Bates & Watts): 89-99 %.
  const double A = 55.0, b = 0.9;
  int cover_A = 0, cover_b = 0, cover_Ab = 0, identifiable = 0;
  const int trials = 300;
  for (int k = 0; k < trials; ++k) {
    const JkData d = jk_data(A, b, resolved_energies, 1.5, 1000 + static_cast<std::uint64_t>(k));
    const JkFit f = fit_jk_drop_weight(d.e, d.t);
    identifiable += f.identifiable;
    cover_A += f.A_low <= A && A <= f.A_high;
    cover_b += f.b_low <= b && b <= f.b_high;
    cover_Ab += f.Ab_low <= A * b && A * b <= f.Ab_high;
    EXPECT_NEAR(f.Ab, f.A * f.b, 1e-9 * f.Ab);
    EXPECT_LT(f.A_low, f.A);
    EXPECT_GT(f.A_high, f.A);
  }
  EXPECT_EQ(identifiable, trials);
  for (int cover : {cover_A, cover_b, cover_Ab}) {
    EXPECT_GE(cover, static_cast<int>(0.89 * trials)) << cover;
    EXPECT_LE(cover, static_cast<int>(0.99 * trials)) << cover;
  }
}

TEST(JkDropWeight, FarBelowThePlateauOnlyTheSlopeIsBounded) {
  // b E at most 0.02: the data are the line t10 = A b E to within the noise, so A (above) and b
  // (below) are unbounded (null), and A b has its interval, covering the truth
  const double A = 60.0, b = 0.02;
  const JkData d = jk_data(A, b, {0.1, 0.2, 0.4, 0.6, 0.8, 1.0}, 0.05, 7);
  const JkFit f = fit_jk_drop_weight(d.e, d.t);
  EXPECT_FALSE(f.identifiable);
  EXPECT_TRUE(std::isnan(f.A_high));
  if (std::isfinite(f.A)) {  // a best fit inside b's range: its A and b lie within their bounds
    EXPECT_GE(f.A, f.A_low);
    EXPECT_LE(f.b, f.b_high);
  }
  EXPECT_TRUE(std::isnan(f.b_low));
  ASSERT_TRUE(std::isfinite(f.Ab_low) && std::isfinite(f.Ab_high));
  EXPECT_LE(f.Ab_low, A * b);
  EXPECT_GE(f.Ab_high, A * b);
  // the slope is measured, if less closely than a line's would be: the curvature b stays free
  EXPECT_LT(f.Ab_high - f.Ab_low, 0.5 * A * b) << f.Ab_low << " " << f.Ab_high;
}

TEST(JkDropWeight, AnExactLineIsTheLinearLimitWithOnlyItsSlope) {
  // t10 = 40 Ecs exactly: the best fit is the limit b -> 0 itself; A and b are no numbers there,
  // A's lower and b's upper bounds still are, and A b is the slope
  const std::vector<double> e = {0.05, 0.1, 0.2, 0.4};
  std::vector<double> t;
  for (double x : e) t.push_back(40.0 * x + (x == 0.1 ? 0.01 : x == 0.2 ? -0.01 : 0.0));
  const JkFit f = fit_jk_drop_weight(e, t);
  EXPECT_TRUE(std::isnan(f.A));
  EXPECT_TRUE(std::isnan(f.b));
  EXPECT_NEAR(f.Ab, 40.0, 0.1);
  EXPECT_TRUE(std::isfinite(f.A_low));
  EXPECT_TRUE(std::isnan(f.A_high));
}

TEST(JkDropWeight, TooFewPointsOrOneEnergyFitNothing) {
  EXPECT_TRUE(std::isnan(fit_jk_drop_weight({0.1, 0.2}, {1.0, 2.0}).A));
  const JkFit one = fit_jk_drop_weight({0.5, 0.5, 0.5}, {10.0, 11.0, 12.0});
  EXPECT_EQ(one.n, 3u);
  EXPECT_TRUE(std::isnan(one.b));
  // nothing finer than a tenth anywhere: no curve to fit
  EXPECT_TRUE(std::isnan(fit_jk_drop_weight({0.1, 0.2, 0.4}, {0.0, 0.0, 0.0}).A));
}

// The Vogel & Peukert breakage probability (issue 19): S = 1 - exp(-f x k (W - W_min)).
namespace {
// Lumps of 16 mm at six speeds and one to three impacts, `replicates` each, broken with the
// probability of a known (f, x W_min), drawn from `seed`.
std::vector<BreakageTrial> vp_trials(double f, double x_w_min, int replicates, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<BreakageTrial> t;
  const double x = 0.016;
  for (double v : {5.0, 10.0, 15.0, 20.0, 30.0, 40.0})
    for (double k : {1.0, 2.0, 3.0})
      for (int r = 0; r < replicates; ++r) {
        const double w = 0.5 * v * v;
        const double s = -std::expm1(-f * x * k * std::max(0.0, w - x_w_min / x));
        t.push_back({x, w, k, u(rng) < s});
      }
  return t;
}
}  // namespace

TEST(VogelPeukert, MaximumLikelihoodIntervalsCoverTheTruthNineteenTimesInTwenty) {
  // f = 0.25 kg/(J m), x W_min = 1 J m/kg (W_min 62.5 J/kg, 11 m/s at 16 mm): 100 data sets of
  // 180 trials; the 95 % profile intervals cover each parameter in 95 % of them. Tolerance: the
  // binomial spread of 100 trials is 2.2 %, and the intervals are asymptotic: 86-100 %.
  const double f = 0.25, theta = 1.0;
  int cover_f = 0, cover_theta = 0;
  const int sets = 100;
  for (int k = 0; k < sets; ++k) {
    const VogelPeukertFit fit = fit_vogel_peukert(vp_trials(f, theta, 10, 500 + static_cast<std::uint64_t>(k)));
    ASSERT_EQ(fit.trials, 180u);
    cover_f += fit.f_mat_low <= f && f <= fit.f_mat_high;
    cover_theta += fit.x_w_min_low <= theta && theta <= fit.x_w_min_high;
    EXPECT_LE(fit.f_mat_low, fit.f_mat);
    EXPECT_GE(fit.f_mat_high, fit.f_mat);
  }
  EXPECT_GE(cover_f, 86) << cover_f;
  EXPECT_GE(cover_theta, 86) << cover_theta;
}

TEST(VogelPeukert, ManyTrialsPinTheParametersDown) {
  const VogelPeukertFit fit = fit_vogel_peukert(vp_trials(0.25, 1.0, 400, 3));
  EXPECT_TRUE(fit.identifiable);
  EXPECT_NEAR(fit.f_mat / 0.25, 1.0, 0.1);    // 7200 trials: a few per cent
  EXPECT_NEAR(fit.x_w_min, 1.0, 0.15);
  EXPECT_LT(fit.f_mat_high - fit.f_mat_low, 0.2 * 0.25);
}

TEST(VogelPeukert, NothingOrEverythingBrokenFitsNothing) {
  std::vector<BreakageTrial> none = {{0.01, 100, 1, false}, {0.01, 200, 1, false}, {0.01, 400, 1, false}};
  EXPECT_TRUE(std::isnan(fit_vogel_peukert(none).f_mat));
  for (auto& t : none) t.broken = true;
  const VogelPeukertFit all = fit_vogel_peukert(none);
  EXPECT_EQ(all.broken, 3u);
  EXPECT_TRUE(std::isnan(all.f_mat));
}
