#include "calibrate_impact.hpp"

#include "null_stream.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <ostream>
#include <sstream>

#include "agglo/fragment_sink.hpp"
#include "agglo/impact_case.hpp"
#include "agglo/json.hpp"

namespace agglo {

namespace fs = std::filesystem;

namespace {

// A lump breaks when less than this fraction of its mass stays in its largest fragment (the
// breakage probability of Vogel & Peukert's tests, campaign_report's convention).
constexpr double broken_below = 0.8;

// One impact condition of the targets: the impact case with its shape, size, mode and velocity.
struct Condition {
  std::string label;  // shape_mode_vV_dD
  CaseConfig config;
  std::vector<std::size_t> targets;  // indices into the targets measured at it
};

std::string condition_label(const CaseConfig& c) {
  std::ostringstream s;
  s << c.specimen.shape << "_" << c.impact.mode << "_v" << format_double(c.impact.velocity) << "_d"
    << format_double(c.specimen.equivalent_diameter * 1e3) << "mm";
  return s.str();
}

// The quantity of one replicate's run.
double replicate_value(const std::string& quantity, const RunSummary& r, const FragmentReport& f, const CaseConfig& c) {
  if (quantity == "damage_ratio") return r.damage_ratio;
  if (quantity == "mass_fraction_broken") return 1.0 - f.largest_fragment_mass_fraction;
  if (quantity == "breakage_probability") return f.largest_fragment_mass_fraction < broken_below ? 1.0 : 0.0;
  if (quantity == "t10") return f.t10;
  if (quantity == "max_wall_force") return r.max_wall_force;
  if (quantity == "restitution") {
    // the rebound of the centre of mass over the normal approach speed (the wall's normal is +z)
    double mass = 0.0, momentum = 0.0;
    for (const Fragment& x : f.fragments) {
      mass += x.mass;
      momentum += x.mass * x.velocity.z();
    }
    const double approach = c.impact.velocity * std::cos(c.impact.angle * pi / 180.0);
    return mass > 0.0 && approach > 0.0 ? momentum / mass / approach : 0.0;
  }
  throw std::logic_error("unknown impact quantity " + quantity);
}

bool within(double achieved, double target, double tolerance, bool relative) {
  return relative ? std::abs(achieved / target - 1.0) <= tolerance : std::abs(achieved - target) <= tolerance;
}

}  // namespace

ImpactStepResult run_impact_step(const CalibrationConfig& cfg, const CalibrationResult& lab, const LabSpecimens& uniaxial,
                                 const LabSpecimens* tension, const CalibrationOptions& lab_options,
                                 const std::string& out, std::ostream& log) {
  ImpactStepResult result;
  // the conditions, each run once per evaluation for every target measured at it
  std::vector<Condition> conditions;
  for (std::size_t k = 0; k < cfg.impact_targets.size(); ++k) {
    const ImpactTargetConfig& t = cfg.impact_targets[k];
    std::vector<std::pair<std::string, std::string>> sets = cfg.set;
    if (!t.shape.empty()) sets.emplace_back("specimen.shape", t.shape);
    if (!t.mode.empty()) sets.emplace_back("impact.mode", t.mode);
    if (t.velocity > 0.0) sets.emplace_back("impact.velocity", format_double(t.velocity));
    if (t.equivalent_diameter > 0.0) sets.emplace_back("specimen.equivalent_diameter", format_double(t.equivalent_diameter));
    CaseConfig c;
    try {
      c = read_case_config(cfg.impact_case, sets);
    } catch (const InputError& e) {
      throw InputError(t.where + ": " + e.what());
    }
    if (c.test.kind != TestKind::impact)
      throw InputError(cfg.source + ": [calibration.impact] case = " + cfg.impact_case + " is not an impact case");
    if (c.specimen.shape == "particles")
      throw InputError(t.where + ": the impact case must pack its specimen (a shape), not read a particle file");
    if (c.impact.impacts != 1)
      throw InputError(t.where + ": impact targets are of single impacts (impact.impacts = 1)");
    c.output.render = false;
    c.output.movie = false;
    c.output.frame_interval = c.impact.duration;  // the fragments need the first and the last frame only
    const std::string label = condition_label(c);
    auto it = std::find_if(conditions.begin(), conditions.end(), [&](const Condition& x) { return x.label == label; });
    if (it == conditions.end()) {
      conditions.push_back({label, c, {}});
      it = conditions.end() - 1;
    }
    it->targets.push_back(k);
    ImpactFitTarget ft;
    ft.label = t.quantity + "@" + label;
    ft.value = t.value;
    ft.uncertainty = t.uncertainty;
    ft.tolerance = t.tolerance;
    result.targets.push_back(ft);
  }
  // the unknowns: named, or one per target quantity's default
  std::vector<std::string> names = cfg.impact_unknowns;
  if (names.empty())
    for (const auto& t : cfg.impact_targets) {
      const std::string u = default_impact_unknown(t.quantity);
      if (std::find(names.begin(), names.end(), u) == names.end()) names.push_back(u);
    }
  if (names.size() > result.targets.size())
    throw InputError(cfg.source + ": [calibration.impact] " + std::to_string(names.size()) + " unknowns need as many impact targets or more (there are " +
                     std::to_string(result.targets.size()) + ")");
  for (const auto& n : names) result.unknowns.push_back(impact_unknown_of(n, lab.material));

  // the packings: one per (shape, size, seed), packed once (in parallel) into the calibration's
  // cache, shared by the conditions that differ in velocity or mode only
  fs::create_directories(fs::path(out) / "cache");
  std::map<std::string, CaseConfig> packings;
  auto specimen_case = [&](const CaseConfig& base, std::int64_t seed) {
    CaseConfig c = base;
    c.specimen.seed = seed;
    std::ostringstream name;
    name << "impact_" << c.specimen.shape << "_" << format_double(c.specimen.equivalent_diameter * 1e3) << "mm_s" << seed
         << ".h5";
    c.specimen.cache = (fs::path(out) / "cache" / name.str()).string();
    return c;
  };
  for (const Condition& cond : conditions)
    for (std::int64_t seed : cfg.impact_seeds) {
      const CaseConfig c = specimen_case(cond.config, seed);
      packings.emplace(c.specimen.cache, c);
    }
  {
    std::vector<CaseConfig> list;
    for (const auto& [path, c] : packings) list.push_back(c);
    log << "calibrate: packing " << list.size() << " impact specimens (" << cfg.impact_seeds.size() << " seeds)\n";
    run_in_parallel(list.size(), lab_options.parallel, [&](std::size_t i) { case_specimen(list[i]); });
  }

  // the impact ensembles of one material: every (condition, seed) once, in parallel
  auto ensembles = [&](const Material& material) {
    const std::size_t seeds = cfg.impact_seeds.size();
    std::vector<RunSummary> summaries(conditions.size() * seeds);
    std::vector<FragmentReport> fragments(conditions.size() * seeds);
    run_in_parallel(summaries.size(), lab_options.parallel, [&](std::size_t i) {
      const Condition& cond = conditions[i / seeds];
      CaseConfig c = specimen_case(cond.config, cfg.impact_seeds[i % seeds]);
      c.material = material;
      validate(c.material);
      const fs::path dir = fs::path(out) / "impact" / (cond.label + "_s" + std::to_string(c.specimen.seed));
      FragmentSink sink(c.specimen.equivalent_diameter);
      NullBuffer null;
      std::ostream quiet(&null);
      RunControl control;
      control.checkpoints = false;
      summaries[i] = run_impact_case(c, dir.string(), quiet, {&sink}, {}, {}, control);
      fragments[i] = sink.report();
    });
    std::vector<EnsembleValue> values(result.targets.size());
    for (std::size_t ci = 0; ci < conditions.size(); ++ci)
      for (std::size_t k : conditions[ci].targets) {
        std::vector<double> x;
        for (std::size_t s = 0; s < seeds; ++s)
          x.push_back(replicate_value(cfg.impact_targets[k].quantity, summaries[ci * seeds + s],
                                      fragments[ci * seeds + s], conditions[ci].config));
        values[k] = ensemble_value(cfg.impact_targets[k].quantity, x);
      }
    return values;
  };
  // the evaluation of the fit: the unknowns applied, the compression targets kept by one step
  // of the lab fit's Jacobian from the calibrated point, the ensembles; each target's standard
  // error then carries the strength level's uncertainty too
  auto corrected_material = [&](const std::vector<double>& u, Evaluation* before) {
    Material m = lab.material;
    for (std::size_t j = 0; j < u.size(); ++j) m = apply_impact_unknown(m, result.unknowns[j].name, u[j]);
    LabCorrection corrected = correct_lab_fit(uniaxial, tension, m, lab, lab_options);
    if (before) *before = corrected.before;
    return corrected.material;
  };
  // the start's ensembles, measured for the level's sensitivity, serve the fit's first evaluation
  std::vector<double> start;
  for (const auto& x : result.unknowns) start.push_back(x.start);
  std::vector<EnsembleValue> start_values;
  Evaluation start_before;
  Material start_material;
  // the lab-corrected material of each evaluation, in the order of the fit's history (a failed
  // evaluation throws before it is kept)
  std::vector<Material> evaluated;
  auto evaluate = [&](const std::vector<double>& u) {
    Evaluation before;
    std::vector<EnsembleValue> values;
    Material material;
    if (u == start && !start_values.empty()) {
      values = start_values;
      before = start_before;
      material = start_material;
    } else {
      material = corrected_material(u, &before);
      values = ensembles(material);
    }
    result.lab_before.push_back(before);
    evaluated.push_back(material);
    for (std::size_t k = 0; k < values.size(); ++k)
      values[k].standard_error = std::hypot(values[k].standard_error, result.level_contribution[k]);
    return values;
  };

  // the strength level's uncertainty: the lab fit's UCS is a mean over its few specimens, and the
  // measured one over the tested ones; a lump of other packings breaks as a slightly stronger or
  // weaker material would. Its effect on each target: a finite difference of +10 % in the level.
  {
    const Evaluation& fin = lab.final();
    const double n = static_cast<double>(fin.per_seed.size());
    const double sim = n > 1 ? fin.std.ucs / std::sqrt(n) / fin.mean.ucs : 0.0;
    const double measured = cfg.uncertainty_ucs / cfg.ucs;
    result.level_sigma = std::hypot(sim, measured);
    const Material base = start_material = corrected_material(start, &start_before);
    constexpr double h = 0.1;  // ln(1.105): above the ensembles' chaos, within the level's reach
    MicroParameters p = micro_of(base);
    p.strength *= std::exp(h);
    const Material stronger = with_micro(base, p);
    const std::vector<EnsembleValue> a = ensembles(base), b = ensembles(stronger);
    start_values = a;
    for (std::size_t k = 0; k < a.size(); ++k) {
      result.level_sensitivity.push_back((b[k].mean - a[k].mean) / h);
      result.level_contribution.push_back(std::abs(result.level_sensitivity.back()) * result.level_sigma);
    }
    log.precision(4);
    log << "calibrate: strength level uncertainty " << 100.0 * result.level_sigma
        << " % (the lab fit's UCS over its seeds, and the measured one's); per target";
    for (std::size_t k = 0; k < a.size(); ++k)
      log << " " << result.targets[k].label << ": d/d ln(level) " << result.level_sensitivity[k] << ", +- "
          << result.level_contribution[k];
    log << "\n";
  }

  log << "calibrate: impact step: " << result.targets.size() << " targets at " << conditions.size()
      << " conditions, unknowns";
  for (const auto& u : result.unknowns) log << " " << u.name << " (start " << u.start << ")";
  log << ", " << cfg.impact_seeds.size() << " packings per ensemble\n";
  ImpactFitOptions fo;
  fo.iterations = static_cast<int>(cfg.impact_iterations);
  fo.log = &log;
  result.fit = fit_impact(evaluate, result.unknowns, result.targets, fo);

  // the returned material and its compression properties, reported against the lab targets
  const std::vector<double>& u = result.fit.final().unknowns;
  result.material = evaluated.at(result.fit.best);
  const bool with_tension = lab.fitted_tension && tension;
  result.compression = evaluate_material(uniaxial, with_tension ? tension : nullptr, result.material, lab_options.parallel);
  const MacroProperties& a = result.compression.mean;
  const MacroProperties& t = lab_options.target;
  result.compression_met =
      within(a.youngs_modulus, t.youngs_modulus, lab_options.tolerance_youngs_modulus, true) &&
      (!lab.poisson_reachable || within(a.poisson_ratio, t.poisson_ratio, lab_options.tolerance_poisson_ratio, false)) &&
      within(a.ucs, t.ucs, lab_options.tolerance_ucs, true) &&
      (!with_tension || !lab.tension_reachable ||
       within(a.direct_tensile_strength, t.direct_tensile_strength, lab_options.tolerance_direct_tensile_strength, true));
  const bool reach = std::find(result.fit.at_bound.begin(), result.fit.at_bound.end(), true) == result.fit.at_bound.end();
  result.status = result.fit.converged ? "converged" : !reach ? "out_of_reach" : "not_converged";
  log.precision(4);
  log << "calibrate: impact step " << result.status << ":";
  for (std::size_t j = 0; j < u.size(); ++j)
    log << " " << result.unknowns[j].name << " " << u[j] << " (95 % " << result.fit.interval << " interval "
        << result.fit.low[j] << (result.fit.open_low[j] ? " (open: the bound)" : "") << " to " << result.fit.high[j]
        << (result.fit.open_high[j] ? " (open: the bound)" : "") << ")";
  log << "; compression after it: E " << a.youngs_modulus / 1e9 << " GPa, nu " << a.poisson_ratio << ", UCS "
      << a.ucs / 1e6 << " MPa (" << (result.compression_met ? "targets met" : "targets missed") << ")\n";
  return result;
}

JsonObject impact_step_json(const CalibrationConfig& cfg, const ImpactStepResult& r) {
  const ImpactEvaluation& best = r.fit.final();
  JsonObject unknowns;
  for (std::size_t j = 0; j < r.unknowns.size(); ++j) {
    const double v = best.unknowns[j], se = r.fit.standard_error[j];
    JsonObject u;
    u.set("start", r.unknowns[j].start)
        .set("value", v)
        .set("standard_error", se)
        .set("low", r.fit.low[j])
        .set("high", r.fit.high[j])
        .set("low_open", static_cast<bool>(r.fit.open_low[j]))
        .set("high_open", static_cast<bool>(r.fit.open_high[j]))
        .set("interval", r.fit.interval)
        .set("lower_bound", r.unknowns[j].lower)
        .set("upper_bound", r.unknowns[j].upper)
        .set("at_bound", static_cast<bool>(r.fit.at_bound[j]));
    unknowns.set(r.unknowns[j].name, u);
  }
  std::vector<JsonObject> targets;
  for (std::size_t k = 0; k < r.targets.size(); ++k) {
    const ImpactTargetConfig& t = cfg.impact_targets[k];
    const EnsembleValue& v = best.values[k];
    JsonObject j;
    j.set("quantity", t.quantity)
        .set("condition", r.targets[k].label.substr(t.quantity.size() + 1))
        .set("unit", impact_quantity_unit(t.quantity))
        .set("measured", t.value)
        .set("uncertainty", t.uncertainty)
        .set("tolerance", t.tolerance)
        .set("achieved", v.mean)
        .set("standard_error", v.standard_error)
        .set("z", (v.mean - t.value) / std::max(std::hypot(v.standard_error, t.uncertainty), 1e-300))
        .set("per_replicate", v.per_replicate);
    targets.push_back(j);
  }
  std::vector<JsonObject> history;
  for (std::size_t e = 0; e < r.fit.history.size(); ++e) {
    const ImpactEvaluation& h = r.fit.history[e];
    JsonObject j;
    JsonObject u, v;
    for (std::size_t a = 0; a < r.unknowns.size(); ++a) u.set(r.unknowns[a].name, h.unknowns[a]);
    for (std::size_t k = 0; k < r.targets.size(); ++k) v.set(r.targets[k].label, h.values[k].mean);
    j.set("note", h.note).set("unknowns", u).set("values", v).set("seconds", h.seconds);
    if (e < r.lab_before.size()) j.set("ucs_before_correction", r.lab_before[e].mean.ucs);
    history.push_back(j);
  }
  std::vector<double> seeds;
  for (auto s : cfg.impact_seeds) seeds.push_back(static_cast<double>(s));
  const MacroProperties& a = r.compression.mean;
  JsonObject compression;
  compression.set("youngs_modulus", a.youngs_modulus)
      .set("poisson_ratio", a.poisson_ratio)
      .set("ucs", a.ucs)
      .set("youngs_modulus_seed_std", r.compression.std.youngs_modulus)
      .set("poisson_ratio_seed_std", r.compression.std.poisson_ratio)
      .set("ucs_seed_std", r.compression.std.ucs)
      .set("met", r.compression_met);
  if (a.direct_tensile_strength > 0.0) compression.set("direct_tensile_strength", a.direct_tensile_strength);
  JsonObject j;
  j.set("status", r.status)
      .set("converged", r.fit.converged)
      .set("case", cfg.impact_case)
      .set("seeds", seeds)
      .set("evaluations", static_cast<std::uint64_t>(r.fit.history.size()))
      .set("best_evaluation", static_cast<std::uint64_t>(r.fit.best))
      .set("unknowns", unknowns)
      .set("targets", targets)
      .set("compression", compression)
      .set("failures", [&] {
        std::vector<JsonObject> f;
        for (const auto& m : r.fit.failures) f.push_back(JsonObject().set("message", m));
        return f;
      }())
      .set("strength_level_uncertainty", r.level_sigma)
      .set("strength_level_sensitivity", r.level_sensitivity)
      .set("strength_level_contribution", r.level_contribution)
      .set("history", history);
  return j;
}

std::string impact_iterations_csv(const ImpactStepResult& r) {
  std::ostringstream c;
  c << "evaluation,note";
  for (const auto& u : r.unknowns) c << "," << u.name;
  for (const auto& t : r.targets) c << "," << t.label << "," << t.label << "_standard_error";
  c << ",ucs_before_correction,seconds\n";
  for (std::size_t e = 0; e < r.fit.history.size(); ++e) {
    const ImpactEvaluation& h = r.fit.history[e];
    c << e << "," << h.note;
    for (double x : h.unknowns) c << "," << format_double(x);
    for (const auto& v : h.values) c << "," << format_double(v.mean) << "," << format_double(v.standard_error);
    c << "," << (e < r.lab_before.size() ? format_double(r.lab_before[e].mean.ucs) : std::string()) << ","
      << format_double(h.seconds) << "\n";
  }
  return c.str();
}

}  // namespace agglo
