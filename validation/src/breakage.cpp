#include "agglo/breakage.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "agglo/ensemble.hpp"

namespace agglo {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

struct Points {
  std::vector<double> e, t;
};

// Residual sum of squares of t = (p / b) (1 - exp(-b E)): the curve by its initial slope p = A b,
// which stays finite along the ridge where A and b are not identifiable.
double rss_slope(const Points& d, double p, double b) {
  double s = 0.0;
  for (std::size_t i = 0; i < d.e.size(); ++i) {
    const double g = b > 0.0 ? -std::expm1(-b * d.e[i]) / b : d.e[i];
    const double r = d.t[i] - p * g;
    s += r * r;
  }
  return s;
}

// (argument, value) of the minimum of `cost` over [a, b]: a grid of `grid` intervals, then golden
// sections between the grid points beside its best one (the profiles here are unimodal there).
std::pair<double, double> grid_golden_minimum(const std::function<double(double)>& cost, double a, double b, int grid) {
  const auto at = [&](int k) { return a + (b - a) * k / grid; };
  int best = 0;
  double best_value = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= grid; ++k) {
    const double v = cost(at(k));
    if (v < best_value) best_value = v, best = k;
  }
  double lo = at(std::max(0, best - 1)), hi = at(std::min(grid, best + 1));
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
  double f1 = cost(x1), f2 = cost(x2);
  for (int i = 0; i < 80; ++i) {
    if (f1 < f2) hi = x2, x2 = x1, f2 = f1, x1 = hi - phi * (hi - lo), f1 = cost(x1);
    else lo = x1, x1 = x2, f1 = f2, x2 = lo + phi * (hi - lo), f2 = cost(x2);
  }
  if (std::min(f1, f2) < best_value) return f1 < f2 ? std::pair{x1, f1} : std::pair{x2, f2};
  return {at(best), best_value};
}

// min over ln b in [lo, hi] of f(b)
double minimize_over_b(const std::function<double(double)>& f, double lo, double hi, double* arg = nullptr) {
  const auto [ln_b, value] = grid_golden_minimum([&](double u) { return f(std::exp(u)); }, lo, hi, 160);
  if (arg) *arg = std::exp(ln_b);
  return value;
}

// The bound of a profile on one side of its best value `x0`: where profile(x) crosses `level`,
// by doubling the distance from x0 (multiplicatively, the parameters being positive) up to a
// factor `reach`, then bisection; NaN where the profile stays below the level that far.
double profile_bound(const std::function<double(double)>& profile, double x0, double level, bool upper, double reach) {
  double inside = x0, outside = nan;
  for (double f = 2.0; f <= reach; f *= 2.0) {
    const double x = upper ? x0 * f : x0 / f;
    if (profile(x) > level) {
      outside = x;
      break;
    }
    inside = x;
  }
  if (std::isnan(outside)) return nan;
  for (int i = 0; i < 100 && std::abs(outside - inside) > 1e-12 * x0; ++i) {
    const double mid = std::sqrt(inside * outside);
    (profile(mid) > level ? outside : inside) = mid;
  }
  return std::sqrt(inside * outside);
}

}  // namespace

double specific_impact_energy_kwh_per_t(double velocity) { return 0.5 * velocity * velocity / 3600.0; }

