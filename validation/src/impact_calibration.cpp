#include "agglo/impact_calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <ostream>
#include <sstream>

#include "agglo/json.hpp"
#include "agglo/types.hpp"

namespace agglo {

const std::vector<std::string>& impact_quantities() {
  static const std::vector<std::string> q = {"damage_ratio", "mass_fraction_broken", "breakage_probability",
                                             "t10", "restitution", "max_wall_force"};
  return q;
}

std::string impact_quantity_unit(const std::string& quantity) { return quantity == "max_wall_force" ? "N" : "1"; }

double weibull_cv(double m) {
  const double g1 = std::tgamma(1.0 + 1.0 / m), g2 = std::tgamma(1.0 + 2.0 / m);
  return std::sqrt(std::max(0.0, g2 / (g1 * g1) - 1.0));
}

double weibull_modulus_of_cv(double cv) {
  if (!(cv > 0.0)) throw InputError("a Weibull strength scatter needs a coefficient of variation > 0, got " + format_double(cv));
  // the CV falls monotonically with m: 1 at m = 1, 0.12 at m = 10, 0.012 at m = 100
  double lo = 0.2, hi = 1e4;
  for (int k = 0; k < 200; ++k) {
    const double mid = std::sqrt(lo * hi);
    (weibull_cv(mid) > cv ? lo : hi) = mid;
  }
  return std::sqrt(lo * hi);
}

std::string default_impact_unknown(const std::string& quantity) {
  return quantity == "restitution" ? "viscous_ratio" : "strength_cv";
}

ImpactUnknown impact_unknown_of(const std::string& name, const Material& m) {
  ImpactUnknown u;
  u.name = name;
  if (name == "strength_cv") {
    u.start = m.bond.strength_distribution == "weibull"
                  ? weibull_cv(m.bond.weibull_modulus)
                  : (m.bond.tensile_strength > 0.0 ? m.bond.tensile_strength_std / m.bond.tensile_strength : 0.0);
    // a scatter beyond 0.6 draws many bonds near zero strength (a normal law truncated at zero)
    u.lower = m.bond.strength_distribution == "weibull" ? 0.02 : 0.0;
    u.upper = 0.6;
    u.step = 0.15;
  } else if (name == "viscous_ratio") {
    u.start = m.damping.normal_ratio();
    u.lower = 0.0;
    u.upper = 1.0;
    u.step = 0.15;
  } else if (name == "bond_viscous_ratio") {
    u.start = m.bond.viscous_ratio_normal;
    u.lower = 0.0;
    u.upper = 1.0;
    u.step = 0.15;
  } else {
    throw InputError("unknown impact calibration unknown \"" + name + "\" (strength_cv, viscous_ratio, bond_viscous_ratio)");
  }
  u.start = std::clamp(u.start, u.lower, u.upper);
  return u;
}

Material apply_impact_unknown(Material m, const std::string& name, double value) {
  if (name == "strength_cv") {
    if (m.bond.strength_distribution == "weibull") {
      m.bond.weibull_modulus = weibull_modulus_of_cv(std::max(value, 1e-3));
    } else {
      m.bond.tensile_strength_std = value * m.bond.tensile_strength;
      m.bond.cohesion_std = value * m.bond.cohesion;
    }
  } else if (name == "viscous_ratio") {
    m.damping.viscous_ratio = value;
    m.damping.viscous_ratio_normal = unset;
    m.damping.viscous_ratio_shear = unset;
  } else if (name == "bond_viscous_ratio") {
    m.bond.viscous_ratio_normal = m.bond.viscous_ratio_shear = m.bond.viscous_ratio_rotational = value;
  } else {
    throw InputError("unknown impact calibration unknown \"" + name + "\"");
  }
  return m;
}

EnsembleValue ensemble_value(const std::string& quantity, const std::vector<double>& x) {
  EnsembleValue v;
  v.per_replicate = x;
  const double n = static_cast<double>(x.size());
  if (x.empty()) return v;
  for (double a : x) v.mean += a / n;
  if (quantity == "breakage_probability") {
    const double p = (v.mean * n + 0.5) / (n + 1.0);
    v.standard_error = std::sqrt(p * (1.0 - p) / n);
  } else if (x.size() > 1) {
    double ss = 0.0;
    for (double a : x) ss += (a - v.mean) * (a - v.mean);
    v.standard_error = std::sqrt(ss / (n - 1.0) / n);
  }
  return v;
}

namespace {

constexpr double within_fraction = 0.25;

struct Weighted {
  Eigen::VectorXd r, sigma;  // residual target - value; its standard deviation
  double chi2 = 0.0;
  bool within = true;        // every residual within max(tolerance, sigma)
};

Weighted weigh(const ImpactEvaluation& e, const std::vector<ImpactFitTarget>& targets) {
  const auto m = static_cast<Eigen::Index>(targets.size());
  Weighted w;
  w.r.resize(m);
  w.sigma.resize(m);
  for (Eigen::Index k = 0; k < m; ++k) {
    const ImpactFitTarget& t = targets[static_cast<std::size_t>(k)];
    const EnsembleValue& v = e.values[static_cast<std::size_t>(k)];
    w.r[k] = t.value - v.mean;
    const double s = std::hypot(v.standard_error, t.uncertainty);
    // a deterministic value against an exact target: its tolerance (or a relative 1e-3) is the scale
    w.sigma[k] = s > 0.0 ? s : std::max(t.tolerance, 1e-3 * std::abs(t.value) + 1e-12);
    w.chi2 += std::pow(w.r[k] / w.sigma[k], 2);
    // within a quarter of its standard deviation: stopping at a whole one would move the returned
    // point off the least-squares one by up to one standard error (the intervals would then cover
    // the truth less often than they say)
    if (std::abs(w.r[k]) > std::max(t.tolerance, within_fraction * s)) w.within = false;
  }
  return w;
}

Eigen::VectorXd values_of(const ImpactEvaluation& e) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(e.values.size()));
  for (std::size_t k = 0; k < e.values.size(); ++k) v[static_cast<Eigen::Index>(k)] = e.values[k].mean;
  return v;
}

