#include "agglo/validation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>
#include <sstream>

#include "agglo/strength.hpp"
#include "agglo/types.hpp"

namespace agglo {

// ---------------------------------------------------------------- statistics

namespace {
// Continued fraction of the incomplete beta (Numerical Recipes, betacf; modified Lentz).
double beta_fraction(double a, double b, double x) {
  const double tiny = 1e-300, eps = 1e-14;
  double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::abs(d) < tiny) d = tiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 300; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((a - 1.0 + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + 1.0 + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < eps) break;
  }
  return h;
}
}  // namespace

double incomplete_beta(double a, double b, double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  const double ln_front = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  if (x < (a + 1.0) / (a + b + 2.0)) return std::exp(ln_front) * beta_fraction(a, b, x) / a;
  return 1.0 - std::exp(ln_front) * beta_fraction(b, a, 1.0 - x) / b;
}

double student_t_two_sided_p(double t, double dof) {
  if (!(dof > 0.0) || !std::isfinite(t)) return std::isfinite(t) ? 1.0 : 0.0;
  return incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t));
}

double f_upper_p(double f, double d1, double d2) {
  if (!(f > 0.0)) return 1.0;
  if (!std::isfinite(f)) return 0.0;
  return incomplete_beta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f));
}

// ---------------------------------------------------------------- extensions

std::vector<Extension> standard_extensions(double base_bond_friction_angle) {
  std::vector<Extension> e;
  {
    Extension x;
    x.name = "weibull";
    x.cause = "bond-strength heterogeneity (Weibull bond strengths): scatter between specimens and a size effect";
    x.parameter = "weibull_modulus m";
    x.unit = "1";
    // scan variable 1/m: 0 is the base model (every bond at the mean)
    x.sets = [](double inv_m) {
      return Overrides{{"material.bond.strength_distribution", "weibull"},
                       {"material.bond.weibull_modulus", format_double(1.0 / inv_m)}};
    };
    x.physical = [](double inv_m) { return inv_m > 0 ? 1.0 / inv_m : std::numeric_limits<double>::infinity(); };
    x.grid = {1.0 / 20, 1.0 / 8, 1.0 / 4, 1.0 / 2.5};
    x.linked_tests = {"size_trend", "scatter"};
    e.push_back(x);
  }
  {
    Extension x;
    x.name = "rate";
    x.cause = "strain-rate-dependent bond strength: strength rising with the loading rate";
    x.parameter = "rate_coefficient C";
    x.unit = "1 per decade";
    x.sets = [](double c) { return Overrides{{"material.bond.rate_coefficient", format_double(c)}}; };
    x.physical = [](double c) { return c; };
    x.grid = {0.05, 0.15, 0.4};
    x.linked_tests = {"rate_trend"};
    e.push_back(x);
  }
  {
    Extension x;
    x.name = "rolling";
    x.cause = "compressive-to-tensile strength ratio too low: rolling resistance at unbonded contacts (Ding & Zhang 2014)";
    x.parameter = "rolling_friction mu_r";
    x.unit = "1";
    x.sets = [](double mu) { return Overrides{{"material.contact.rolling_friction", format_double(mu)}}; };
    x.physical = [](double mu) { return mu; };
    x.grid = {0.3, 1.0, 3.0};
    x.linked_tests = {"compression_tension"};
    e.push_back(x);
  }
  {
    // The Mohr-Coulomb shear strength of the bonds, c-bar - sigma-bar tan(phi-bar) (PFC5's
    // parallel bond and flat joint): a steeper envelope weakens bonds pulled apart and
    // strengthens compressed ones, so it lowers the tensile strength more than the UCS
    // (docs/validation.md). Scan variable: the rise of tan(phi-bar) over the base material's.
    Extension x;
    x.name = "bond_friction";
    x.cause = "compressive-to-tensile strength ratio too low: the bonds' Mohr-Coulomb shear strength c - sigma tan(phi) "
              "too flat (a higher bond friction angle; PFC5 parallel bond)";
    x.parameter = "bond friction_angle phi-bar (degrees)";
    x.unit = "degree";
    const double base_tan = std::tan(base_bond_friction_angle * pi / 180.0);
    auto angle = [base_tan](double dt) { return std::atan(base_tan + dt) * 180.0 / pi; };
    x.sets = [angle](double dt) { return Overrides{{"material.bond.friction_angle", format_double(angle(dt))}}; };
    x.physical = angle;
    x.grid = {0.4, 1.0, 2.0};  // from 28 degrees: 42, 57, 68 degrees
    x.linked_tests = {"compression_tension"};
    e.push_back(x);
  }
  return e;
}