JkFit fit_jk_drop_weight(const std::vector<double>& ecs, const std::vector<double>& t10) {
  JkFit fit{0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, false};
  Points d;
  for (std::size_t i = 0; i < ecs.size() && i < t10.size(); ++i)
    if (std::isfinite(ecs[i]) && std::isfinite(t10[i]) && ecs[i] > 0.0) {
      d.e.push_back(ecs[i]);
      d.t.push_back(t10[i]);
    }
  fit.n = d.e.size();
  const auto [e_min, e_max] = std::minmax_element(d.e.begin(), d.e.end());
  // no breakage finer than a tenth in any run: nothing to fit (every A b = 0 curve fits it)
  const bool any_breakage = std::any_of(d.t.begin(), d.t.end(), [](double t) { return t > 0.0; });
  if (fit.n < 3 || *e_min == *e_max || !any_breakage) return fit;
  // b from a thousandth of the curve's bend over the largest energy to a thousand bends within the
  // smallest: beyond, the curve is its linear or its plateau limit to round-off
  const double lo = std::log(1e-3 / *e_max), hi = std::log(1e3 / *e_min);
  // the best slope p for a given b is linear least squares: p = sum(t g) / sum(g g)
  const auto best_slope = [&](double b) {
    double tg = 0.0, gg = 0.0;
    for (std::size_t i = 0; i < d.e.size(); ++i) {
      const double g = -std::expm1(-b * d.e[i]) / b;
      tg += d.t[i] * g;
      gg += g * g;
    }
    return tg / gg;
  };
  const auto profile_b = [&](double b) { return rss_slope(d, best_slope(b), b); };
  double b_hat = nan;
  const double s_min = minimize_over_b(profile_b, lo, hi, &b_hat);
  const double p_hat = best_slope(b_hat);
  const double dof = static_cast<double>(fit.n - 2);
  const double t = student_t_critical(0.05, dof);
  const double level = s_min * (1.0 + t * t / dof);
  fit.b = b_hat;
  fit.Ab = p_hat;
  fit.A = p_hat / b_hat;
  fit.residual_std = std::sqrt(s_min / dof);
  // The two limits of the curve: b -> 0, the line t = A b E through the origin (A -> infinity at
  // fixed A b), and b -> infinity, the plateau t = A. Where a limit fits within the level, the
  // parameters that run off in it are unbounded on that side.
  double te = 0.0, ee = 0.0, mean = 0.0;
  for (std::size_t i = 0; i < d.e.size(); ++i) {
    te += d.t[i] * d.e[i];
    ee += d.e[i] * d.e[i];
    mean += d.t[i] / static_cast<double>(fit.n);
  }
  double s_line = 0.0, s_plateau = 0.0;
  for (std::size_t i = 0; i < d.e.size(); ++i) {
    s_line += (d.t[i] - te / ee * d.e[i]) * (d.t[i] - te / ee * d.e[i]);
    s_plateau += (d.t[i] - mean) * (d.t[i] - mean);
  }
  const bool line_fits = s_line <= level, plateau_fits = s_plateau <= level;
  const double reach = 1e6;
  fit.b_low = line_fits ? nan : profile_bound(profile_b, b_hat, level, false, reach);
  fit.b_high = plateau_fits ? nan : profile_bound(profile_b, b_hat, level, true, reach);
  // A: for each A the best b (p = A b); Ab: for each p the best b
  const auto profile_A = [&](double a) { return minimize_over_b([&](double b) { return rss_slope(d, a * b, b); }, lo, hi); };
  const auto profile_p = [&](double p) { return minimize_over_b([&](double b) { return rss_slope(d, p, b); }, lo, hi); };
  if (fit.A > 0.0) {
    fit.A_low = profile_bound(profile_A, fit.A, level, false, reach);
    fit.A_high = line_fits ? nan : profile_bound(profile_A, fit.A, level, true, reach);
  }
  if (fit.Ab > 0.0) {
    fit.Ab_low = profile_bound(profile_p, fit.Ab, level, false, reach);
    fit.Ab_high = plateau_fits ? nan : profile_bound(profile_p, fit.Ab, level, true, reach);
  }
  fit.identifiable = std::isfinite(fit.A_low) && std::isfinite(fit.A_high) && std::isfinite(fit.b_low) &&
                     std::isfinite(fit.b_high);
  // A best fit at an end of b's range is that limit itself, and its numbers the range's, not the
  // data's: at the line's end A and b are no values (only A b is), at the plateau's b and A b
  const double edge = 1e-6 * (hi - lo);
  if (std::log(b_hat) <= lo + edge) fit.A = fit.b = nan;
  if (std::log(b_hat) >= hi - edge) fit.b = fit.Ab = nan;
  return fit;
}

namespace {

// Trials at one (x, W, k), counted: the binomial log-likelihood needs only the counts.
struct TrialGroup {
  double a0;  // k x W
  double k;   // impacts
  double broken, intact;
};

// The log-likelihood of the groups at (f, theta), theta = x W_min: a broken trial adds
// ln S = ln(1 - exp(-f a)), an unbroken one ln(1 - S) = -f a, with a = k (x W - theta)+.
double vp_log_likelihood(const std::vector<TrialGroup>& t, double f, double theta) {
  double ll = 0.0;
  for (const auto& g : t) {
    const double a = std::max(0.0, g.a0 - g.k * theta);
    if (g.broken > 0.0) ll += a > 0.0 ? g.broken * std::log(-std::expm1(-f * a)) : -std::numeric_limits<double>::infinity();
    ll -= g.intact * f * a;
  }
  return ll;
}

// (argument, value) of the maximum of g over [a, b]
std::pair<double, double> maximize_linear(const std::function<double(double)>& g, double a, double b) {
  const auto [arg, cost] = grid_golden_minimum([&](double x) { return -g(x); }, a, b, 200);
  return {arg, -cost};
}

// max over ln f in [lo, hi] (the log-likelihood is concave in f: a grid and golden sections do)
double vp_best_over_f(const std::vector<TrialGroup>& t, double theta, double lo, double hi, double* f_arg = nullptr) {
  const auto neg = [&](double f) { return -vp_log_likelihood(t, f, theta); };
  return -minimize_over_b(neg, lo, hi, f_arg);
}

}  // namespace

