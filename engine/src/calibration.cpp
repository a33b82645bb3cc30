#include "agglo/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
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
  return m;
}

MicroParameters micro_of(const Material& m) {
  return {m.bond.effective_modulus, m.bond.stiffness_ratio, m.bond.tensile_strength};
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

struct Evaluated {
  Evaluation e;
  std::vector<LabResult> runs;
};

Evaluated evaluate(const LabSpecimens& s, const Material& start, const MicroParameters& p, int parallel) {
  const auto t0 = std::chrono::steady_clock::now();
  Evaluated out;
  out.e.micro = p;
  out.runs = run_on_specimens(s, with_micro(start, p), parallel);
  const double n = static_cast<double>(out.runs.size());
  for (const auto& r : out.runs) {
    out.e.per_seed.push_back({r.youngs_modulus, r.poisson_ratio, r.peak_stress});
    out.e.mean.youngs_modulus += r.youngs_modulus / n;
    out.e.mean.poisson_ratio += r.poisson_ratio / n;
    out.e.mean.ucs += r.peak_stress / n;
  }
  if (out.runs.size() > 1) {
    for (const auto& m : out.e.per_seed) {
      out.e.std.youngs_modulus += std::pow(m.youngs_modulus - out.e.mean.youngs_modulus, 2) / (n - 1);
      out.e.std.poisson_ratio += std::pow(m.poisson_ratio - out.e.mean.poisson_ratio, 2) / (n - 1);
      out.e.std.ucs += std::pow(m.ucs - out.e.mean.ucs, 2) / (n - 1);
    }
    out.e.std.youngs_modulus = std::sqrt(out.e.std.youngs_modulus);
    out.e.std.poisson_ratio = std::sqrt(out.e.std.poisson_ratio);
    out.e.std.ucs = std::sqrt(out.e.std.ucs);
  }
  out.e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!(out.e.mean.youngs_modulus > 0.0) || !(out.e.mean.ucs > 0.0) || !std::isfinite(out.e.mean.poisson_ratio))
    throw SimulationError("calibration: a uniaxial test gave no modulus or strength (E = " +
                          format_double(out.e.mean.youngs_modulus) + " Pa, UCS = " + format_double(out.e.mean.ucs) +
                          " Pa); check the specimen and [test] settings");
  return out;
}

void log_evaluation(std::ostream* log, const std::string& what, const Evaluation& e) {
  if (!log) return;
  std::ostringstream s;
  s.precision(4);
  s << "calibrate: " << what << ": E-bar " << e.micro.modulus / 1e9 << " GPa, kappa " << e.micro.stiffness_ratio
    << ", sigma-bar_c " << e.micro.strength / 1e6 << " MPa -> E " << e.mean.youngs_modulus / 1e9 << " GPa, nu "
    << e.mean.poisson_ratio << ", UCS " << e.mean.ucs / 1e6 << " MPa (" << e.seconds << " s)\n";
  *log << s.str() << std::flush;
}

}  // namespace