namespace {

bool absolute_quantity(const std::string& q) {
  const QuantityInfo* info = find_quantity(q);
  return info != nullptr && info->absolute;
}

double simulated_value(const std::string& quantity, const SimOutcome& o) {
  auto get = [&](const std::string& k) {
    auto it = o.values.find(k);
    return it == o.values.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
  };
  if (quantity == "mass_fraction_broken") return 1.0 - get("largest_fragment_mass_fraction");
  if (quantity == "broken") {
    const double l = get("largest_fragment_mass_fraction");
    return std::isnan(l) ? l : (l < 0.8 ? 1.0 : 0.0);
  }
  return get(find_quantity(quantity)->summary_key);
}

struct Stats {
  double mean = 0, std = 0;
  int n = 0;
};
Stats stats(const std::vector<double>& v) {
  Stats s;
  for (double x : v)
    if (std::isfinite(x)) {
      s.mean += x;
      ++s.n;
    }
  if (s.n == 0) return s;
  s.mean /= s.n;
  if (s.n > 1) {
    double ss = 0;
    for (double x : v)
      if (std::isfinite(x)) ss += (x - s.mean) * (x - s.mean);
    s.std = std::sqrt(ss / (s.n - 1));
  }
  return s;
}

// What a scatter is pooled over: one quantity of one kind of test (a disc's Brazilian strength
// scatters several times as much as a cylinder's direct tensile strength: pooled together, the
// disc's scatter blurred every direct tension point).
std::string scatter_key(const std::string& quantity, const Conditions& c) { return quantity + " " + c.test; }

// Simulated mean and pooled relative scatter of every (condition, quantity) at one scan node.
struct NodePrediction {
  std::vector<std::map<std::string, Stats>> per_condition;
  std::map<std::string, double> pooled_rel_var;  // per scatter_key (quantity and test kind)
  std::map<std::string, int> pooled_dof;  // per scatter_key: the packings' degrees of freedom
  std::vector<std::map<std::string, double>> context;  // condition: strain_rate, velocity, diameter
};

// Which packing a condition's seed simulates: the analysis packs each specimen geometry once per
// seed, and the conditions that differ only in rate, velocity or impact mode (or test kind, for a
// cylinder pulled apart and one crushed) reuse it. Their scatters between seeds are then the
// same packings' again: they pool into the variance, but not into its degrees of freedom.
std::string packing_of(const Conditions& c) {
  if (c.test == "impact") return "impact " + c.shape + " " + format_double(c.size);
  return (c.test == "brazilian" ? "disc " : "cylinder ") + format_double(c.size);
}

NodePrediction predict_node(const std::vector<ConditionGroup>& groups, const std::vector<SimOutcome>& outcomes,
                            std::size_t offset, std::size_t seeds) {
  NodePrediction p;
  p.per_condition.resize(groups.size());
  p.context.resize(groups.size());
  std::map<std::string, double> ss;
  std::map<std::string, int> pooled_n;  // scatter key -> sum (n - 1): the variance's divisor
  std::map<std::string, std::map<std::string, int>> dof_by_packing;  // scatter key -> packing -> dof
  for (std::size_t c = 0; c < groups.size(); ++c) {
    for (const auto& [q, vals] : groups[c].values) {
      std::vector<double> v;
      for (std::size_t s = 0; s < seeds; ++s) {
        const SimOutcome& o = outcomes[offset + c * seeds + s];
        if (o.ok) v.push_back(simulated_value(q, o));
      }
      const Stats st = stats(v);
      p.per_condition[c][q] = st;
      if (st.n > 1) {
        const double ref = absolute_quantity(q) ? 1.0 : st.mean;
        if (ref > 0) {
          const std::string key = scatter_key(q, groups[c].conditions);
          ss[key] += (st.n - 1) * (st.std / ref) * (st.std / ref);
          pooled_n[key] += st.n - 1;
          int& d = dof_by_packing[key][packing_of(groups[c].conditions)];
          d = std::max(d, st.n - 1);
        }
      }
    }
    for (std::size_t s = 0; s < seeds; ++s) {
      const SimOutcome& o = outcomes[offset + c * seeds + s];
      if (!o.ok) continue;
      for (const char* k : {"strain_rate", "velocity", "diameter", "original_diameter"}) {
        auto it = o.values.find(k);
        if (it != o.values.end()) p.context[c][k] = it->second;
      }
      break;
    }
    // where the lab specimens failed, averaged over the seeds (see LabResult)
    double near = 0.0;
    int with_near = 0;
    for (std::size_t s = 0; s < seeds; ++s) {
      const SimOutcome& o = outcomes[offset + c * seeds + s];
      auto it = o.values.find("peak_cracks_near_platens");
      if (!o.ok || it == o.values.end()) continue;
      near += it->second;
      ++with_near;
    }
    if (with_near > 0) p.context[c]["peak_cracks_near_platens"] = near / with_near;
  }
  // the variance is pooled over every condition; its degrees of freedom are the packings'
  for (const auto& [key, v] : ss) {
    p.pooled_rel_var[key] = pooled_n[key] > 0 ? v / pooled_n[key] : 0.0;
    int& d = p.pooled_dof[key];
    for (const auto& [packing, n] : dof_by_packing[key]) d += n;
  }
  return p;
}

// The measured side of each point, fixed for a data set.
struct MeasuredPoint {
  std::size_t condition;
  std::string quantity;
  double mean, std;
  int n;
  std::string scatter;  // scatter_key
};

std::vector<MeasuredPoint> measured_points(const std::vector<ConditionGroup>& groups) {
  std::vector<MeasuredPoint> out;
  for (std::size_t c = 0; c < groups.size(); ++c)
    for (const auto& [q, vals] : groups[c].values) {
      const Stats s = stats(vals);
      if (s.n > 0) out.push_back({c, q, s.mean, s.std, s.n, scatter_key(q, groups[c].conditions)});
    }
  return out;
}

// Pooled relative variance of the measured repeats per quantity (conditions with >= 2 repeats).
std::map<std::string, std::pair<double, int>> measured_pooled(const std::vector<MeasuredPoint>& m) {
  std::map<std::string, std::pair<double, int>> out;
  for (const auto& p : m) {
    if (p.n < 2) continue;
    const double ref = absolute_quantity(p.quantity) ? 1.0 : p.mean;
    if (!(ref > 0)) continue;
    out[p.scatter].first += (p.n - 1) * (p.std / ref) * (p.std / ref);
    out[p.scatter].second += p.n - 1;
  }
  for (auto& [q, v] : out) v.first /= v.second;
  return out;
}

// A prediction for one point: mean and the relative (or absolute) scatter of one simulation.
struct PointPrediction {
  double mean = std::numeric_limits<double>::quiet_NaN();
  double scatter = 0.0;  // relative std per simulation (absolute for absolute quantities)
  int seeds = 0;
  int scatter_dof = 0;   // degrees of freedom of `scatter` (the fewer of the two nodes')
};

Point make_point(const MeasuredPoint& m, const PointPrediction& pr,
                 const std::map<std::string, std::pair<double, int>>& pooled, double noise) {
  Point p;
  p.condition = m.condition;
  p.quantity = m.quantity;
  p.measured = m.mean;
  p.measured_std = m.std;
  p.repeats = m.n;
  p.simulated = pr.mean;
  p.seeds = pr.seeds;
  const bool absolute = absolute_quantity(m.quantity);
  p.simulated_std = absolute ? pr.scatter : pr.scatter * pr.mean;
  // the scatter of one measurement, relative: the repeats' own, else the pooled one of this
  // quantity, else the model's plus the stated measurement noise
  // (pooled over the conditions: two or three repeats alone say little about a scatter)
  double meas_rel_var;
  if (pooled.count(m.scatter)) {
    meas_rel_var = pooled.at(m.scatter).first;
  } else {
    meas_rel_var = pr.scatter * pr.scatter + noise * noise;
  }
  const double sim_var = pr.seeds > 0 ? pr.scatter * pr.scatter / pr.seeds : 0.0;
  if (absolute) {
    p.residual = m.mean - pr.mean;
  } else {
    p.residual = (m.mean > 0 && pr.mean > 0) ? std::log(m.mean / pr.mean) : std::numeric_limits<double>::quiet_NaN();
  }
  p.uncertainty = std::max(1e-3, std::sqrt(meas_rel_var / m.n + sim_var));
  p.model_uncertainty = std::min(p.uncertainty, std::sqrt(sim_var));
  return p;
}

// The negative log-likelihood (x2, constants dropped) of one point's mean.
double point_objective(const Point& p) {
  if (!std::isfinite(p.residual)) return 0.0;
  return (p.residual / p.uncertainty) * (p.residual / p.uncertainty) + 2.0 * std::log(p.uncertainty);
}

// The negative log-likelihood (x2, constants dropped) of the measured scatter of one quantity:
// the repeats' relative variance s^2 pooled over the conditions (d1 degrees of freedom) against
// the model's sigma^2 plus the stated noise. The model's variance is itself estimated, from its
// seeds (d2 degrees of freedom, its packings'), so s^2 is sigma^2 times an F(d1, d2) variate,
// whose likelihood as a function of sigma^2 is, up to constants,
// d1 ln sigma^2 + (d1 + d2) ln(1 + d1 s^2 / (d2 sigma^2)); the chi^2 form d1 (s^2 / sigma^2 +
// ln sigma^2) as d2 grows. (Issue 19: with the chi^2 form, once per condition, a variance from
// three seeds was taken as known four times over: its noise from node to node made the
// objective jump by tens and outweighed the means; a hidden rolling resistance of 2 was fitted
// at 0.24, a hidden rate coefficient of 0.3 at 0.)
double scatter_objective(double measured_var, int d1, double model_var, int d2, double noise) {
  if (d1 <= 0) return 0.0;
  const double pred = std::max(1e-8, model_var + noise * noise);
  if (d2 <= 0) return d1 * (measured_var / pred + std::log(pred));
  return d1 * std::log(pred) + (d1 + d2) * std::log1p(d1 * measured_var / (d2 * pred));
}

// The prediction at scan value x by piecewise-linear interpolation between the nodes (log of
// the mean for log quantities, the relative scatter linearly).
PointPrediction interpolate(const std::vector<double>& nodes, const std::vector<NodePrediction>& preds,
                            const MeasuredPoint& m, double x) {
  const std::size_t condition = m.condition;
  const std::string& q = m.quantity;
  std::size_t k = 0;
  while (k + 2 < nodes.size() && x > nodes[k + 1]) ++k;
  const double x0 = nodes[k], x1 = nodes.size() > 1 ? nodes[k + 1] : nodes[k];
  const double t = x1 > x0 ? std::clamp((x - x0) / (x1 - x0), 0.0, 1.0) : 0.0;
  const Stats& a = preds[k].per_condition[condition].at(q);
  const Stats& b = preds[nodes.size() > 1 ? k + 1 : k].per_condition[condition].at(q);
  PointPrediction p;
  p.seeds = std::min(a.n, b.n);
  if (a.n == 0 || b.n == 0) return p;
  if (absolute_quantity(q) || !(a.mean > 0 && b.mean > 0))
    p.mean = (1 - t) * a.mean + t * b.mean;
  else
    p.mean = std::exp((1 - t) * std::log(a.mean) + t * std::log(b.mean));
  auto pooled = [&](const NodePrediction& n) {
    auto it = n.pooled_rel_var.find(m.scatter);
    return it == n.pooled_rel_var.end() ? 0.0 : it->second;
  };
  p.scatter = std::sqrt(std::max(0.0, (1 - t) * pooled(preds[k]) + t * pooled(preds[nodes.size() > 1 ? k + 1 : k])));
  auto dof = [&](const NodePrediction& n) {
    auto it = n.pooled_dof.find(m.scatter);
    return it == n.pooled_dof.end() ? 0 : it->second;
  };
  p.scatter_dof = std::min(dof(preds[k]), dof(preds[nodes.size() > 1 ? k + 1 : k]));
  return p;
}

double rms(const std::vector<double>& r) {
  double s = 0;
  int n = 0;
  for (double x : r)
    if (std::isfinite(x)) {
      s += x * x;
      ++n;
    }
  return n ? std::sqrt(s / n) : 0.0;
}

// Bootstrap std of rms(a) - rms(b) over paired points (deterministic keyed draws).
double bootstrap_gain_std(const std::vector<double>& a, const std::vector<double>& b, int draws, double* std_a,
                          double* std_b) {
  const std::size_t n = a.size();
  if (n < 2) {
    *std_a = *std_b = 0;
    return 0.0;
  }
  std::vector<double> g, ea, eb;
  std::vector<double> ra(n), rb(n);
  for (int d = 0; d < draws; ++d) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto j = static_cast<std::size_t>(uniform_open01(mix64(0xb007ULL + static_cast<std::uint64_t>(d) * 7919ULL + i)) * static_cast<double>(n)) % n;
      ra[i] = a[j];
      rb[i] = b[j];
    }
    ea.push_back(rms(ra));
    eb.push_back(rms(rb));
    g.push_back(ea.back() - eb.back());
  }
  *std_a = stats(ea).std;
  *std_b = stats(eb).std;
  return stats(g).std;
}

