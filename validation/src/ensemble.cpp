#include "agglo/ensemble.hpp"

#include <algorithm>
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

namespace {

constexpr std::size_t most_replicates = 10000;

// The fewest n >= 2 with t(dof(n)) * spread(n) < |mean|.
template <class Dof, class Spread>
std::size_t fewest_replicates(double mean, Dof dof, Spread spread) {
  if (!(std::abs(mean) > 0.0) || !std::isfinite(mean)) return 0;
  for (std::size_t n = 2; n <= most_replicates; n = n < 64 ? n + 1 : n + n / 8) {
    const double half = student_t_critical(0.05, dof(n)) * spread(n);
    if (std::isfinite(half) && half < std::abs(mean)) return n;
  }
  return 0;
}

void finish(DifferenceSummary& d, double half_width) {
  d.ci95_low = d.mean - half_width;
  d.ci95_high = d.mean + half_width;
  d.resolved = std::isfinite(half_width) && (d.ci95_low > 0.0 || d.ci95_high < 0.0);
}

}  // namespace

DifferenceSummary paired_difference(const std::vector<double>& a, const std::vector<double>& b) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> differences;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i])) differences.push_back(a[i] - b[i]);
  const EnsembleSummary e = summarize_ensemble(differences);
  DifferenceSummary d{true, e.n, e.n, e.mean, nan, nan, e.n > 1 ? static_cast<double>(e.n - 1) : nan, false, 0};
  if (e.n < 2) return d;
  finish(d, e.ci95_high - e.mean);
  if (std::isfinite(e.std))
    d.replicates_needed = fewest_replicates(
        e.mean, [](std::size_t n) { return static_cast<double>(n - 1); },
        [&](std::size_t n) { return e.std / std::sqrt(static_cast<double>(n)); });
  return d;
}

DifferenceSummary welch_difference(const std::vector<double>& a, const std::vector<double>& b) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const EnsembleSummary ea = summarize_ensemble(a), eb = summarize_ensemble(b);
  DifferenceSummary d{false, ea.n, eb.n, ea.mean - eb.mean, nan, nan, nan, false, 0};
  if (ea.n < 2 || eb.n < 2) return d;
  const double va = ea.std * ea.std, vb = eb.std * eb.std;
  // Welch-Satterthwaite: (va/na + vb/nb)^2 / ((va/na)^2/(na-1) + (vb/nb)^2/(nb-1))
  const auto welch = [&](double na, double nb, double* dof) {
    const double qa = va / na, qb = vb / nb;
    *dof = (qa + qb) * (qa + qb) / (qa * qa / (na - 1.0) + qb * qb / (nb - 1.0));
    return std::sqrt(qa + qb);
  };
  const double se = welch(static_cast<double>(ea.n), static_cast<double>(eb.n), &d.dof);
  if (!(se > 0.0)) {  // no scatter at all: the difference is what it is
    d.ci95_low = d.ci95_high = d.mean;
    d.resolved = d.mean != 0.0;
    return d;
  }
  finish(d, student_t_critical(0.05, d.dof) * se);
  d.replicates_needed = fewest_replicates(
      d.mean,
      [&](std::size_t n) {
        double dof = 0.0;
        (void)welch(static_cast<double>(n), static_cast<double>(n), &dof);
        return dof;
      },
      [&](std::size_t n) {
        double dof = 0.0;
        return welch(static_cast<double>(n), static_cast<double>(n), &dof);
      });
  return d;
}

namespace {

// Ranks 1...n, ties at their mean rank.
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    const double mean_rank = 0.5 * static_cast<double>(i + j) + 1.0;
    for (std::size_t k = i; k <= j; ++k) r[order[k]] = mean_rank;
    i = j + 1;
  }
  return r;
}

}  // namespace

RankCorrelation spearman_correlation(const std::vector<double>& x, const std::vector<double>& y) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> xs, ys;
  for (std::size_t i = 0; i < std::min(x.size(), y.size()); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i])) {
      xs.push_back(x[i]);
      ys.push_back(y[i]);
    }
  RankCorrelation c{xs.size(), nan, nan, nan, false};
  if (c.n < 2) return c;
  const std::vector<double> rx = ranks(xs), ry = ranks(ys);
  const double mean = 0.5 * static_cast<double>(c.n + 1);  // of the ranks, ties or not
  double sxy = 0.0, sxx = 0.0, syy = 0.0;
  for (std::size_t i = 0; i < c.n; ++i) {
    sxy += (rx[i] - mean) * (ry[i] - mean);
    sxx += (rx[i] - mean) * (rx[i] - mean);
    syy += (ry[i] - mean) * (ry[i] - mean);
  }
  if (!(sxx > 0.0 && syy > 0.0)) return c;  // one of them constant: no correlation to speak of
  c.rho = sxy / std::sqrt(sxx * syy);
  if (c.n < 4) return c;
  const double z = std::atanh(std::clamp(c.rho, -1.0 + 1e-15, 1.0 - 1e-15));
  const double half = 1.959963984540054 * std::sqrt(1.06 / static_cast<double>(c.n - 3));
  c.ci95_low = std::tanh(z - half);
  c.ci95_high = std::tanh(z + half);
  c.resolved = c.ci95_low > 0.0 || c.ci95_high < 0.0;
  return c;
}

}  // namespace agglo
