// The replicate statistics of a campaign's conditions against hand-computed ensembles.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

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