void log_evaluation(std::ostream* log, const ImpactEvaluation& e, const std::vector<ImpactUnknown>& unknowns,
                    const std::vector<ImpactFitTarget>& targets) {
  if (!log) return;
  std::ostringstream s;
  s.precision(4);
  s << "calibrate: impact " << e.note << ":";
  for (std::size_t j = 0; j < unknowns.size(); ++j) s << " " << unknowns[j].name << " " << e.unknowns[j];
  s << " ->";
  for (std::size_t k = 0; k < targets.size(); ++k)
    s << " " << targets[k].label << " " << e.values[k].mean << " +- " << e.values[k].standard_error << " (target "
      << targets[k].value << ")";
  s << " (" << e.seconds << " s)\n";
  *log << s.str() << std::flush;
}

// The 95 % interval of one unknown by its profile: the values u whose chi^2 (the residuals over
// the returned point's standard deviations) lies within 3.84 of the returned point's (chi^2 with
// one degree of freedom). Between evaluated points the values are interpolated linearly; where an
// interpolated crossing lies far from every evaluated point it is evaluated ("profile"), and a
// side whose evaluated points all lie within the interval is extended by evaluations toward its
// bound. A side that reaches its bound within the interval is open (the data do not bound it).
template <class Run>
void profile_interval(ImpactFitResult& result, const Run& run, const std::vector<ImpactFitTarget>& targets,
                      const Eigen::VectorXd& sigma, const double& lower, const double& upper, double step) {
  auto chi2 = [&](const std::vector<double>& y) {
    double c = 0.0;
    for (std::size_t k = 0; k < targets.size(); ++k)
      c += std::pow((targets[k].value - y[k]) / sigma[static_cast<Eigen::Index>(k)], 2);
    return c;
  };
  auto means = [](const ImpactEvaluation& e) {
    std::vector<double> y;
    for (const auto& v : e.values) y.push_back(v.mean);
    return y;
  };
  const double u_best = result.final().unknowns[0];
  const double threshold = chi2(means(result.final())) + 3.84;
  const double resolution = 0.02 * (upper - lower);
  for (const double dir : {-1.0, 1.0}) {
    double edge = u_best;
    bool open = false;
    for (int attempt = 0; attempt < 6; ++attempt) {
      // the evaluated points on this side, outward from the returned one
      std::vector<std::pair<double, std::vector<double>>> side;
      for (const auto& e : result.history)
        if ((e.unknowns[0] - u_best) * dir >= 0.0) side.emplace_back(e.unknowns[0], means(e));
      std::sort(side.begin(), side.end(), [&](const auto& a, const auto& b) { return (a.first - b.first) * dir < 0.0; });
      std::optional<double> crossing;
      for (std::size_t q = 1; q < side.size() && !crossing; ++q) {
        const auto& [ua, ya] = side[q - 1];
        const auto& [ub, yb] = side[q];
        if (chi2(ya) <= threshold && chi2(yb) > threshold) {
          double t0 = 0.0, t1 = 1.0;
          for (int b = 0; b < 60; ++b) {
            const double t = 0.5 * (t0 + t1);
            std::vector<double> y(ya.size());
            for (std::size_t k = 0; k < y.size(); ++k) y[k] = ya[k] + t * (yb[k] - ya[k]);
            (chi2(y) > threshold ? t1 : t0) = 0.5 * (t0 + t1);
          }
          crossing = ua + 0.5 * (t0 + t1) * (ub - ua);
        }
      }
      if (crossing) {
        edge = *crossing;
        bool near = false;
        for (const auto& [u, y] : side) near = near || std::abs(u - edge) <= resolution;
        if (near) break;
        Eigen::VectorXd at(1);
        at[0] = edge;
        run(at, "profile");
        continue;
      }
      // every point on this side within the interval: on toward the bound (which a failed
      // evaluation may have moved in)
      const double bound = dir < 0 ? lower : upper;
      const double farthest = side.empty() ? u_best : side.back().first;
      if (std::abs(farthest - bound) <= 1e-12 * (upper - lower)) {
        edge = bound;
        open = true;
        break;
      }
      Eigen::VectorXd at(1);
      at[0] = std::clamp(farthest + 2.0 * dir * step, lower, upper);
      run(at, "profile");
      edge = at[0];
      open = attempt == 5;
    }
    (dir < 0 ? result.low : result.high)[0] = edge;
    (dir < 0 ? result.open_low : result.open_high)[0] = open;
  }
  result.standard_error[0] = (result.high[0] - result.low[0]) / (2.0 * 1.96);
  result.interval = "profile";
}

}  // namespace

