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

// t such that a Student-t variable with `dof` degrees of freedom exceeds |t| with probability
// `two_sided_p` (2.776 for p = 0.05 and 4 dof): the inverse of student_t_two_sided_p, by bisection.
double student_t_critical(double two_sided_p, double dof);

}  // namespace agglo
