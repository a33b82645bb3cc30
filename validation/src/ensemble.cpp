#include "agglo/ensemble.hpp"

#include <cmath>
#include <limits>

#include "agglo/validation.hpp"

namespace agglo {

double student_t_critical(double two_sided_p, double dof) {
  if (!(two_sided_p > 0.0 && two_sided_p < 1.0) || !(dof > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  // p(t) falls monotonically from 1 at t = 0; bracket, then bisect to round-off
  double lo = 0.0, hi = 1.0;
  while (student_t_two_sided_p(hi, dof) > two_sided_p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (student_t_two_sided_p(mid, dof) > two_sided_p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

EnsembleSummary summarize_ensemble(const std::vector<double>& values) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EnsembleSummary s{0, nan, nan, nan, nan, nan};
  double sum = 0.0;
  for (double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++s.n;
    }
  if (s.n == 0) return s;
  s.mean = sum / static_cast<double>(s.n);
  if (s.n == 1) return s;
  double squares = 0.0;  // two passes: no cancellation for values far from zero
  for (double v : values)
    if (std::isfinite(v)) squares += (v - s.mean) * (v - s.mean);
  const double dof = static_cast<double>(s.n - 1);
  s.std = std::sqrt(squares / dof);
  s.sem = s.std / std::sqrt(static_cast<double>(s.n));
  const double t = student_t_critical(0.05, dof);
  s.ci95_low = s.mean - t * s.sem;
  s.ci95_high = s.mean + t * s.sem;
  return s;
}

}  // namespace agglo