// z with P(Z > z) = p for a standard normal Z (bisection on erfc; |error| < 1e-12).
double normal_quantile_upper(double p) {
  double lo = -40.0, hi = 40.0;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Weighted least-squares slope of r on x, with its standard error inflated by the reduced chi2
// when the points scatter more than their uncertainties say.
struct Slope {
  bool ok = false;
  double slope = 0, se = 0, dof = 0;
};
Slope weighted_slope(const std::vector<double>& x, const std::vector<double>& r, const std::vector<double>& u) {
  Slope s;
  const std::size_t n = x.size();
  std::set<double> distinct(x.begin(), x.end());
  if (n < 3 || distinct.size() < 2) return s;
  double sw = 0, sx = 0, sr = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = 1 / (u[i] * u[i]);
    sw += w;
    sx += w * x[i];
    sr += w * r[i];
  }
  const double xm = sx / sw, rm = sr / sw;
  double sxx = 0, sxr = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = 1 / (u[i] * u[i]);
    sxx += w * (x[i] - xm) * (x[i] - xm);
    sxr += w * (x[i] - xm) * (r[i] - rm);
  }
  if (!(sxx > 0)) return s;
  s.slope = sxr / sxx;
  double chi2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = (r[i] - rm - s.slope * (x[i] - xm)) / u[i];
    chi2 += e * e;
  }
  s.dof = static_cast<double>(n) - 2;
  // the uncertainties come from the pooled repeats and seeds; the points' own scatter about the
  // line widens the error only where there are enough points to say so
  const double inflate = s.dof >= 3 ? std::max(1.0, chi2 / s.dof) : 1.0;
  s.se = std::sqrt(inflate / sxx);
  s.ok = true;
  return s;
}

// Weighted mean and its standard error (inflated by the reduced chi2).
std::pair<double, double> weighted_mean(const std::vector<double>& r, const std::vector<double>& u) {
  double sw = 0, sr = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    sw += 1 / (u[i] * u[i]);
    sr += r[i] / (u[i] * u[i]);
  }
  const double m = sr / sw;
  double chi2 = 0;
  for (std::size_t i = 0; i < r.size(); ++i) chi2 += (r[i] - m) * (r[i] - m) / (u[i] * u[i]);
  const double inflate = r.size() >= 4 ? std::max(1.0, chi2 / (static_cast<double>(r.size()) - 1)) : 1.0;
  return {m, std::sqrt(inflate / sw)};
}

}  // namespace

WeightedLevel weighted_level(const std::vector<double>& r, const std::vector<double>& u,
                             const std::vector<double>& shared, const std::vector<std::string>& packing) {
  double sw = 0, sr = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    sw += 1 / (u[i] * u[i]);
    sr += r[i] / (u[i] * u[i]);
  }
  WeightedLevel l;
  l.mean = sr / sw;
  double chi2 = 0, independent = 0;
  std::map<std::string, double> common;  // per packing: sum of w shared
  for (std::size_t i = 0; i < r.size(); ++i) {
    const double w = 1 / (u[i] * u[i]);
    chi2 += (r[i] - l.mean) * (r[i] - l.mean) * w;
    independent += w * w * std::max(0.0, u[i] * u[i] - shared[i] * shared[i]);
    common[packing[i]] += w * shared[i];
  }
  double correlated = 0;
  for (const auto& [key, c] : common) correlated += c * c;
  const double inflate = r.size() >= 4 ? std::max(1.0, chi2 / (static_cast<double>(r.size()) - 1)) : 1.0;
  l.se = std::sqrt((inflate * independent + correlated) / (sw * sw));
  return l;
}

