#pragma once
// The statistics of a replicate ensemble: what a campaign reports for each condition
// (conditions.csv) and what the comparisons between conditions build on.
#include <cstddef>
#include <vector>

namespace agglo {

// Mean, sample standard deviation (n - 1), standard error of the mean and the two-sided 95 %
// confidence interval of the mean from Student's t with n - 1 degrees of freedom, over the
// finite values given (NaN: a replicate that did not complete or does not report the quantity,
// left out and not counted). n = 1 has a mean and no spread (NaN); n = 0 nothing.
struct EnsembleSummary {
  std::size_t n = 0;
  double mean, std, sem, ci95_low, ci95_high;
};
EnsembleSummary summarize_ensemble(const std::vector<double>& values);

// The difference a - b between two conditions with its two-sided 95 % interval. Paired (the
// same packings in both: the modes of one shape): the ensemble of the differences of the pairs
// where both are finite, t with n - 1 degrees of freedom. Unpaired (different shapes: their
// packings are independent): Welch's interval, sqrt(s_a^2 / n_a + s_b^2 / n_b) with the
// Welch-Satterthwaite degrees of freedom. `resolved`: the interval excludes 0.
// `replicates_needed`: the fewest replicates per condition at which the interval would exclude 0
// at the observed mean difference and scatter (0: none can say, a zero mean difference or too few
// replicates to estimate the scatter; capped at 10,000).
struct DifferenceSummary {
  bool paired = false;
  std::size_t n_a = 0, n_b = 0;  // replicates used (paired: n_a = n_b = pairs)
  double mean, ci95_low, ci95_high, dof;
  bool resolved = false;
  std::size_t replicates_needed = 0;
};
DifferenceSummary paired_difference(const std::vector<double>& a, const std::vector<double>& b);
DifferenceSummary welch_difference(const std::vector<double>& a, const std::vector<double>& b);

// Spearman's rank correlation of y with x over the pairs where both are finite (ties take their
// mean rank), with its 95 % interval by Fisher's z with the standard error sqrt(1.06 / (n - 3))
// of Fieller, Hartley & Pearson 1957 (n >= 4; below, no interval). `resolved`: the interval
// excludes 0.
struct RankCorrelation {
  std::size_t n = 0;
  double rho, ci95_low, ci95_high;
  bool resolved = false;
};
RankCorrelation spearman_correlation(const std::vector<double>& x, const std::vector<double>& y);

// t such that a Student-t variable with `dof` degrees of freedom exceeds |t| with probability
// `two_sided_p` (2.776 for p = 0.05 and 4 dof): the inverse of student_t_two_sided_p, by bisection.
double student_t_critical(double two_sided_p, double dof);

}  // namespace agglo