CalibrationResult calibrate(const LabSpecimens& uniaxial, const Material& start, const CalibrationOptions& o) {
  const MacroProperties& target = o.target;
  CalibrationResult result;
  const double kmin = std::log(o.stiffness_ratio_min), kmax = std::log(o.stiffness_ratio_max);
  auto y_of = [](const MacroProperties& m) {
    return Eigen::Vector3d(std::log(m.youngs_modulus), m.poisson_ratio, std::log(m.ucs));
  };
  const Eigen::Vector3d y_target = y_of(target);
  // error in units of the tolerances; nu left out once it is out of reach
  auto error = [&](const MacroProperties& m, bool with_nu) {
    double e = std::max(std::abs(m.youngs_modulus / target.youngs_modulus - 1.0) / o.tolerance_youngs_modulus,
                        std::abs(m.ucs / target.ucs - 1.0) / o.tolerance_ucs);
    if (with_nu) e = std::max(e, std::abs(m.poisson_ratio - target.poisson_ratio) / o.tolerance_poisson_ratio);
    return e;
  };

  MicroParameters p = micro_of(start);
  Eigen::Vector3d x(std::log(p.modulus), std::clamp(std::log(p.stiffness_ratio), kmin, kmax), std::log(p.strength));
  p.stiffness_ratio = std::exp(x[1]);
  Evaluated current = evaluate(uniaxial, start, p, o.parallel);
  log_evaluation(o.log, "start", current.e);
  result.history.push_back(current.e);
  std::vector<std::vector<LabResult>> runs = {current.runs};
  Eigen::Vector3d y = y_of(current.e.mean);
  Eigen::Matrix3d J = Eigen::Vector3d(1.0, 0.1, 1.0).asDiagonal();
  const double tol_nu = o.tolerance_poisson_ratio;

  for (int it = 1; it <= o.iterations; ++it) {
    // nu out of reach: kappa at a bound with nu still on the wrong side of the target
    const bool at_max = x[1] >= kmax - 1e-12, at_min = x[1] <= kmin + 1e-12;
    if ((at_max && y[1] < target.poisson_ratio - tol_nu) || (at_min && y[1] > target.poisson_ratio + tol_nu))
      result.poisson_reachable = false;
    else if (!at_max && !at_min)
      result.poisson_reachable = true;
    if (error(current.e.mean, result.poisson_reachable) <= 1.0) break;

    const Eigen::Vector3d r = y_target - y;
    Eigen::Vector3d dx = J.fullPivLu().solve(r);
    dx[1] = std::clamp(dx[1], -std::log(2.0), std::log(2.0));
    const double k_new = std::clamp(x[1] + dx[1], kmin, kmax);
    if (k_new != x[1] + dx[1] || !result.poisson_reachable) {
      // kappa pinned: the other two from the 2x2 system with its step fixed
      dx[1] = result.poisson_reachable ? k_new - x[1] : 0.0;
      Eigen::Matrix2d Js;
      Js << J(0, 0), J(0, 2), J(2, 0), J(2, 2);
      const Eigen::Vector2d rs(r[0] - J(0, 1) * dx[1], r[2] - J(2, 1) * dx[1]);
      const Eigen::Vector2d d = Js.fullPivLu().solve(rs);
      dx[0] = d[0];
      dx[2] = d[1];
    }
    dx[0] = std::clamp(dx[0], -std::log(3.0), std::log(3.0));
    dx[2] = std::clamp(dx[2], -std::log(3.0), std::log(3.0));
    const Eigen::Vector3d x_new = x + dx;
    p = {std::exp(x_new[0]), std::exp(x_new[1]), std::exp(x_new[2])};
    Evaluated next = evaluate(uniaxial, start, p, o.parallel);
    log_evaluation(o.log, "iteration " + std::to_string(it), next.e);
    const Eigen::Vector3d y_new = y_of(next.e.mean);
    // Broyden's good update, then keep the diagonal of the physics' sign and size
    const Eigen::Vector3d step = x_new - x;
    if (step.squaredNorm() > 0.0) J += ((y_new - y) - J * step) * step.transpose() / step.squaredNorm();
    if (!(J(0, 0) > 0.2 && J(0, 0) < 5.0)) J(0, 0) = 1.0;
    if (!(J(1, 1) > 0.005 && J(1, 1) < 1.0)) J(1, 1) = 0.1;
    if (!(J(2, 2) > 0.2 && J(2, 2) < 5.0)) J(2, 2) = 1.0;
    x = x_new;
    y = y_new;
    current = std::move(next);
    result.history.push_back(current.e);
    runs.push_back(current.runs);
  }
  // the last state decides whether nu is within reach
  {
    const bool at_max = x[1] >= kmax - 1e-12, at_min = x[1] <= kmin + 1e-12;
    if ((at_max && y[1] < target.poisson_ratio - tol_nu) || (at_min && y[1] > target.poisson_ratio + tol_nu))
      result.poisson_reachable = false;
  }
  result.best = 0;
  for (std::size_t k = 1; k < result.history.size(); ++k)
    if (error(result.history[k].mean, result.poisson_reachable) <= error(result.history[result.best].mean, result.poisson_reachable))
      result.best = k;
  result.converged = error(result.final().mean, result.poisson_reachable) <= 1.0;
  result.material = with_micro(start, result.final().micro);
  result.runs = std::move(runs[result.best]);

  if (!result.poisson_reachable && !o.poisson_sweep.empty()) {
    for (double kappa : o.poisson_sweep) {
      MicroParameters q = result.final().micro;
      q.stiffness_ratio = kappa;
      const Evaluated e = evaluate(uniaxial, start, q, o.parallel);
      log_evaluation(o.log, "nu ceiling, kappa " + format_double(kappa), e.e);
      result.poisson_ceiling.emplace_back(kappa, e.e.mean.poisson_ratio);
    }
  }
  return result;
}