namespace {

std::string fmt(double v, int digits = 3) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

std::vector<CauseTest> cause_tests(const std::vector<Point>& pts, const std::vector<MeasuredPoint>& mp,
                                   const NodePrediction& base, const std::vector<ConditionGroup>& groups,
                                   double noise) {
  std::vector<CauseTest> tests;
  // degrees of freedom of the uncertainties: the repeats' and the seeds' (pure error), at least
  // those of the points themselves
  double pure_dof = 0;
  for (const auto& m : mp) pure_dof += std::max(0, m.n - 1);
  for (const auto& [q, d] : base.pooled_dof) pure_dof += d;
  auto dof_or = [&](double points_dof) { return std::max(1.0, std::max(pure_dof, points_dof)); };
  // strength-like quantities (log residuals)
  auto usable = [&](const Point& p) { return std::isfinite(p.residual) && !absolute_quantity(p.quantity); };
  {
    CauseTest t;
    t.name = "level";
    t.description = "overall bias: all measured values above or below the simulated ones (a calibration offset)";
    std::vector<double> r, u, shared;
    std::vector<std::string> packing;
    for (const auto& p : pts)
      if (usable(p)) {
        r.push_back(p.residual);
        u.push_back(p.uncertainty);
        shared.push_back(p.model_uncertainty);
        packing.push_back(packing_of(groups[p.condition].conditions));
      }
    if (r.size() >= 1) {
      // the conditions that reuse a specimen's packings share the model's offset there
      const auto [m, se] = weighted_level(r, u, shared, packing);
      t.applicable = true;
      t.effect = m;
      t.effect_error = se;
      t.statistic = m / se;
      t.p_value = student_t_two_sided_p(t.statistic, dof_or(static_cast<double>(r.size()) - 1));
    } else {
      t.why_not = "no strength-like measured value";
    }
    tests.push_back(t);
  }
  // trends: the quantity with the most distinct values of the variable. A quantity compared by its
  // difference (the damage ratio of impacts) trends too: its residuals are differences, and the
  // slope is theirs per decade (impact data hold no strength, and would otherwise have no test)
  auto trend = [&](const std::string& name, const std::string& what, const std::vector<std::string>& keys,
                   const std::string& extension) {
    CauseTest t;
    t.name = name;
    t.description = what;
    t.extension = extension;
    std::map<std::string, std::vector<std::size_t>> by_q;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (std::isfinite(pts[i].residual)) by_q[pts[i].quantity].push_back(i);
    std::string best;
    std::size_t best_distinct = 0;
    std::map<std::string, std::vector<double>> xs;
    for (const auto& [q, idx] : by_q) {
      std::vector<double> x;
      std::set<double> d;
      for (std::size_t i : idx) {
        double v = std::numeric_limits<double>::quiet_NaN();
        for (const auto& k : keys) {
          auto it = base.context[pts[i].condition].find(k);
          if (it != base.context[pts[i].condition].end() && it->second > 0) {
            v = std::log10(it->second);
            break;
          }
        }
        x.push_back(v);
        if (std::isfinite(v)) d.insert(v);
      }
      xs[q] = x;
      // at a tie, a quantity compared by its log ratio before one compared by its difference
      if (d.size() > best_distinct ||
          (d.size() == best_distinct && !best.empty() && absolute_quantity(best) && !absolute_quantity(q))) {
        best_distinct = d.size();
        best = q;
      }
    }
    if (best_distinct < 3) {
      t.why_not = "fewer than 3 distinct values of the condition";
      tests.push_back(t);
      return;
    }
    std::vector<double> x, r, u;
    for (std::size_t k = 0; k < by_q[best].size(); ++k) {
      const Point& p = pts[by_q[best][k]];
      if (!std::isfinite(xs[best][k])) continue;
      x.push_back(xs[best][k]);
      r.push_back(p.residual);
      u.push_back(p.uncertainty);
    }
    const Slope s = weighted_slope(x, r, u);
    if (!s.ok) {
      t.why_not = "too few points for a slope";
      tests.push_back(t);
      return;
    }
    t.applicable = true;
    t.effect = s.slope;
    t.effect_error = s.se;
    t.statistic = s.slope / s.se;
    t.p_value = student_t_two_sided_p(t.statistic, dof_or(s.dof));
    t.description += absolute_quantity(best) ? " (slope of measured - simulated " + best + " per decade)"
                                             : " (slope of ln(measured/simulated) " + best + " per decade)";
    tests.push_back(t);
  };
  trend("rate_trend", "trend of the residuals with strain rate (laboratory) or impact velocity",
        {"strain_rate", "velocity"}, "rate");
  trend("size_trend", "trend of the residuals with specimen size", {"diameter", "original_diameter"}, "weibull");
  {
    CauseTest t;
    t.name = "scatter";
    t.description = "measured scatter between repeats larger than the model's between seeds (plus the stated noise)";
    t.extension = "weibull";
    // (the model's degrees of freedom are its packings': the seeds' scatter at two rates of one
    // specimen is the same packings' twice; a laboratory's repeats are specimens of their own)
    double meas = 0, sim = 0;
    int dm = 0, ds = 0, ds_packings = 0;
    std::map<std::string, int> packing_dof;
    for (const auto& m : mp) {
      if (m.n < 2 || absolute_quantity(m.quantity) || !(m.mean > 0)) continue;
      meas += (m.n - 1) * (m.std / m.mean) * (m.std / m.mean);
      dm += m.n - 1;
      const Stats& s = base.per_condition[m.condition].at(m.quantity);
      if (s.n > 1 && s.mean > 0) {
        sim += (s.n - 1) * ((s.std / s.mean) * (s.std / s.mean) + noise * noise);
        ds += s.n - 1;
        int& d = packing_dof[m.quantity + " " + packing_of(groups[m.condition].conditions)];
        d = std::max(d, s.n - 1);
      }
    }
    for (const auto& [key, d] : packing_dof) ds_packings += d;
    if (dm > 0 && ds > 0 && sim > 0) {
      t.applicable = true;
      const double vm = meas / dm, vs = sim / ds;
      t.effect = std::sqrt(vm / vs);
      t.statistic = vm / vs;
      t.p_value = f_upper_p(t.statistic, dm, ds_packings);
      t.description += " (ratio of the relative stds, measured CV " + fmt(std::sqrt(vm)) + " against " +
                       fmt(std::sqrt(vs)) + ")";
    } else {
      t.why_not = "no repeated measurement or no seed scatter";
    }
    tests.push_back(t);
  }
  {
    CauseTest t;
    t.name = "compression_tension";
    t.description =
        "bias between compression (UCS) and tension (Brazilian or direct): the measured UCS / tensile-strength ratio "
        "against the model's";
    t.extension = "rolling, bond_friction";
    std::vector<double> rc, uc, rt, ut;
    for (const auto& p : pts) {
      if (!std::isfinite(p.residual)) continue;
      if (p.quantity == "ucs") {
        rc.push_back(p.residual);
        uc.push_back(p.uncertainty);
      } else if (p.quantity == "tensile_strength") {
        rt.push_back(p.residual);
        ut.push_back(p.uncertainty);
      }
    }
    if (!rc.empty() && !rt.empty()) {
      const auto [mc, sc] = weighted_mean(rc, uc);
      const auto [mt, st] = weighted_mean(rt, ut);
      t.applicable = true;
      t.effect = mc - mt;  // ln of (measured ratio / simulated ratio)
      t.effect_error = std::sqrt(sc * sc + st * st);
      t.statistic = t.effect / t.effect_error;
      t.p_value = student_t_two_sided_p(t.statistic, dof_or(static_cast<double>(rc.size() + rt.size()) - 2));
      t.description += " (ln of measured ratio / simulated ratio)";
      // A measured Brazilian disc splits from its centre (ISRM); if the model's discs crushed
      // under the platens instead, their peak is partly a compressive strength and the ratio
      // compares unlike failures.
      double near = 0.0;
      int discs = 0;
      for (const auto& p : pts) {
        if (p.quantity != "tensile_strength" || groups[p.condition].conditions.test != "brazilian") continue;
        auto it = base.context[p.condition].find("peak_cracks_near_platens");
        if (it == base.context[p.condition].end()) continue;
        near += it->second;
        ++discs;
      }
      if (discs > 0 && near / discs > 0.5)
        t.caution = "the model's Brazilian discs crushed under their platens: " + fmt(100.0 * near / discs, 2) +
                    " % of the bonds broken up to the peak lay next to a platen (a uniform spread: 19 %), where a "
                    "valid test splits from the centre, so the simulated tensile strength is partly a crushing strength "
                    "and the ratio compares unlike failures";
    } else {
      t.why_not = "needs both UCS and tensile-strength measurements";
    }
    tests.push_back(t);
  }
  return tests;
}

}  // namespace

