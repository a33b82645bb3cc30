#include "agglo/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <limits>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <mutex>
#include <ostream>
#include <sstream>
#include <thread>

#include "agglo/json.hpp"
#include "agglo/provenance.hpp"

namespace agglo {

namespace fs = std::filesystem;

Material with_micro(const Material& start, const MicroParameters& p) {
  Material m = start;
  const double sm = p.modulus / start.bond.effective_modulus;
  const double sk = p.stiffness_ratio / start.bond.stiffness_ratio;
  const double ss = p.strength / start.bond.tensile_strength;
  m.bond.effective_modulus = p.modulus;
  m.contact.effective_modulus = start.contact.effective_modulus * sm;
  if (start.contact.model == ContactModel::hertz_mindlin) m.contact.youngs_modulus = start.contact.youngs_modulus * sm;
  m.bond.stiffness_ratio = p.stiffness_ratio;
  m.contact.stiffness_ratio = start.contact.stiffness_ratio * sk;
  m.bond.tensile_strength = p.strength;
  m.bond.tensile_strength_std = start.bond.tensile_strength_std * ss;
  m.bond.cohesion = start.bond.cohesion * ss;
  m.bond.cohesion_std = start.bond.cohesion_std * ss;
  if (p.friction_angle) m.bond.friction_angle = *p.friction_angle;
  return m;
}

MicroParameters micro_of(const Material& m) {
  return {m.bond.effective_modulus, m.bond.stiffness_ratio, m.bond.tensile_strength, m.bond.friction_angle};
}

namespace {

int worker_count(int parallel, std::size_t jobs) {
  int n = parallel > 0 ? parallel : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, std::min(n, static_cast<int>(jobs)));
}

// Runs job(i) for i < count on `parallel` threads; rethrows the first failure.
template <class Job>
void for_each_parallel(std::size_t count, int parallel, const Job& job) {
  std::atomic<std::size_t> next{0};
  std::vector<std::exception_ptr> errors(count);
  auto worker = [&] {
    for (std::size_t i; (i = next++) < count;) {
      try {
        job(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  const int n = worker_count(parallel, count);
  std::vector<std::thread> threads;
  for (int t = 1; t < n; ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

std::string seed_cache(const std::string& cache, std::int64_t seed) {
  if (cache.empty()) return cache;
  const fs::path p(cache);
  return (p.parent_path() / (p.stem().string() + "_s" + std::to_string(seed) + p.extension().string())).string();
}

}  // namespace

LabSpecimens prepare_specimens(const CaseConfig& c, const std::vector<std::int64_t>& seeds, int parallel) {
  LabSpecimens s;
  s.config = c;
  s.seeds = seeds;
  s.particles.resize(seeds.size());
  for_each_parallel(seeds.size(), parallel, [&](std::size_t i) {
    CaseConfig ci = c;
    ci.specimen.seed = seeds[i];
    ci.specimen.cache = seed_cache(c.specimen.cache, seeds[i]);
    s.particles[i] = lab_specimen(ci).particles;
  });
  return s;
}

std::vector<LabResult> run_on_specimens(const LabSpecimens& s, const Material& material, int parallel) {
  std::vector<LabResult> out(s.particles.size());
  for_each_parallel(s.particles.size(), parallel, [&](std::size_t i) {
    CaseConfig ci = s.config;
    ci.specimen.seed = s.seeds[i];
    ci.material = material;
    validate(ci.material);
    out[i] = run_lab_test(ci, s.particles[i]);
  });
  return out;
}

namespace {

// The residuals' coordinates (ln E, nu, ln UCS[, ln sigma_t]): calibrate's steps and
// correct_lab_fit's one step are in them.
Eigen::VectorXd lab_coordinates(const MacroProperties& m, bool tension) {
  Eigen::VectorXd y(tension ? 4 : 3);
  y[0] = std::log(m.youngs_modulus);
  y[1] = m.poisson_ratio;
  y[2] = std::log(m.ucs);
  if (tension) y[3] = std::log(m.direct_tensile_strength);
  return y;
}

struct Evaluated {
  Evaluation e;
  std::vector<LabResult> runs, tension_runs;
};


Evaluated evaluate(const LabSpecimens& s, const LabSpecimens* tension, const Material& start, const MicroParameters& p,
                   int parallel) {
  const auto t0 = std::chrono::steady_clock::now();
  Evaluated out;
  out.e.micro = p;
  const Material material = with_micro(start, p);
  out.runs = run_on_specimens(s, material, parallel);
  if (tension) out.tension_runs = run_on_specimens(*tension, material, parallel);
  const double n = static_cast<double>(out.runs.size());
  for (std::size_t i = 0; i < out.runs.size(); ++i) {
    const LabResult& r = out.runs[i];
    out.e.per_seed.push_back(
        {r.youngs_modulus, r.poisson_ratio, r.peak_stress, tension ? out.tension_runs.at(i).tensile_strength : 0.0});
  }
  auto fields = [](MacroProperties& m) {
    return std::array<double*, 4>{&m.youngs_modulus, &m.poisson_ratio, &m.ucs, &m.direct_tensile_strength};
  };
  for (auto& m : out.e.per_seed)
    for (int k = 0; k < 4; ++k) *fields(out.e.mean)[k] += *fields(m)[k] / n;
  if (out.runs.size() > 1) {
    for (auto& m : out.e.per_seed)
      for (int k = 0; k < 4; ++k) *fields(out.e.std)[k] += std::pow(*fields(m)[k] - *fields(out.e.mean)[k], 2) / (n - 1);
    for (int k = 0; k < 4; ++k) *fields(out.e.std)[k] = std::sqrt(*fields(out.e.std)[k]);
  }
  out.e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!(out.e.mean.youngs_modulus > 0.0) || !(out.e.mean.ucs > 0.0) || !std::isfinite(out.e.mean.poisson_ratio))
    throw SimulationError("calibration: a uniaxial test gave no modulus or strength (E = " +
                          format_double(out.e.mean.youngs_modulus) + " Pa, UCS = " + format_double(out.e.mean.ucs) +
                          " Pa); check the specimen and [test] settings");
  if (tension && !(out.e.mean.direct_tensile_strength > 0.0))
    throw SimulationError("calibration: the direct tension tests gave no strength; check the tension case's [test] settings");
  return out;
}

void log_evaluation(std::ostream* log, const std::string& what, const Evaluation& e) {
  if (!log) return;
  std::ostringstream s;
  s.precision(4);
  s << "calibrate: " << what << ": E-bar " << e.micro.modulus / 1e9 << " GPa, kappa " << e.micro.stiffness_ratio
    << ", sigma-bar_c " << e.micro.strength / 1e6 << " MPa";
  if (e.mean.direct_tensile_strength > 0.0 && e.micro.friction_angle) s << ", phi-bar " << *e.micro.friction_angle << " deg";
  s << " -> E " << e.mean.youngs_modulus / 1e9 << " GPa, nu " << e.mean.poisson_ratio << ", UCS " << e.mean.ucs / 1e6
    << " MPa";
  if (e.mean.direct_tensile_strength > 0.0) s << ", direct sigma_t " << e.mean.direct_tensile_strength / 1e6 << " MPa";
  s << " (" << e.seconds << " s)\n";
  *log << s.str() << std::flush;
}

}  // namespace

std::optional<bool> bounded_target_reachable(bool at_min, bool at_max, double want, double tolerance, bool final_state) {
  // met: a target reached at a bound is reached (seam 13's sigma_t, 0.3 % off at phi-bar's bound,
  // was reported out of reach because an earlier step had stood at the bound 3.3 % off)
  if (std::abs(want) <= tolerance) return true;
  if ((at_max && want > tolerance) || (at_min && want < -tolerance)) return false;
  if (!final_state && !at_max && !at_min) return true;
  return std::nullopt;
}

CalibrationResult calibrate(const LabSpecimens& uniaxial, const Material& start, const CalibrationOptions& o,
                            const LabSpecimens* tension) {
  const MacroProperties& target = o.target;
  const bool fit_tension = target.direct_tensile_strength > 0.0;
  if (fit_tension && (!tension || tension->particles.size() != uniaxial.particles.size()))
    throw InputError("calibration: a direct tensile strength target needs direct tension specimens of the uniaxial seeds");
  if (!fit_tension) tension = nullptr;
  if (fit_tension && !(o.friction_angle_min > 0.0 && o.friction_angle_min < o.friction_angle_max && o.friction_angle_max < 90.0))
    throw InputError("calibration: friction-angle bounds must satisfy 0 < min < max < 90 degrees (got " +
                     format_double(o.friction_angle_min) + ", " + format_double(o.friction_angle_max) + ")");
  const int n = fit_tension ? 4 : 3;
  CalibrationResult result;
  // unknowns x = (ln E-bar, ln kappa, ln sigma-bar_c[, ln tan phi-bar]), residuals y = (ln E, nu,
  // ln UCS[, ln sigma_t]); kappa and phi-bar are bounded, each pairs with one residual
  constexpr double deg = pi / 180.0;
  Eigen::VectorXd lo = Eigen::VectorXd::Constant(n, -std::numeric_limits<double>::infinity());
  Eigen::VectorXd hi = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  lo[1] = std::log(o.stiffness_ratio_min);
  hi[1] = std::log(o.stiffness_ratio_max);
  if (fit_tension) {
    lo[3] = std::log(std::tan(o.friction_angle_min * deg));
    hi[3] = std::log(std::tan(o.friction_angle_max * deg));
  }
  auto y_of = [&](const MacroProperties& m) { return lab_coordinates(m, fit_tension); };
  const Eigen::VectorXd y_target = y_of(target);
  // the bounded pairs: unknown index, tolerance in y, the sign of dy/dx (nu rises with kappa,
  // sigma_t falls with phi-bar)
  struct Bounded {
    int index;
    double tolerance, sign;
    bool* reachable;
  };
  std::vector<Bounded> bounded = {{1, o.tolerance_poisson_ratio, 1.0, &result.poisson_reachable}};
  if (fit_tension) bounded.push_back({3, std::log1p(o.tolerance_direct_tensile_strength), -1.0, &result.tension_reachable});
  // error in units of the tolerances; nu and sigma_t left out once out of reach
  auto error = [&](const MacroProperties& m) {
    double e = std::max(std::abs(m.youngs_modulus / target.youngs_modulus - 1.0) / o.tolerance_youngs_modulus,
                        std::abs(m.ucs / target.ucs - 1.0) / o.tolerance_ucs);
    if (result.poisson_reachable)
      e = std::max(e, std::abs(m.poisson_ratio - target.poisson_ratio) / o.tolerance_poisson_ratio);
    if (fit_tension && result.tension_reachable)
      e = std::max(e, std::abs(m.direct_tensile_strength / target.direct_tensile_strength - 1.0) /
                          o.tolerance_direct_tensile_strength);
    return e;
  };
  auto micro_at = [&](const Eigen::VectorXd& x) {
    MicroParameters p{std::exp(x[0]), std::exp(x[1]), std::exp(x[2]), start.bond.friction_angle};
    if (fit_tension) p.friction_angle = std::atan(std::exp(x[3])) / deg;
    return p;
  };
  // a bounded unknown at a bound with its residual still on the far side: out of reach
  auto update_reach = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& y, bool final_state) {
    for (const Bounded& b : bounded) {
      const int i = b.index;
      const bool at_max = x[i] >= hi[i] - 1e-12, at_min = x[i] <= lo[i] + 1e-12;
      const double want = b.sign * (y_target[i] - y[i]);  // > 0: x must rise
      if (const auto reach = bounded_target_reachable(at_min, at_max, want, b.tolerance, final_state)) *b.reachable = *reach;
    }
  };

  const MicroParameters p0 = micro_of(start);
  Eigen::VectorXd x(n);
  x[0] = std::log(p0.modulus);
  x[1] = std::log(p0.stiffness_ratio);
  x[2] = std::log(p0.strength);
  if (fit_tension) x[3] = std::log(std::tan(std::clamp(start.bond.friction_angle, 0.5, 89.5) * deg));
  x = x.cwiseMax(lo).cwiseMin(hi);
  // every evaluation, in the order of result.history; `current` the one the steps start from
  std::vector<Evaluated> evaluated;
  std::vector<bool> elastic;  // its nu within (0, 0.5): an elastic response, usable
  auto record = [&](Evaluated e, const std::string& what) {
    log_evaluation(o.log, what, e.e);
    result.history.push_back(e.e);
    elastic.push_back(e.e.mean.poisson_ratio > 0.0 && e.e.mean.poisson_ratio < 0.5);
    evaluated.push_back(std::move(e));
  };
  record(evaluate(uniaxial, tension, start, micro_at(x), o.parallel), "start");
  std::size_t current = 0;
  Eigen::VectorXd y = y_of(evaluated[current].e.mean);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
  J(0, 0) = 1.0;
  J(1, 1) = 0.1;
  J(2, 2) = 1.0;
  if (fit_tension) {
    J(2, 3) = -0.4;
    J(3, 2) = 1.0;
    J(3, 3) = -0.8;
  }

  double damping = 1.0;  // halved after a step that left the elastic response
  for (int it = 1; it <= o.iterations; ++it) {
    update_reach(x, y, false);
    if (error(evaluated[current].e.mean) <= 1.0) break;

    const Eigen::VectorXd r = y_target - y;
    Eigen::VectorXd dx = J.fullPivLu().solve(r);
    // bounded unknowns: a step of at most a factor 2; pinned at a bound or when out of reach
    std::vector<bool> pinned(n, false);
    for (const Bounded& b : bounded) {
      const int i = b.index;
      dx[i] = std::clamp(dx[i], -std::log(2.0), std::log(2.0));
      const double to = std::clamp(x[i] + dx[i], lo[i], hi[i]);
      if (!*b.reachable) {
        dx[i] = 0.0;
        pinned[i] = true;
      } else if (to != x[i] + dx[i]) {
        dx[i] = to - x[i];
        pinned[i] = true;
      }
    }
    if (std::find(pinned.begin(), pinned.end(), true) != pinned.end()) {
      // the free unknowns from their own rows, the pinned steps fixed
      std::vector<int> free;
      for (int i = 0; i < n; ++i)
        if (!pinned[i]) free.push_back(i);
      const int m = static_cast<int>(free.size());
      Eigen::MatrixXd Js(m, m);
      Eigen::VectorXd rs(m);
      for (int a = 0; a < m; ++a) {
        rs[a] = r[free[a]];
        for (int i = 0; i < n; ++i)
          if (pinned[i]) rs[a] -= J(free[a], i) * dx[i];
        for (int b = 0; b < m; ++b) Js(a, b) = J(free[a], free[b]);
      }
      const Eigen::VectorXd d = Js.fullPivLu().solve(rs);
      for (int a = 0; a < m; ++a) dx[free[a]] = d[a];
    }
    dx[0] = std::clamp(dx[0], -std::log(3.0), std::log(3.0));
    dx[2] = std::clamp(dx[2], -std::log(3.0), std::log(3.0));
    const Eigen::VectorXd x_new = x + damping * dx;
    record(evaluate(uniaxial, tension, start, micro_at(x_new), o.parallel), "iteration " + std::to_string(it));
    if (!elastic.back()) {
      // nu outside (0, 0.5): the specimen dilated by its own cracks before mid-peak, so its
      // "elastic" response is none; a Broyden update from it would wreck the Jacobian. Back to
      // the last point, half the step.
      if (o.log) *o.log << "calibrate: nu out of (0, 0.5): not an elastic response; step halved\n";
      damping *= 0.5;
      continue;
    }
    damping = 1.0;
    const Eigen::VectorXd y_new = y_of(evaluated.back().e.mean);
    // Broyden's good update, then keep the diagonal of the physics' sign and size
    const Eigen::VectorXd step = x_new - x;
    if (step.squaredNorm() > 0.0) J += ((y_new - y) - J * step) * step.transpose() / step.squaredNorm();
    if (!(J(0, 0) > 0.2 && J(0, 0) < 5.0)) J(0, 0) = 1.0;
    if (!(J(1, 1) > 0.005 && J(1, 1) < 1.0)) J(1, 1) = 0.1;
    if (!(J(2, 2) > 0.2 && J(2, 2) < 5.0)) J(2, 2) = 1.0;
    if (fit_tension && !(J(3, 3) < -0.1 && J(3, 3) > -5.0)) J(3, 3) = -0.8;
    x = x_new;
    y = y_new;
    current = evaluated.size() - 1;
  }
  // the last state decides whether nu and sigma_t are within reach
  update_reach(x, y, true);
  result.best = 0;
  for (std::size_t k = 1; k < result.history.size(); ++k)
    if (elastic[k] && (!elastic[result.best] || error(result.history[k].mean) <= error(result.history[result.best].mean)))
      result.best = k;
  result.converged = error(result.final().mean) <= 1.0;
  result.material = with_micro(start, result.final().micro);
  result.fitted_tension = fit_tension;
  result.jacobian.assign(static_cast<std::size_t>(n), std::vector<double>(static_cast<std::size_t>(n)));
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) result.jacobian[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = J(a, b);
  result.runs = std::move(evaluated[result.best].runs);
  result.tension_runs = std::move(evaluated[result.best].tension_runs);

  if (!result.poisson_reachable && !o.poisson_sweep.empty()) {
    for (double kappa : o.poisson_sweep) {
      MicroParameters q = result.final().micro;
      q.stiffness_ratio = kappa;
      const Evaluated e = evaluate(uniaxial, nullptr, start, q, o.parallel);
      log_evaluation(o.log, "nu ceiling, kappa " + format_double(kappa), e.e);
      result.poisson_ceiling.emplace_back(kappa, e.e.mean.poisson_ratio);
    }
  }
  return result;
}

void run_in_parallel(std::size_t count, int parallel, const std::function<void(std::size_t)>& job) {
  for_each_parallel(count, parallel, job);
}

Evaluation evaluate_material(const LabSpecimens& uniaxial, const LabSpecimens* tension, const Material& m, int parallel) {
  return evaluate(uniaxial, tension, m, micro_of(m), parallel).e;
}

LabCorrection correct_lab_fit(const LabSpecimens& uniaxial, const LabSpecimens* tension, const Material& m,
                              const CalibrationResult& fit, const CalibrationOptions& o) {
  const bool with_tension = fit.fitted_tension && tension;
  const int n = with_tension ? 4 : 3;
  if (fit.jacobian.size() < static_cast<std::size_t>(n)) throw std::logic_error("correct_lab_fit: the fit has no Jacobian");
  LabCorrection c;
  c.before = evaluate_material(uniaxial, with_tension ? tension : nullptr, m, o.parallel);
  const Eigen::VectorXd r = lab_coordinates(o.target, with_tension) - lab_coordinates(c.before.mean, with_tension);
  Eigen::MatrixXd J(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) J(a, b) = fit.jacobian[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)];
  Eigen::VectorXd dx = J.fullPivLu().solve(r);
  if (!dx.allFinite()) dx.setZero();
  // the calibration's step limits; kappa and phi-bar within their bounds
  dx[0] = std::clamp(dx[0], -std::log(3.0), std::log(3.0));
  dx[1] = std::clamp(dx[1], -std::log(2.0), std::log(2.0));
  dx[2] = std::clamp(dx[2], -std::log(3.0), std::log(3.0));
  MicroParameters p = micro_of(m);
  p.modulus *= std::exp(dx[0]);
  p.stiffness_ratio = std::clamp(p.stiffness_ratio * std::exp(dx[1]), o.stiffness_ratio_min, o.stiffness_ratio_max);
  p.strength *= std::exp(dx[2]);
  if (with_tension) {
    constexpr double deg = pi / 180.0;
    const double tan_phi = std::tan(m.bond.friction_angle * deg) * std::exp(std::clamp(dx[3], -std::log(2.0), std::log(2.0)));
    p.friction_angle = std::clamp(std::atan(tan_phi) / deg, o.friction_angle_min, o.friction_angle_max);
  }
  c.material = with_micro(m, p);
  return c;
}

}  // namespace agglo