namespace {

JsonObject macro_json(const MacroProperties& m) {
  JsonObject j;
  j.set("youngs_modulus", m.youngs_modulus).set("poisson_ratio", m.poisson_ratio).set("ucs", m.ucs);
  return j;
}

JsonObject micro_json(const Material& m) {
  JsonObject j;
  j.set("contact.effective_modulus", m.contact.effective_modulus)
      .set("contact.stiffness_ratio", m.contact.stiffness_ratio)
      .set("bond.effective_modulus", m.bond.effective_modulus)
      .set("bond.stiffness_ratio", m.bond.stiffness_ratio)
      .set("bond.tensile_strength", m.bond.tensile_strength)
      .set("bond.cohesion", m.bond.cohesion)
      .set("bond.tensile_strength_std", m.bond.tensile_strength_std)
      .set("bond.cohesion_std", m.bond.cohesion_std);
  return j;
}

JsonObject target_json(double measured, double achieved, double seed_std, const std::vector<double>& per_seed,
                       bool relative) {
  JsonObject j;
  j.set("measured", measured).set("achieved", achieved);
  if (relative)
    j.set("relative_error", achieved / measured - 1.0);
  else
    j.set("error", achieved - measured);
  j.set("seed_std", seed_std).set("seed_cv", achieved != 0.0 ? seed_std / std::abs(achieved) : 0.0).set("per_seed", per_seed);
  return j;
}

}  // namespace