// ---------------------------------------------------------------- the analysis

ValidationResult validate_measurements(const MeasurementSet& data, const Simulator& sim, const ValidationOptions& o) {
  ValidationResult R;
  R.data_file = data.file;
  R.groups = group_conditions(data);
  const auto& groups = R.groups;
  const std::size_t nseeds = o.seeds.size();
  const std::vector<MeasuredPoint> mp = measured_points(groups);
  const auto pooled = measured_pooled(mp);

  auto jobs_for = [&](const Overrides& sets, const std::string& tag) {
    std::vector<SimJob> jobs;
    for (const auto& g : groups)
      for (std::int64_t seed : o.seeds) jobs.push_back({g.conditions, seed, sets, g.conditions.key() + "_" + tag + "_s" + std::to_string(seed)});
    return jobs;
  };
  auto run = [&](const std::vector<SimJob>& jobs) {
    std::vector<SimOutcome> out = sim(jobs);
    R.simulations += out.size();
    for (const auto& x : out) R.failed_simulations += !x.ok;
    return out;
  };

  // 1. the base model at every condition and seed
  const std::vector<SimOutcome> base_out = run(jobs_for({}, "base"));
  const NodePrediction base = predict_node(groups, base_out, 0, nseeds);
  // the points at scan value x against the measured means `meas` (mp, or a redrawn copy of it).
  // Their uncertainties are the base model's at every x: weights that moved with the scanned
  // parameter followed the noise of three seeds' scatter from node to node (with one specimen per
  // condition the uncertainty is the model's scatter alone: the objective of shpb_concrete.csv
  // jumped from 60 to 926 between neighbouring nodes); the variance's information is the scatter
  // term's.
  auto points_of = [&](const std::vector<MeasuredPoint>& meas, const std::vector<double>& nodes,
                       const std::vector<NodePrediction>& preds, double x) {
    std::vector<Point> pts;
    for (const auto& m : meas)
      pts.push_back(make_point(m, interpolate(nodes, preds, m, x), pooled, o.measurement_noise));
    if (R.points.size() == pts.size())
      for (std::size_t i = 0; i < pts.size(); ++i) pts[i].uncertainty = R.points[i].uncertainty;
    return pts;
  };
  auto points_at = [&](const std::vector<double>& nodes, const std::vector<NodePrediction>& preds, double x) {
    return points_of(mp, nodes, preds, x);
  };
  R.points = points_at({0.0}, {base}, 0.0);
  {
    std::vector<double> r;
    double chi2 = 0;
    for (const auto& p : R.points) {
      r.push_back(p.residual);
      if (std::isfinite(p.residual)) chi2 += (p.residual / p.uncertainty) * (p.residual / p.uncertainty);
    }
    R.error = rms(r);
    double se2 = 0;
    for (const auto& p : R.points)
      if (std::isfinite(p.residual) && R.error > 0) se2 += std::pow(p.residual * p.uncertainty / (static_cast<double>(r.size()) * R.error), 2);
    R.error_std = std::sqrt(se2);
    R.chi2_per_point = r.empty() ? 0 : chi2 / static_cast<double>(r.size());
  }

  // 2. the cause tests on the base residuals, ranked
  R.tests = cause_tests(R.points, mp, base, groups, o.measurement_noise);
  int applicable = 0;
  for (const auto& t : R.tests) applicable += t.applicable;
  const double threshold = o.alpha / std::max(1, applicable);
  bool level_significant = false;
  for (auto& t : R.tests) {
    t.significant = t.applicable && t.p_value < threshold;
    if (t.significant && t.name == "level") level_significant = true;
  }
  std::stable_sort(R.tests.begin(), R.tests.end(), [](const CauseTest& a, const CauseTest& b) {
    if (a.applicable != b.applicable) return a.applicable;
    return a.p_value < b.p_value;
  });

  // The base recalibrated, condition by condition: each held-out point's residual less the level
  // of its group (the inverse-variance weighted mean residual) over the other conditions. The
  // strengths form one group (agglo calibrate scales the bond strengths together, which moves
  // every strength alike); every other quantity is a group of its own. A pure level offset is
  // then no gain for any extension: the level test points at recalibration.
  auto level_group = [](const std::string& q) {
    return q == "ucs" || q == "tensile_strength" ? std::string("strength") : q;
  };
  // The points recalibrated: their residuals less the level of each group (inverse-variance
  // weighted) over the points of the conditions `use` admits. The extensions are recalibrated so
  // too (below): an extension is judged on what recalibration cannot do — a level offset (a
  // uniformly weaker material, the packing scatter between the measured specimens and the
  // simulated ones) is fitted by the level whatever the extension, so the extension gains only
  // from the structure of the residuals (their trend, the compression-tension difference, the
  // scatter). (Issue 19: without the level the rate extension had to explain a 10 % weaker set of
  // measured packings and lost to the recalibrated base.)
  auto levelled = [&](std::vector<Point> pts, const std::function<bool(std::size_t)>& use) {
    std::map<std::string, std::pair<double, double>> level;  // group -> (sum w, sum w r)
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (std::isfinite(pts[i].residual) && use(mp[i].condition)) {
        const double w = 1.0 / (pts[i].uncertainty * pts[i].uncertainty);
        auto& l = level[level_group(mp[i].quantity)];
        l.first += w;
        l.second += w * pts[i].residual;
      }
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const auto it = level.find(level_group(mp[i].quantity));
      if (std::isfinite(pts[i].residual) && it != level.end() && it->second.first > 0.0)
        pts[i].residual -= it->second.second / it->second.first;
    }
    return pts;
  };
  // held out: each condition's residuals with the levels fitted on the other conditions
  auto recalibrated = [&](const std::vector<Point>& points) {
    std::vector<double> out(points.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t c = 0; c < groups.size(); ++c) {
      const auto pts = levelled(points, [c](std::size_t k) { return k != c; });
      for (std::size_t i = 0; i < pts.size(); ++i)
        if (mp[i].condition == c && std::isfinite(points[i].residual)) out[i] = pts[i].residual;
    }
    return out;
  };
  const std::vector<double> base_recalibrated = recalibrated(R.points);
  // The data redrawn within their uncertainties (each point's residual uncertainty: the
  // measurement's and the simulation's standard errors), for the gain's parametric bootstrap
  // below: a log quantity's mean times exp(u z), a difference quantity's plus u z (z standard
  // normal, keyed by draw and point, so every extension sees the same redraws).
  const int redraws = o.bootstrap > 0 ? std::max(50, o.bootstrap / 10) : 0;
  std::vector<std::vector<MeasuredPoint>> redrawn(redraws, mp);
  for (int d = 0; d < redraws; ++d)
    for (std::size_t i = 0; i < mp.size(); ++i) {
      const std::uint64_t key = mix64(0x9a7aULL + static_cast<std::uint64_t>(d) * 1000003ULL + i * 7ULL);
      const double z = std::sqrt(-2.0 * std::log(uniform_open01(key))) * std::cos(2.0 * pi * uniform_open01(key + 1));
      const double u = R.points[i].uncertainty;
      redrawn[d][i].mean = absolute_quantity(mp[i].quantity) ? mp[i].mean + u * z : mp[i].mean * std::exp(u * z);
    }
  // the recalibrated base's held-out error on each redraw, the same for every extension
  std::vector<double> redrawn_base_error;
  for (const auto& meas : redrawn) redrawn_base_error.push_back(rms(recalibrated(points_of(meas, {0.0}, {base}, 0.0))));

  // 3. fit the extensions: scan every node at every condition and seed
  auto model_scatter = [&](const std::vector<double>& nodes, const std::vector<NodePrediction>& preds, const MeasuredPoint& m,
                           double x) {
    const PointPrediction pr = interpolate(nodes, preds, m, x);
    return std::pair{pr.scatter * pr.scatter, pr.scatter_dof};
  };
  for (const Extension& ext : standard_extensions(o.base_bond_friction_angle)) {
    if (std::find(o.extensions.begin(), o.extensions.end(), ext.name) == o.extensions.end()) continue;
    ExtensionFit F;
    F.name = ext.name;
    // pointed at: a significant cause test among the extension's linked ones
    bool linked_significant = false;
    for (const auto& t : R.tests)
      linked_significant |= t.significant && std::find(ext.linked_tests.begin(), ext.linked_tests.end(), t.name) != ext.linked_tests.end();
    // a significant level is what any strengthening (or weakening) extension produces: fit them all then
    const bool wanted = o.fit == "all" || linked_significant || level_significant;
    if (!wanted) {
      F.skipped = "no significant cause test points at it (fit = \"significant\")";
      R.fits.push_back(F);
      continue;
    }
    std::vector<double> grid = ext.grid;
    if (o.grids.count(ext.name)) grid = o.grids.at(ext.name);
    std::vector<double> nodes = {0.0};
    std::vector<NodePrediction> preds = {base};
    std::vector<SimJob> jobs;
    for (double x : grid) {
      const auto j = jobs_for(ext.sets(x), ext.name + "_" + format_double(ext.physical(x)));
      jobs.insert(jobs.end(), j.begin(), j.end());
    }
    const std::vector<SimOutcome> out = run(jobs);
    for (std::size_t k = 0; k < grid.size(); ++k) {
      nodes.push_back(grid[k]);
      preds.push_back(predict_node(groups, out, k * groups.size() * nseeds, nseeds));
    }
    // objective over a set of conditions at scan value x, against the measured means `meas`: the
    // means point by point, the scatter once per quantity (pooled over the conditions used)
    auto objective_of = [&](const std::vector<MeasuredPoint>& meas, double x, const std::function<bool(std::size_t)>& use) {
      double v = 0;
      const auto pts = levelled(points_of(meas, nodes, preds, x), use);
      std::map<std::string, std::pair<double, int>> measured_scatter;  // quantity -> (sum (n-1) s^2, dof)
      std::map<std::string, std::pair<double, int>> model;             // quantity -> (sigma^2, dof)
      for (std::size_t i = 0; i < pts.size(); ++i) {
        if (!use(meas[i].condition)) continue;
        v += point_objective(pts[i]);
        const MeasuredPoint& m = meas[i];
        if (m.n >= 2 && !absolute_quantity(m.quantity) && m.mean > 0) {
          auto& ms = measured_scatter[m.scatter];
          ms.first += (m.n - 1) * (m.std / m.mean) * (m.std / m.mean);
          ms.second += m.n - 1;
          if (!model.count(m.scatter)) model[m.scatter] = model_scatter(nodes, preds, m, x);  // pooled: one per key
        }
      }
      for (const auto& [q, ms] : measured_scatter)
        v += scatter_objective(ms.first / ms.second, ms.second, model[q].first, model[q].second, o.measurement_noise);
      return v;
    };
    auto objective = [&](double x, const std::function<bool(std::size_t)>& use) { return objective_of(mp, x, use); };
    std::vector<double> fine;
    const int steps = 200;
    for (int i = 0; i <= steps; ++i) fine.push_back(nodes.back() * i / steps);
    auto argmin_of = [&](const std::vector<MeasuredPoint>& meas, const std::function<bool(std::size_t)>& use,
                         double* best_value) {
      double best = 0, bv = std::numeric_limits<double>::infinity();
      for (double x : fine) {
        const double v = objective_of(meas, x, use);
        if (v < bv - 1e-12) {
          bv = v;
          best = x;
        }
      }
      if (best_value) *best_value = bv;
      return best;
    };
    auto argmin = [&](const std::function<bool(std::size_t)>& use, double* best_value) {
      return argmin_of(mp, use, best_value);
    };
    auto all = [](std::size_t) { return true; };
    double best_all = 0;
    F.scan_estimate = argmin(all, &best_all);
    F.train_objective = best_all;
    F.train_objective_base = objective(0.0, all);
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      F.scan.push_back(nodes[k]);
      F.scan_objective.push_back(objective(nodes[k], all));
    }
    // ~1 sigma: where the objective rises by 1 (scaled by the base reduced chi2 if > 1)
    {
      const double rise = std::max(1.0, R.chi2_per_point);
      double lo = F.scan_estimate, hi = F.scan_estimate;
      for (double x : fine) {
        if (objective(x, all) <= best_all + rise) {
          lo = std::min(lo, x);
          hi = std::max(hi, x);
        }
      }
      const double a = ext.physical(lo), b = ext.physical(hi);
      F.estimate = ext.physical(F.scan_estimate);
      F.estimate_low = std::min(a, b);
      F.estimate_high = std::max(a, b);
    }
    F.points = points_at(nodes, preds, F.scan_estimate);
    // 4. held-out error: leave one condition out, fit on the others, predict it
    std::vector<double> rb, re, raw;
    // the held-out residuals of the extension against `meas`, point by point in mp's order
    auto heldout_of = [&](const std::vector<MeasuredPoint>& meas) {
      std::vector<double> r(meas.size(), std::numeric_limits<double>::quiet_NaN());
      for (std::size_t c = 0; c < groups.size(); ++c) {
        const auto others = [&](std::size_t k) { return k != c; };
        const double xc = argmin_of(meas, others, nullptr);
        const auto pts = levelled(points_of(meas, nodes, preds, xc), others);  // recalibrated, as the base
        for (std::size_t i = 0; i < pts.size(); ++i)
          if (meas[i].condition == c) r[i] = pts[i].residual;
      }
      return r;
    };
    if (groups.size() >= 2) {
      const std::vector<double> heldout = heldout_of(mp);
      for (std::size_t c = 0; c < groups.size(); ++c)
        for (std::size_t i = 0; i < mp.size(); ++i)
          if (mp[i].condition == c) {
            rb.push_back(base_recalibrated[i]);
            raw.push_back(R.points[i].residual);
            re.push_back(heldout[i]);
          }
      F.heldout_residuals = re;
      F.heldout_error_base = rms(rb);
      F.heldout_error_base_as_is = rms(raw);
      F.heldout_error = rms(re);
      F.gain = F.heldout_error_base - F.heldout_error;
      F.gain_std = bootstrap_gain_std(rb, re, o.bootstrap, &F.heldout_error_base_std, &F.heldout_error_std);
      // The resampled conditions say how the gain varies between conditions, not how much of it
      // is the data's noise: with few conditions whose differences agree, their bootstrap is
      // tiny, and an extension that fits the noise of four points passed (issue 19: null impact
      // data named weibull at five of those standard deviations). So the gain is also recomputed
      // on data redrawn within their uncertainties — the base recalibrated and the extension's
      // held-out fits repeated on each (a parametric bootstrap) — and the larger spread counts.
      std::vector<double> gains;
      for (std::size_t d = 0; d < redrawn.size(); ++d) gains.push_back(redrawn_base_error[d] - rms(heldout_of(redrawn[d])));
      F.gain_std_conditions = F.gain_std;
      F.gain_std_data = gains.size() > 1 ? stats(gains).std : 0.0;
      F.gain_std = std::max(F.gain_std_conditions, F.gain_std_data);
      // accepted after all the fits (the threshold depends on how many were fitted), see below
      if (groups.size() < 3)
        F.skipped = "two conditions only: too few held-out conditions to judge a gain (reported, not accepted)";
    } else {
      F.skipped = "one condition only: no held-out condition; fitted on all the data (training objective only)";
      F.heldout_error_base = F.heldout_error = F.heldout_error_base_as_is = R.error;
    }
    F.fitted = true;
    R.fits.push_back(F);
  }

  // 4b. accepted: a held-out gain over the recalibrated base of `threshold` bootstrap standard
  // deviations and a fitted parameter away from the base model; the threshold corrects for
  // trying several extensions (Bonferroni: the one-sided normal quantile of alpha / m, at least 2)
  {
    int fitted = 0;
    for (const auto& f : R.fits) fitted += f.fitted;
    const double accept = std::max(2.0, normal_quantile_upper(o.alpha / std::max(1, fitted)));
    for (auto& f : R.fits) {
      f.threshold = accept;
      f.accepted = f.fitted && f.gain > 0 && f.gain > accept * f.gain_std && f.scan_estimate > 0 && groups.size() >= 3;
    }
  }

  // 5. the named cause: the accepted extension with the lowest held-out error
  const ExtensionFit* best = nullptr;
  for (const auto& f : R.fits)
    if (f.accepted && (!best || f.heldout_error < best->heldout_error)) best = &f;
  std::ostringstream c;
  bool any_significant = false;
  for (const auto& t : R.tests) any_significant |= t.significant;
  if (best) {
    R.named_cause = best->name;
    std::string cause;
    for (const auto& e : standard_extensions(o.base_bond_friction_angle))
      if (e.name == best->name) cause = e.cause;
    c << "The cause named is " << best->name << ": " << cause << ". Fitted " << best->name << " parameter "
      << fmt(best->estimate) << " (range " << fmt(best->estimate_low) << " to " << fmt(best->estimate_high)
      << "); held-out error " << fmt(best->heldout_error_base) << " -> " << fmt(best->heldout_error) << " (gain "
      << fmt(best->gain) << " +- " << fmt(best->gain_std) << ").";
  } else if (any_significant) {
    c << "The residuals show a significant structure (";
    bool first = true;
    for (const auto& t : R.tests)
      if (t.significant) {
        c << (first ? "" : ", ") << t.name;
        first = false;
      }
    c << "), but no extension fitted reduces the held-out error significantly";
    if (level_significant) c << "; a significant overall level calls for recalibrating the strengths (agglo calibrate)";
    c << ".";
  } else {
    c << "Nothing significant: no cause test passes its threshold (p < " << fmt(threshold)
      << ") and no extension reduces the held-out error of the recalibrated base by "
      << fmt(R.fits.empty() ? 2.0 : R.fits.front().threshold)
      << " standard deviations. The model agrees with these data within their uncertainty.";
  }
  // points without a simulated value (every seed's simulation failed) are no agreement: say so
  // first, and say nothing else where none is left
  std::size_t unsimulated = 0;
  for (const auto& p : R.points) unsimulated += !std::isfinite(p.simulated);
  if (unsimulated == R.points.size() && !R.points.empty()) {
    R.named_cause.clear();
    R.conclusion = "No conclusion: the simulations failed at every condition (" + std::to_string(R.failed_simulations) +
                   " of " + std::to_string(R.simulations) + " simulations; see logs/).";
  } else if (unsimulated > 0) {
    R.conclusion = std::to_string(unsimulated) + " of " + std::to_string(R.points.size()) +
                   " measured points have no simulated value (their simulations failed; see logs/) and are left out. " +
                   c.str();
  } else {
    R.conclusion = c.str();
  }
  return R;
}