VogelPeukertFit fit_vogel_peukert(const std::vector<BreakageTrial>& trials) {
  VogelPeukertFit fit{0, 0, nan, nan, nan, nan, nan, nan, nan, false};
  std::vector<TrialGroup> t;
  double theta_max = std::numeric_limits<double>::infinity(), a_min = std::numeric_limits<double>::infinity(), a_max = 0.0;
  for (const auto& x : trials) {
    if (!(std::isfinite(x.size) && std::isfinite(x.energy) && std::isfinite(x.impacts) && x.size > 0.0 &&
          x.energy >= 0.0 && x.impacts > 0.0))
      continue;
    ++fit.trials;
    fit.broken += x.broken;
    const double xw = x.size * x.energy;
    if (x.broken) theta_max = std::min(theta_max, xw);
    if (xw > 0.0) {
      a_min = std::min(a_min, x.impacts * xw);
      a_max = std::max(a_max, x.impacts * xw);
    }
    // a = k (x W - theta): the group is its k x W and its k
    const double a0 = x.impacts * xw;
    auto g = std::find_if(t.begin(), t.end(), [&](const TrialGroup& y) { return y.a0 == a0 && y.k == x.impacts; });
    if (g == t.end()) g = t.insert(t.end(), TrialGroup{a0, x.impacts, 0.0, 0.0});
    (x.broken ? g->broken : g->intact) += 1.0;
  }
  // nothing broken or everything broken: the likelihood rises without bound toward f = 0 or infinity
  if (fit.trials < 3 || fit.broken == 0 || fit.broken == fit.trials || !(theta_max > 0.0)) return fit;
  // f over a range wide enough that f a spans 1e-6 ... 1e6 over the trials' a = k x W
  const double lo = std::log(1e-6 / a_max), hi = std::log(1e6 / a_min);
  // theta in [0, theta_max): the profile over theta (the best f for each theta)
  const auto profile_theta = [&](double theta) { return vp_best_over_f(t, theta, lo, hi); };
  const auto [best_theta, best_ll] = maximize_linear(profile_theta, 0.0, theta_max * (1.0 - 1e-12));
  double f_hat = nan;
  vp_best_over_f(t, best_theta, lo, hi, &f_hat);
  fit.f_mat = f_hat;
  fit.x_w_min = best_theta;
  fit.log_likelihood = best_ll;
  const double level = best_ll - 0.5 * 3.841458820694124;  // chi^2_{1, 0.95} / 2
  // theta's bounds: bisection between the best and the ends of its range, where the profile
  // crosses the level; an end still within the level leaves that side unbounded (theta = 0 is a
  // physical end: no threshold is a bounded answer, the bound 0)
  const auto theta_bound = [&](double end) {
    if (profile_theta(end) >= level) return end == 0.0 ? 0.0 : nan;
    double inside = best_theta, outside = end;
    for (int i = 0; i < 100; ++i) {
      const double mid = 0.5 * (inside + outside);
      (profile_theta(mid) >= level ? inside : outside) = mid;
    }
    return 0.5 * (inside + outside);
  };
  fit.x_w_min_low = theta_bound(0.0);
  fit.x_w_min_high = theta_bound(theta_max * (1.0 - 1e-9));
  // f's bounds: the profile over f (the best theta for each f), by doubling and bisection
  const auto profile_f = [&](double f) {
    return -maximize_linear([&](double theta) { return vp_log_likelihood(t, f, theta); }, 0.0,
                            theta_max * (1.0 - 1e-12))
                .second;  // as a cost for profile_bound
  };
  fit.f_mat_low = profile_bound(profile_f, f_hat, -level, false, 1e6);
  fit.f_mat_high = profile_bound(profile_f, f_hat, -level, true, 1e6);
  fit.identifiable = std::isfinite(fit.f_mat_low) && std::isfinite(fit.f_mat_high) && std::isfinite(fit.x_w_min_low) &&
                     std::isfinite(fit.x_w_min_high);
  return fit;
}

}  // namespace agglo