int run_calibration(const std::string& path, const std::string& out_override, std::ostream& log) {
  const auto t0 = std::chrono::steady_clock::now();
  const CalibrationConfig cfg = read_calibration_config(path);
  CaseConfig u = read_case_config(cfg.uniaxial, cfg.set);
  if (u.test.kind != TestKind::uniaxial)
    throw InputError(path + ": [calibration] uniaxial = " + cfg.uniaxial + " is not a [test] kind = \"uniaxial\" case");
  CaseConfig b, d;
  if (!cfg.brazilian.empty()) {
    b = read_case_config(cfg.brazilian, cfg.set);
    if (b.test.kind != TestKind::brazilian)
      throw InputError(path + ": [calibration] brazilian = " + cfg.brazilian + " is not a [test] kind = \"brazilian\" case");
  }
  if (!cfg.tension.empty()) {
    d = read_case_config(cfg.tension, cfg.set);
    if (d.test.kind != TestKind::tension)
      throw InputError(path + ": [calibration] tension = " + cfg.tension + " is not a [test] kind = \"tension\" case");
  }
  const std::string out = out_override.empty() ? cfg.out : out_override;
  fs::create_directories(fs::path(out) / "cache");
  fs::create_directories(fs::path(out) / "final");
  // the specimens of every seed are packed once and kept with the calibration
  u.specimen.cache = (fs::path(out) / "cache" / "uniaxial.h5").string();
  if (!cfg.brazilian.empty()) b.specimen.cache = (fs::path(out) / "cache" / "brazilian.h5").string();
  if (!cfg.tension.empty()) d.specimen.cache = (fs::path(out) / "cache" / "tension.h5").string();

  MicroParameters p0 = micro_of(u.material);
  if (cfg.start_modulus > 0.0) p0.modulus = cfg.start_modulus;
  if (cfg.start_stiffness_ratio > 0.0) p0.stiffness_ratio = cfg.start_stiffness_ratio;
  if (cfg.start_strength > 0.0) p0.strength = cfg.start_strength;
  const Material base = u.material;
  const Material start = with_micro(base, p0);

  CalibrationOptions o;
  o.target = {cfg.youngs_modulus, cfg.poisson_ratio, cfg.ucs};
  o.tolerance_youngs_modulus = cfg.tolerance_youngs_modulus;
  o.tolerance_poisson_ratio = cfg.tolerance_poisson_ratio;
  o.tolerance_ucs = cfg.tolerance_ucs;
  o.iterations = static_cast<int>(cfg.iterations);
  o.stiffness_ratio_min = cfg.stiffness_ratio_min;
  o.stiffness_ratio_max = cfg.stiffness_ratio_max;
  o.parallel = static_cast<int>(cfg.parallel);
  o.poisson_sweep = cfg.poisson_sweep;
  o.log = &log;

  log << "calibrate: " << path << " -> " << out << "; " << cfg.seeds.size() << " seeds, uniaxial case " << cfg.uniaxial
      << "\n";
  const LabSpecimens specimens = prepare_specimens(u, cfg.seeds, o.parallel);
  log << "calibrate: " << specimens.particles.size() << " uniaxial specimens ready ("
      << (specimens.particles.empty() ? 0 : specimens.particles[0].size()) << " particles in the first)\n";
  const CalibrationResult result = calibrate(specimens, start, o);
  const Evaluation& fin = result.final();

  const std::vector<LabResult>& final_runs = result.runs;
  for (std::size_t i = 0; i < final_runs.size(); ++i)
    write_stress_strain_csv((fs::path(out) / "final" / ("uniaxial_s" + std::to_string(cfg.seeds[i]) + ".csv")).string(),
                            final_runs[i]);

  // tensile strengths with the fitted material, reported against, not fitted: the Brazilian
  // disc's and the direct one (the model's disc crushes under its platens: docs/validation.md)
  struct Tensile {
    std::vector<double> per_seed;
    double mean = 0.0, std = 0.0;
  };
  auto tensile_runs = [&](CaseConfig& c, const char* name) {
    Tensile t;
    c.material = result.material;
    const LabSpecimens specimens_t = prepare_specimens(c, cfg.seeds, o.parallel);
    const std::vector<LabResult> runs = run_on_specimens(specimens_t, result.material, o.parallel);
    for (std::size_t i = 0; i < runs.size(); ++i) {
      t.per_seed.push_back(runs[i].tensile_strength);
      t.mean += runs[i].tensile_strength / static_cast<double>(runs.size());
      write_stress_strain_csv(
          (fs::path(out) / "final" / (std::string(name) + "_s" + std::to_string(cfg.seeds[i]) + ".csv")).string(), runs[i]);
    }
    for (double x : t.per_seed)
      t.std += t.per_seed.size() > 1 ? (x - t.mean) * (x - t.mean) / static_cast<double>(t.per_seed.size() - 1) : 0.0;
    t.std = std::sqrt(t.std);
    return t;
  };
  Tensile brazilian, direct;
  log.precision(4);
  if (!cfg.brazilian.empty()) {
    brazilian = tensile_runs(b, "brazilian");
    log << "calibrate: Brazilian tensile strength " << brazilian.mean / 1e6 << " MPa (seed std " << brazilian.std / 1e6
        << " MPa), sigma_t / UCS = " << brazilian.mean / fin.mean.ucs << "\n";
  }
  if (!cfg.tension.empty()) {
    direct = tensile_runs(d, "tension");
    log << "calibrate: direct tensile strength " << direct.mean / 1e6 << " MPa (seed std " << direct.std / 1e6
        << " MPa), UCS / sigma_t = " << fin.mean.ucs / direct.mean << "\n";
  }

  const std::string status = result.converged ? (result.poisson_reachable ? "converged" : "converged_without_poisson_ratio")
                                              : "not_converged";
  // material.toml: usable as [material] file
  {
    std::ostringstream m;
    m.precision(4);
    m << "# Calibrated by `agglo calibrate " << path << "` (" << status << ", " << result.history.size()
      << " uniaxial evaluations of " << cfg.seeds.size() << " seeds on " << cfg.uniaxial << ").\n"
      << "# Targets: E " << cfg.youngs_modulus / 1e9 << " GPa, nu " << cfg.poisson_ratio << ", UCS " << cfg.ucs / 1e6
      << " MPa. Achieved (seed mean +- std): E " << fin.mean.youngs_modulus / 1e9 << " +- " << fin.std.youngs_modulus / 1e9
      << " GPa, nu " << fin.mean.poisson_ratio << " +- " << fin.std.poisson_ratio << ", UCS " << fin.mean.ucs / 1e6
      << " +- " << fin.std.ucs / 1e6 << " MPa";
    if (!brazilian.per_seed.empty())
      m << ", Brazilian sigma_t " << brazilian.mean / 1e6 << " +- " << brazilian.std / 1e6 << " MPa";
    if (!direct.per_seed.empty()) m << ", direct sigma_t " << direct.mean / 1e6 << " +- " << direct.std / 1e6 << " MPa";
    m << ".\n# Fitted: moduli (bond and contact scaled together), stiffness ratios, bond strengths (tensile and\n"
      << "# cohesion scaled together); everything else from the start material.\n\n"
      << material_toml(result.material);
    write_file_atomically((fs::path(out) / "material.toml").string(), m.str());
  }
  // iterations.csv
  {
    std::ostringstream c;
    c << "evaluation,bond_effective_modulus,stiffness_ratio,bond_tensile_strength,youngs_modulus,poisson_ratio,ucs,"
         "youngs_modulus_std,poisson_ratio_std,ucs_std,seconds\n";
    for (std::size_t k = 0; k < result.history.size(); ++k) {
      const Evaluation& e = result.history[k];
      c << k << ',' << format_double(e.micro.modulus) << ',' << format_double(e.micro.stiffness_ratio) << ','
        << format_double(e.micro.strength) << ',' << format_double(e.mean.youngs_modulus) << ','
        << format_double(e.mean.poisson_ratio) << ',' << format_double(e.mean.ucs) << ','
        << format_double(e.std.youngs_modulus) << ',' << format_double(e.std.poisson_ratio) << ','
        << format_double(e.std.ucs) << ',' << format_double(e.seconds) << '\n';
    }
    write_file_atomically((fs::path(out) / "iterations.csv").string(), c.str());
  }
  // calibration.json
  {
    auto column = [&](auto get) {
      std::vector<double> v;
      for (const auto& m : fin.per_seed) v.push_back(get(m));
      return v;
    };
    JsonObject targets;
    targets.set("youngs_modulus", target_json(cfg.youngs_modulus, fin.mean.youngs_modulus, fin.std.youngs_modulus,
                                              column([](const MacroProperties& m) { return m.youngs_modulus; }), true));
    targets.set("poisson_ratio", target_json(cfg.poisson_ratio, fin.mean.poisson_ratio, fin.std.poisson_ratio,
                                             column([](const MacroProperties& m) { return m.poisson_ratio; }), false));
    targets.set("ucs", target_json(cfg.ucs, fin.mean.ucs, fin.std.ucs, column([](const MacroProperties& m) { return m.ucs; }), true));
    if (!brazilian.per_seed.empty()) {
      JsonObject t;
      if (cfg.tensile_strength > 0.0) t.set("measured", cfg.tensile_strength);
      t.set("achieved", brazilian.mean).set("seed_std", brazilian.std).set("per_seed", brazilian.per_seed);
      t.set("ratio_to_ucs", brazilian.mean / fin.mean.ucs).set("fitted", false);
      targets.set("tensile_strength", t);
    }
    if (!direct.per_seed.empty()) {
      JsonObject t;
      t.set("achieved", direct.mean).set("seed_std", direct.std).set("per_seed", direct.per_seed);
      t.set("ucs_ratio", fin.mean.ucs / direct.mean).set("fitted", false);
      targets.set("direct_tensile_strength", t);
    }
    std::vector<JsonObject> history;
    for (const auto& e : result.history) {
      JsonObject h;
      h.set("bond_effective_modulus", e.micro.modulus)
          .set("stiffness_ratio", e.micro.stiffness_ratio)
          .set("bond_tensile_strength", e.micro.strength)
          .set("mean", macro_json(e.mean))
          .set("seed_std", macro_json(e.std))
          .set("seconds", e.seconds);
      history.push_back(h);
    }
    std::vector<double> seeds;
    for (auto s : cfg.seeds) seeds.push_back(static_cast<double>(s));
    JsonObject j;
    j.set("status", status)
        .set("converged", result.converged)
        .set("poisson_ratio_reachable", result.poisson_reachable)
        .set("evaluations", static_cast<std::uint64_t>(result.history.size()))
        .set("best_evaluation", static_cast<std::uint64_t>(result.best))
        .set("seeds", seeds)
        .set("targets", targets)
        .set("micro_parameters", micro_json(result.material))
        .set("start_micro_parameters", micro_json(start))
        .set("tolerance", JsonObject()
                              .set("youngs_modulus_relative", cfg.tolerance_youngs_modulus)
                              .set("poisson_ratio_absolute", cfg.tolerance_poisson_ratio)
                              .set("ucs_relative", cfg.tolerance_ucs))
        .set("history", history);
    if (!result.poisson_ceiling.empty()) {
      std::vector<double> k, nu;
      for (const auto& [kappa, v] : result.poisson_ceiling) {
        k.push_back(kappa);
        nu.push_back(v);
      }
      j.set("poisson_ceiling", JsonObject().set("stiffness_ratio", k).set("poisson_ratio", nu));
    }
    j.set("particles", static_cast<std::uint64_t>(specimens.particles.empty() ? 0 : specimens.particles[0].size()))
        .set("strain_rate", u.test.strain_rate)
        .set("wall_clock_seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    write_file_atomically((fs::path(out) / "calibration.json").string(), j.str() + "\n");
  }
  log.precision(4);
  log << "calibrate: " << status << "; E " << fin.mean.youngs_modulus / 1e9 << " GPa (target " << cfg.youngs_modulus / 1e9
      << "), nu " << fin.mean.poisson_ratio << " (" << cfg.poisson_ratio << "), UCS " << fin.mean.ucs / 1e6 << " MPa ("
      << cfg.ucs / 1e6 << "); wrote " << out << "/material.toml, calibration.json\n";
  if (!result.poisson_reachable) {
    log << "calibrate: Poisson's ratio " << cfg.poisson_ratio << " is out of reach within stiffness ratio ["
        << cfg.stiffness_ratio_min << ", " << cfg.stiffness_ratio_max << "]";
    for (const auto& [kappa, v] : result.poisson_ceiling) log << "; kappa " << kappa << ": nu " << v;
    log << "\n";
  }
  return 0;
}

}  // namespace agglo