// ---------------------------------------------------------------- output

namespace {
JsonObject point_json(const Point& p, const std::vector<ConditionGroup>& g) {
  JsonObject j;
  j.set("condition", g[p.condition].conditions.key())
      .set("quantity", p.quantity)
      .set("measured", p.measured)
      .set("measured_std", p.measured_std)
      .set("repeats", p.repeats)
      .set("simulated", p.simulated)
      .set("simulated_std", p.simulated_std)
      .set("seeds", p.seeds)
      .set("residual", p.residual)
      .set("uncertainty", p.uncertainty);
  return j;
}
}  // namespace

JsonObject validation_json(const ValidationResult& r, const ValidationOptions& o) {
  JsonObject j;
  j.set("data", r.data_file);
  std::vector<double> seeds(o.seeds.begin(), o.seeds.end());
  j.set("seeds", seeds).set("measurement_noise", o.measurement_noise).set("alpha", o.alpha).set("fit", o.fit);
  j.set("simulations", static_cast<std::uint64_t>(r.simulations))
      .set("failed_simulations", static_cast<std::uint64_t>(r.failed_simulations));
  JsonObject err;
  err.set("rms_relative_error", r.error).set("rms_relative_error_std", r.error_std).set("chi2_per_point", r.chi2_per_point);
  j.set("base_model", err);
  std::vector<JsonObject> pts;
  for (const auto& p : r.points) pts.push_back(point_json(p, r.groups));
  j.set("points", pts);
  std::vector<JsonObject> tests;
  for (const auto& t : r.tests) {
    JsonObject x;
    x.set("name", t.name).set("description", t.description).set("applicable", t.applicable);
    if (t.applicable)
      x.set("statistic", t.statistic).set("effect", t.effect).set("effect_error", t.effect_error).set("p_value", t.p_value);
    else
      x.set("why_not", t.why_not);
    x.set("significant", t.significant).set("extension", t.extension);
    if (!t.caution.empty()) x.set("caution", t.caution);
    tests.push_back(x);
  }
  j.set("cause_tests", tests);
  std::vector<JsonObject> fits;
  for (const auto& f : r.fits) {
    JsonObject x;
    x.set("extension", f.name).set("fitted", f.fitted);
    if (!f.skipped.empty()) x.set("note", f.skipped);
    if (f.fitted) {
      x.set("estimate", f.estimate)
          .set("estimate_low", f.estimate_low)
          .set("estimate_high", f.estimate_high)
          .set("train_objective_base", f.train_objective_base)
          .set("train_objective", f.train_objective)
          .set("heldout_error_base", f.heldout_error_base)
          .set("heldout_error_base_as_is", f.heldout_error_base_as_is)
          .set("heldout_error_base_std", f.heldout_error_base_std)
          .set("heldout_error", f.heldout_error)
          .set("heldout_error_std", f.heldout_error_std)
          .set("gain", f.gain)
          .set("gain_std", f.gain_std)
          .set("gain_std_conditions", f.gain_std_conditions)
          .set("gain_std_data", f.gain_std_data)
          .set("acceptance_threshold", f.threshold)
          .set("accepted", f.accepted)
          .set("scan", f.scan)
          .set("scan_objective", f.scan_objective);
      std::vector<JsonObject> p;
      for (const auto& q : f.points) p.push_back(point_json(q, r.groups));
      x.set("points", p);
    }
    fits.push_back(x);
  }
  j.set("extensions", fits);
  j.set("named_cause", r.named_cause).set("conclusion", r.conclusion);
  return j;
}