ImpactFitResult fit_impact(const ImpactEvaluator& evaluate, const std::vector<ImpactUnknown>& unknowns,
                           const std::vector<ImpactFitTarget>& targets, const ImpactFitOptions& o) {
  const auto n = static_cast<Eigen::Index>(unknowns.size());
  const auto m = static_cast<Eigen::Index>(targets.size());
  if (n == 0) throw InputError("impact calibration: no unknown to fit");
  if (m < n)
    throw InputError("impact calibration: " + std::to_string(n) + " unknowns need at least as many targets (got " +
                     std::to_string(m) + ")");
  ImpactFitResult result;
  Eigen::VectorXd lo(n), hi(n), step(n), x(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const ImpactUnknown& u = unknowns[static_cast<std::size_t>(j)];
    lo[j] = u.lower;
    hi[j] = u.upper;
    step[j] = u.step;
    x[j] = std::clamp(u.start, u.lower, u.upper);
  }
  std::size_t current = 0;
  constexpr std::size_t failed = static_cast<std::size_t>(-1);
  // an evaluation whose simulation fails (a dashpot too stiff for the time step, say) is no
  // point of the map: the bounds close in halfway from the best point toward it, and the fit
  // goes on within them (the start's failure is the calibration's)
  auto run = [&](const Eigen::VectorXd& at, const std::string& note) -> std::size_t {
    const auto t0 = std::chrono::steady_clock::now();
    ImpactEvaluation e;
    e.unknowns.assign(at.data(), at.data() + n);
    try {
      e.values = evaluate(e.unknowns);
    } catch (const SimulationError& error) {
      if (result.history.empty()) throw;
      const std::vector<double>& best = result.history[current].unknowns;
      for (Eigen::Index j = 0; j < n; ++j) {
        const double b = best[static_cast<std::size_t>(j)], half = b + 0.5 * (at[j] - b);
        if (at[j] > b) hi[j] = std::min(hi[j], half);
        if (at[j] < b) lo[j] = std::max(lo[j], half);
      }
      std::ostringstream message;
      message << "impact " << note << " at";
      for (Eigen::Index j = 0; j < n; ++j) message << " " << unknowns[static_cast<std::size_t>(j)].name << " " << at[j];
      message << " failed (" << error.what() << "): the fit goes on within";
      for (Eigen::Index j = 0; j < n; ++j) message << " [" << lo[j] << ", " << hi[j] << "]";
      result.failures.push_back(message.str());
      if (o.log) *o.log << "calibrate: " << message.str() << "\n" << std::flush;
      return failed;
    }
    if (e.values.size() != targets.size()) throw std::logic_error("impact calibration: the evaluator returned too few values");
    for (const auto& v : e.values)
      if (!std::isfinite(v.mean)) throw SimulationError("impact calibration: an impact ensemble gave a non-finite value");
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    e.note = note;
    log_evaluation(o.log, e, unknowns, targets);
    result.history.push_back(e);
    return result.history.size() - 1;
  };

  current = run(x, "start");
  Weighted w = weigh(result.history[current], targets);
  // the Jacobian from finite differences of a step large enough to stand above the ensemble's chaos
  Eigen::MatrixXd J(m, n);
  const Eigen::VectorXd v0 = values_of(result.history[current]);
  for (Eigen::Index j = 0; j < n; ++j) {
    Eigen::VectorXd xj = x;
    const double h = x[j] + step[j] <= hi[j] ? step[j] : -step[j];
    xj[j] = std::clamp(x[j] + h, lo[j], hi[j]);
    std::size_t k = run(xj, "finite difference of " + unknowns[static_cast<std::size_t>(j)].name);
    if (k == failed) {
      xj[j] = std::clamp(x[j] - h, lo[j], hi[j]);
      k = run(xj, "finite difference of " + unknowns[static_cast<std::size_t>(j)].name);
      if (k == failed) throw SimulationError("impact calibration: the simulations fail on both sides of the start");
    }
    J.col(j) = (values_of(result.history[k]) - v0) / (xj[j] - x[j]);
    // a difference point nearer the targets is a better place to go on from
    const Weighted wk = weigh(result.history[k], targets);
    if (wk.chi2 < w.chi2) {
      current = k;
      w = wk;
    }
  }
  x = Eigen::Map<const Eigen::VectorXd>(result.history[current].unknowns.data(), n);

  if (n == 1 && m == 1) {
    // One unknown, one target: a root of r(u) = target - value(u). Impact responses saturate
    // (the damage ratio hardly moves beyond some damping) and are jagged (each packing's chaos),
    // where Gauss-Newton steps overshoot: a bracket is sought by secant steps from the two points
    // nearest the target, then narrowed by false position (bisection when it stalls).
    auto r_of = [&](std::size_t k) { return targets[0].value - result.history[k].values[0].mean; };
    for (int it = 1; it <= o.iterations && !w.within; ++it) {
      std::vector<std::size_t> order(result.history.size());
      for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
      std::sort(order.begin(), order.end(),
                [&](std::size_t a, std::size_t b) { return result.history[a].unknowns[0] < result.history[b].unknowns[0]; });
      // the sign change nearest the best point
      std::optional<std::pair<std::size_t, std::size_t>> bracket;
      double nearest = std::numeric_limits<double>::infinity();
      const double u_best = result.history[current].unknowns[0];
      for (std::size_t q = 1; q < order.size(); ++q) {
        const std::size_t a = order[q - 1], b = order[q];
        if (r_of(a) * r_of(b) < 0.0) {
          const double d = std::min(std::abs(result.history[a].unknowns[0] - u_best),
                                    std::abs(result.history[b].unknowns[0] - u_best));
          if (d < nearest) {
            nearest = d;
            bracket = std::make_pair(a, b);
          }
        }
      }
      double u;
      if (bracket) {
        const double ua = result.history[bracket->first].unknowns[0], ub = result.history[bracket->second].unknowns[0];
        const double ra = r_of(bracket->first), rb = r_of(bracket->second);
        u = (ua * rb - ub * ra) / (rb - ra);
        const double width = ub - ua;
        if (!(u > ua + 0.1 * width && u < ub - 0.1 * width)) u = 0.5 * (ua + ub);  // stalled at an end
      } else {
        // no sign change yet: the root of the straight line through every point (the trend; two
        // neighbours' secant follows their chaos), from the point nearest the target, at most
        // three steps on; where that lands on a point already evaluated, two steps on the trend's way
        double mu = 0.0, mr = 0.0;
        for (const auto& e : result.history) {
          mu += e.unknowns[0];
          mr += targets[0].value - e.values[0].mean;
        }
        mu /= static_cast<double>(result.history.size());
        mr /= static_cast<double>(result.history.size());
        double suu = 0.0, sur = 0.0;
        for (const auto& e : result.history) {
          suu += (e.unknowns[0] - mu) * (e.unknowns[0] - mu);
          sur += (e.unknowns[0] - mu) * (targets[0].value - e.values[0].mean - mr);
        }
        const double slope = suu > 0.0 ? sur / suu : 0.0;  // dr/du
        std::size_t near = order[0];
        for (std::size_t k : order)
          if (std::abs(r_of(k)) < std::abs(r_of(near))) near = k;
        const double un = result.history[near].unknowns[0], rn = r_of(near);
        const double dir = slope != 0.0 ? (-rn / slope > 0.0 ? 1.0 : -1.0) : 1.0;
        double du = slope != 0.0 ? -rn / slope : 2.0 * step[0];
        du = std::clamp(du, -3.0 * step[0], 3.0 * step[0]);
        u = std::clamp(un + du, lo[0], hi[0]);
        bool close = false;
        for (const auto& e : result.history) close = close || std::abs(e.unknowns[0] - u) <= 0.02 * (hi[0] - lo[0]);
        if (close) u = std::clamp(un + 2.0 * dir * step[0], lo[0], hi[0]);
      }
      bool seen = false;
      for (const auto& e : result.history) seen = seen || std::abs(e.unknowns[0] - u) <= 1e-9 * (hi[0] - lo[0]);
      if (seen) break;  // at a bound already evaluated: out of reach
      Eigen::VectorXd xu(1);
      xu[0] = u;
      const std::size_t k = run(xu, "iteration " + std::to_string(it));
      if (k == failed) continue;
      const Eigen::VectorXd dv = values_of(result.history[k]) - values_of(result.history[current]);
      const double dx = u - result.history[current].unknowns[0];
      if (dx != 0.0) J(0, 0) = dv[0] / dx;  // the secant slope at the newest point
      const Weighted wk = weigh(result.history[k], targets);
      if (wk.chi2 <= w.chi2) {
        current = k;
        w = wk;
      }
    }
    x[0] = result.history[current].unknowns[0];
  }

  double damping = 1.0;
  for (int it = 1; it <= o.iterations && !w.within && !(n == 1 && m == 1); ++it) {
    const Eigen::MatrixXd W = w.sigma.cwiseInverse().cwiseAbs2().asDiagonal();
    Eigen::MatrixXd A = J.transpose() * W * J;
    A.diagonal() += 1e-12 * (A.diagonal().cwiseAbs().maxCoeff() + 1e-300) * Eigen::VectorXd::Ones(n);
    Eigen::VectorXd dx = A.ldlt().solve(J.transpose() * W * w.r);
    if (!dx.allFinite()) break;
    for (Eigen::Index j = 0; j < n; ++j) {
      dx[j] = std::clamp(damping * dx[j], -0.5 * (hi[j] - lo[j]), 0.5 * (hi[j] - lo[j]));
      dx[j] = std::clamp(x[j] + dx[j], lo[j], hi[j]) - x[j];
    }
    if (dx.norm() < 1e-9) break;  // pinned at a bound
    const Eigen::VectorXd x_new = x + dx;
    const std::size_t k = run(x_new, "iteration " + std::to_string(it));
    if (k == failed) {
      damping *= 0.5;
      continue;
    }
    const Eigen::VectorXd dv = values_of(result.history[k]) - values_of(result.history[current]);
    J += (dv - J * dx) * dx.transpose() / dx.squaredNorm();
    const Weighted wk = weigh(result.history[k], targets);
    if (wk.chi2 <= w.chi2) {
      current = k;
      w = wk;
      x = x_new;
      damping = 1.0;
    } else {
      damping *= 0.5;  // no better: a shorter step from the same point
    }
  }

  result.best = current;
  result.converged = w.within;
  // the unknowns' covariance at the returned point: (J^T W J)^-1
  const Eigen::MatrixXd W = w.sigma.cwiseInverse().cwiseAbs2().asDiagonal();
  const Eigen::MatrixXd A = J.transpose() * W * J;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
  const Eigen::MatrixXd C = lu.isInvertible() ? Eigen::MatrixXd(lu.inverse())
                                              : Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::infinity());
  result.covariance.assign(static_cast<std::size_t>(n), std::vector<double>(static_cast<std::size_t>(n)));
  result.jacobian.assign(static_cast<std::size_t>(m), std::vector<double>(static_cast<std::size_t>(n)));
  // the returned point is not the least-squares one exactly: the step that remains adds to the
  // unknowns' uncertainty
  const Eigen::VectorXd remaining = A.ldlt().solve(J.transpose() * W * w.r);
  for (Eigen::Index a = 0; a < n; ++a) {
    const double offset = std::isfinite(remaining[a]) ? remaining[a] : 0.0;
    result.standard_error.push_back(std::sqrt(std::max(0.0, C(a, a)) + offset * offset));
    for (Eigen::Index b = 0; b < n; ++b) result.covariance[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = C(a, b);
  }
  for (Eigen::Index k = 0; k < m; ++k)
    for (Eigen::Index j = 0; j < n; ++j) result.jacobian[static_cast<std::size_t>(k)][static_cast<std::size_t>(j)] = J(k, j);
  // an unknown at a bound whose unconstrained step points beyond it: the target is out of its reach
  for (Eigen::Index j = 0; j < n; ++j)
    result.at_bound.push_back((x[j] >= hi[j] - 1e-12 && remaining[j] > 0.0) || (x[j] <= lo[j] + 1e-12 && remaining[j] < 0.0));
  for (Eigen::Index j = 0; j < n; ++j) {
    result.low.push_back(x[j] - 1.96 * result.standard_error[static_cast<std::size_t>(j)]);
    result.high.push_back(x[j] + 1.96 * result.standard_error[static_cast<std::size_t>(j)]);
  }
  result.open_low.assign(static_cast<std::size_t>(n), false);
  result.open_high.assign(static_cast<std::size_t>(n), false);
  if (n == 1) {
    // the profile's evaluations may find a point nearer the targets: it is then the one returned,
    // and the profile is taken again about it
    for (int pass = 0; pass < 3; ++pass) {
      profile_interval(result, run, targets, w.sigma, lo[0], hi[0], step[0]);
      std::size_t best = result.best;
      for (std::size_t k = 0; k < result.history.size(); ++k)
        if (weigh(result.history[k], targets).chi2 < weigh(result.history[best], targets).chi2) best = k;
      if (best == result.best) break;
      result.best = current = best;
      w = weigh(result.history[best], targets);
      result.converged = w.within;
    }
  }
  return result;
}

}  // namespace agglo