std::string validation_markdown(const ValidationResult& r, const ValidationOptions& o,
                                const std::vector<std::string>& figures) {
  std::ostringstream s;
  s << "# Validation against " << r.data_file << "\n\n";
  s << "## Conclusion\n\n" << r.conclusion << "\n\n";
  s << "## What is wrong: measured against simulated\n\n";
  s << "Base model, " << o.seeds.size() << " seeds per condition (" << r.simulations << " simulations in all, "
    << r.failed_simulations << " failed). Residual = ln(measured / simulated) (a relative error; the difference for "
    << "damage ratio, mass fraction broken and broken), uncertainty from the spread of the repeats and of the seeds"
    << (o.measurement_noise > 0 ? " (stated measurement noise " + fmt(o.measurement_noise) + ")" : "") << ".\n\n";
  s << "| condition | quantity | measured (repeats) | simulated (seeds) | residual | ± |\n|---|---|---|---|---|---|\n";
  for (const auto& p : r.points)
    s << "| " << r.groups[p.condition].conditions.key() << " | " << p.quantity << " | " << fmt(p.measured, 4) << " ± "
      << fmt(p.measured_std, 2) << " (" << p.repeats << ") | " << fmt(p.simulated, 4) << " ± " << fmt(p.simulated_std, 2)
      << " (" << p.seeds << ") | " << fmt(p.residual) << " | " << fmt(p.uncertainty, 2) << " |\n";
  s << "\n**Error figure:** RMS relative error of the base model " << fmt(r.error) << " ± " << fmt(r.error_std)
    << "; χ² per point " << fmt(r.chi2_per_point) << " (about 1 when the model agrees within the uncertainty).\n\n";
  s << "## Why: the structure of the residuals\n\n";
  int applicable = 0;
  for (const auto& t : r.tests) applicable += t.applicable;
  s << "Each test asks one question of the residuals; significant means p < " << fmt(o.alpha) << " / "
    << std::max(1, applicable) << " (Bonferroni over the tests that apply). Ranked by p-value:\n\n";
  s << "| rank | test | effect | statistic | p | significant | points at |\n|---|---|---|---|---|---|---|\n";
  int rank = 0;
  for (const auto& t : r.tests) {
    ++rank;
    if (t.applicable)
      s << "| " << rank << " | " << t.name << " | " << fmt(t.effect) << (t.effect_error > 0 ? " ± " + fmt(t.effect_error, 2) : "")
        << " | " << fmt(t.statistic) << " | " << fmt(t.p_value, 2) << " | " << (t.significant ? "**yes**" : "no") << " | "
        << (t.extension.empty() ? "recalibration" : t.extension) << " |\n";
    else
      s << "| – | " << t.name << " | not applicable: " << t.why_not << " | | | | |\n";
  }
  s << "\n";
  for (const auto& t : r.tests) {
    s << "- **" << t.name << "**: " << t.description << ".";
    if (!t.caution.empty()) s << " *Caution:* " << t.caution << ".";
    s << "\n";
  }
  s << "\n## The extensions fitted, and the gain on held-out conditions\n\n";
  s << "Each extension has one parameter, scanned over a grid (simulated at every condition and seed) and "
       "interpolated between the nodes; it is fitted by the likelihood of the means and the scatter. The held-out "
       "error leaves one condition out at a time, fits on the others and predicts it. The base it is compared with is "
       "the base model recalibrated: its levels fitted on the other conditions, the strengths' together and each "
       "other quantity's own (a level offset, such as the packing scatter between measured and simulated specimens, "
       "is what recalibration removes, not a cause). "
       "An extension is accepted when it lowers that held-out RMS error by more than "
       << fmt(r.fits.empty() ? 2.0 : r.fits.front().threshold)
       << " bootstrap standard deviations (two, or the one-sided normal quantile of alpha over the number of "
          "extensions fitted when larger: Bonferroni), and the extensions are ranked by held-out error, not by "
          "training error.\n\n";
  s << "| extension | fitted parameter | range (≈1σ) | training objective base → fitted | held-out error recalibrated base → "
       "fitted | gain | accepted |\n|---|---|---|---|---|---|---|\n";
  for (const auto& f : r.fits) {
    if (!f.fitted) {
      s << "| " << f.name << " | not fitted: " << f.skipped << " | | | | | |\n";
      continue;
    }
    std::string par;
    for (const auto& e : standard_extensions(o.base_bond_friction_angle))
      if (e.name == f.name) par = e.parameter;
    s << "| " << f.name << " | " << par << " = " << fmt(f.estimate) << " | " << fmt(f.estimate_low) << " – "
      << fmt(f.estimate_high) << " | " << fmt(f.train_objective_base) << " → " << fmt(f.train_objective) << " | "
      << fmt(f.heldout_error_base) << " ± " << fmt(f.heldout_error_base_std, 2) << " → " << fmt(f.heldout_error) << " ± "
      << fmt(f.heldout_error_std, 2) << " | " << fmt(f.gain) << " ± " << fmt(f.gain_std, 2) << " | "
      << (f.accepted ? "**yes**" : "no") << " |\n";
  }
  s << "\n";
  for (const auto& f : r.fits)
    if (f.fitted && !f.skipped.empty()) s << "- " << f.name << ": " << f.skipped << ".\n";
  // the candidate causes ranked: accepted first, then by held-out error, with their evidence
  std::vector<const ExtensionFit*> ranked;
  for (const auto& f : r.fits)
    if (f.fitted) ranked.push_back(&f);
  std::stable_sort(ranked.begin(), ranked.end(), [](const ExtensionFit* a, const ExtensionFit* b) {
    if (a->accepted != b->accepted) return a->accepted;
    return a->heldout_error < b->heldout_error;
  });
  if (!ranked.empty()) {
    s << "\n**Candidate causes, ranked** (accepted first, then by held-out error):\n\n";
    int k = 0;
    for (const ExtensionFit* f : ranked) {
      std::string cause, evidence;
      for (const auto& e : standard_extensions(o.base_bond_friction_angle))
        if (e.name == f->name) {
          cause = e.cause;
          for (const auto& t : r.tests)
            if (std::find(e.linked_tests.begin(), e.linked_tests.end(), t.name) != e.linked_tests.end() && t.applicable)
              evidence += (evidence.empty() ? "" : ", ") + t.name + " p = " + fmt(t.p_value, 2);
        }
      s << ++k << ". **" << f->name << "** — " << cause << ": held-out error " << fmt(f->heldout_error) << " (base "
        << fmt(f->heldout_error_base) << ", gain " << fmt(f->gain) << " ± " << fmt(f->gain_std, 2) << ")"
        << (evidence.empty() ? "" : "; residual tests: " + evidence) << (f->accepted ? "; accepted" : "; not accepted")
        << ".\n";
    }
  }
  if (!figures.empty()) {
    s << "\n## Figures\n\n";
    for (const auto& f : figures) s << "![" << f << "](" << f << ")\n\n";
  }
  s << "\nAll numbers are in `validation.json`.\n";
  return s.str();
}

}  // namespace agglo
