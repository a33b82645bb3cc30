// `agglo calibrate`: reads a calibration config, runs the two-step fit of the validation room's
// calibrate() on its laboratory specimens and writes calibration.json, the calibrated material
// and the final stress-strain records. The command's side of the calibration (files, logs,
// exit code); the fit itself is in validation/src/calibration.cpp.
#include "calibrate.hpp"

#include "calibrate_impact.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>
#include <ostream>
#include <sstream>

#include "agglo/csv_units.hpp"
#include "agglo/calibration.hpp"
#include "agglo/json.hpp"
#include "agglo/provenance.hpp"

namespace agglo {

namespace fs = std::filesystem;

namespace {

JsonObject macro_json(const MacroProperties& m) {
  JsonObject j;
  j.set("youngs_modulus", m.youngs_modulus).set("poisson_ratio", m.poisson_ratio).set("ucs", m.ucs);
  if (m.direct_tensile_strength > 0.0) j.set("direct_tensile_strength", m.direct_tensile_strength);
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
      .set("bond.cohesion_std", m.bond.cohesion_std)
      .set("bond.friction_angle", m.bond.friction_angle);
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
  o.target.direct_tensile_strength = cfg.direct_tensile_strength;
  o.tolerance_direct_tensile_strength = cfg.tolerance_direct_tensile_strength;
  o.friction_angle_min = cfg.friction_angle_min;
  o.friction_angle_max = cfg.friction_angle_max;
  o.parallel = static_cast<int>(cfg.parallel);
  o.poisson_sweep = cfg.poisson_sweep;
  o.log = &log;

  log << "calibrate: " << path << " -> " << out << "; " << cfg.seeds.size() << " seeds, uniaxial case " << cfg.uniaxial
      << "\n";
  const LabSpecimens specimens = prepare_specimens(u, cfg.seeds, o.parallel);
  log << "calibrate: " << specimens.particles.size() << " uniaxial specimens ready ("
      << (specimens.particles.empty() ? 0 : specimens.particles[0].size()) << " particles in the first)\n";
  const bool fit_tension = cfg.direct_tensile_strength > 0.0;
  LabSpecimens tension_specimens;
  if (fit_tension) {
    tension_specimens = prepare_specimens(d, cfg.seeds, o.parallel);
    log << "calibrate: fitting the bond friction angle to the direct tensile strength on " << cfg.tension << "\n";
  }
  const CalibrationResult result = calibrate(specimens, start, o, fit_tension ? &tension_specimens : nullptr);
  const Evaluation& fin = result.final();

  const std::vector<LabResult>& final_runs = result.runs;
  for (std::size_t i = 0; i < final_runs.size(); ++i)
    write_stress_strain_csv((fs::path(out) / "final" / ("uniaxial_s" + std::to_string(cfg.seeds[i]) + ".csv")).string(),
                            final_runs[i]);

  // tensile strengths with the fitted material: the Brazilian disc's, reported against, not
  // fitted (the model's disc crushes under its platens: docs/validation.md), and the direct one,
  // fitted or reported
  struct Tensile {
    std::vector<double> per_seed;
    double mean = 0.0, std = 0.0;
  };
  auto tensile_of = [&](const std::vector<LabResult>& runs, const char* name) {
    Tensile t;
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
  auto tensile_runs = [&](CaseConfig& c, const char* name) {
    c.material = result.material;
    const LabSpecimens specimens_t = prepare_specimens(c, cfg.seeds, o.parallel);
    return tensile_of(run_on_specimens(specimens_t, result.material, o.parallel), name);
  };
  Tensile brazilian, direct;
  log.precision(4);
  if (!cfg.brazilian.empty()) {
    brazilian = tensile_runs(b, "brazilian");
    log << "calibrate: Brazilian tensile strength " << brazilian.mean / 1e6 << " MPa (seed std " << brazilian.std / 1e6
        << " MPa), sigma_t / UCS = " << brazilian.mean / fin.mean.ucs << "\n";
  }
  if (!cfg.tension.empty()) {
    direct = fit_tension ? tensile_of(result.tension_runs, "tension") : tensile_runs(d, "tension");
    log << "calibrate: direct tensile strength " << direct.mean / 1e6 << " MPa (seed std " << direct.std / 1e6
        << " MPa), UCS / sigma_t = " << fin.mean.ucs / direct.mean << "\n";
  }

  // The fit's specimens were packed with the case's material, a user's are packed with the fitted
  // one, and P&C's genesis depends on the contact modulus (the overlaps at its isotropic stress):
  // a seed names a packing only together with it. So the fitted material is rerun on packings of
  // its own, the same seeds: what a user of the result gets (seam 13: UCS 7.59 MPa on the fit's
  // packings, 7.67 on its own, 8.06 on the rounded material file's; docs/validation.md).
  std::optional<Evaluation> own;
  // "E ... GPa, nu ..., UCS ... MPa[, direct sigma_t ... MPa]", for the log and material.toml
  auto properties_text = [&](const MacroProperties& p) {
    std::ostringstream t;
    t.precision(4);
    t << "E " << p.youngs_modulus / 1e9 << " GPa, nu " << p.poisson_ratio << ", UCS " << p.ucs / 1e6 << " MPa";
    if (fit_tension) t << ", direct sigma_t " << p.direct_tensile_strength / 1e6 << " MPa";
    return t.str();
  };
  if (cfg.check_own_packings) {
    auto packed_with_result = [&](CaseConfig c, const char* file) {
      c.material = result.material;
      c.specimen.cache = (fs::path(out) / "cache" / file).string();
      return prepare_specimens(c, cfg.seeds, o.parallel);
    };
    const LabSpecimens own_uniaxial = packed_with_result(u, "uniaxial_own.h5");
    std::optional<LabSpecimens> own_tension;
    if (fit_tension) own_tension = packed_with_result(d, "tension_own.h5");
    own = evaluate_material(own_uniaxial, own_tension ? &*own_tension : nullptr, result.material, o.parallel);
    log << "calibrate: on packings of the fitted material itself: " << properties_text(own->mean) << " ("
        << cfg.seeds.size() << " seeds)\n";
  }

  // the second step: impact targets fitted by the unknowns compression leaves free
  std::optional<ImpactStepResult> impact;
  if (!cfg.impact_targets.empty()) {
    impact = run_impact_step(cfg, result, specimens, fit_tension ? &tension_specimens : nullptr, o, out, log);
    write_csv_with_units((fs::path(out) / "impact_iterations.csv").string(), impact_iterations_csv(*impact));
  }
  const Material& calibrated = impact ? impact->material : result.material;

  const std::string status = !result.converged           ? "not_converged"
                             : !result.poisson_reachable ? "converged_without_poisson_ratio"
                             : !result.tension_reachable ? "converged_without_direct_tensile_strength"
                                                         : "converged";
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
    if (fit_tension) m << " (target " << cfg.direct_tensile_strength / 1e6 << " MPa)";
    m << ".\n# Fitted: moduli (bond and contact scaled together), stiffness ratios, bond strengths (tensile and\n"
      << "# cohesion scaled together)" << (fit_tension ? ", the bond friction angle (to the direct tensile strength)" : "")
      << "; everything else from the start material.\n";
    if (own)
      m << "# On packings of its own (the same seeds packed with this material): " << properties_text(own->mean)
        << ".\n";
    if (impact) {
      const MacroProperties& a = impact->compression.mean;
      m << "# Impact step (" << impact->status << ", " << impact->fit.history.size() << " evaluations of "
        << cfg.impact_seeds.size() << " packings on " << cfg.impact_case << "):";
      for (std::size_t j = 0; j < impact->unknowns.size(); ++j)
        m << " " << impact->unknowns[j].name << " " << impact->fit.final().unknowns[j] << " (95 % "
          << impact->fit.low[j] << " to " << impact->fit.high[j] << ")";
      m << " fitted to";
      for (std::size_t k = 0; k < impact->targets.size(); ++k)
        m << (k ? ", " : " ") << impact->targets[k].label << " " << impact->targets[k].value;
      m << ";\n# the lab properties kept (one correction step of the lab fit): E " << a.youngs_modulus / 1e9 << " GPa, nu "
        << a.poisson_ratio << ", UCS " << a.ucs / 1e6 << " MPa (" << (impact->compression_met ? "met" : "missed")
        << ").\n";
    }
    m << "\n" << material_toml(calibrated);
    write_file_atomically((fs::path(out) / "material.toml").string(), m.str());
  }
  // iterations.csv
  {
    std::ostringstream c;
    c << "evaluation,bond_effective_modulus,stiffness_ratio,bond_tensile_strength,bond_friction_angle,youngs_modulus,"
         "poisson_ratio,ucs,direct_tensile_strength,youngs_modulus_std,poisson_ratio_std,ucs_std,"
         "direct_tensile_strength_std,seconds\n";
    for (std::size_t k = 0; k < result.history.size(); ++k) {
      const Evaluation& e = result.history[k];
      c << k << ',' << format_double(e.micro.modulus) << ',' << format_double(e.micro.stiffness_ratio) << ','
        << format_double(e.micro.strength) << ',' << format_double(e.micro.friction_angle.value_or(0.0)) << ','
        << format_double(e.mean.youngs_modulus) << ',' << format_double(e.mean.poisson_ratio) << ','
        << format_double(e.mean.ucs) << ',' << format_double(e.mean.direct_tensile_strength) << ','
        << format_double(e.std.youngs_modulus) << ',' << format_double(e.std.poisson_ratio) << ','
        << format_double(e.std.ucs) << ',' << format_double(e.std.direct_tensile_strength) << ','
        << format_double(e.seconds) << '\n';
    }
    write_csv_with_units((fs::path(out) / "iterations.csv").string(), c.str());
  }
  // calibration.json
  {
    // E, nu and UCS of an evaluation against their targets (mean, seed std, per seed), and its
    // direct sigma_t `with_direct`
    auto lab_targets = [&](const Evaluation& e, bool with_direct) {
      auto target = [&](double measured, double MacroProperties::*field, bool relative) {
        std::vector<double> per_seed;
        for (const auto& m : e.per_seed) per_seed.push_back(m.*field);
        return target_json(measured, e.mean.*field, e.std.*field, per_seed, relative);
      };
      JsonObject t;
      t.set("youngs_modulus", target(cfg.youngs_modulus, &MacroProperties::youngs_modulus, true));
      t.set("poisson_ratio", target(cfg.poisson_ratio, &MacroProperties::poisson_ratio, false));
      t.set("ucs", target(cfg.ucs, &MacroProperties::ucs, true));
      if (with_direct)
        t.set("direct_tensile_strength", target(cfg.direct_tensile_strength, &MacroProperties::direct_tensile_strength, true));
      return t;
    };
    JsonObject targets = lab_targets(fin, false);  // the direct sigma_t below, from its tension runs
    if (!brazilian.per_seed.empty()) {
      JsonObject t;
      if (cfg.tensile_strength > 0.0) t.set("measured", cfg.tensile_strength);
      t.set("achieved", brazilian.mean).set("seed_std", brazilian.std).set("per_seed", brazilian.per_seed);
      t.set("ratio_to_ucs", brazilian.mean / fin.mean.ucs).set("fitted", false);
      targets.set("tensile_strength", t);
    }
    if (!direct.per_seed.empty()) {
      JsonObject t;
      if (fit_tension)
        t = target_json(cfg.direct_tensile_strength, direct.mean, direct.std, direct.per_seed, true);
      else
        t.set("achieved", direct.mean).set("seed_std", direct.std).set("per_seed", direct.per_seed);
      t.set("ucs_ratio", fin.mean.ucs / direct.mean).set("fitted", fit_tension);
      if (fit_tension) t.set("reachable", result.tension_reachable);
      targets.set("direct_tensile_strength", t);
    }
    std::vector<JsonObject> history;
    for (const auto& e : result.history) {
      JsonObject h;
      h.set("bond_effective_modulus", e.micro.modulus)
          .set("stiffness_ratio", e.micro.stiffness_ratio)
          .set("bond_tensile_strength", e.micro.strength)
          .set("bond_friction_angle", e.micro.friction_angle.value_or(0.0))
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
        .set("micro_parameters", micro_json(calibrated))
        .set("start_micro_parameters", micro_json(start))
        .set("tolerance", JsonObject()
                              .set("youngs_modulus_relative", cfg.tolerance_youngs_modulus)
                              .set("poisson_ratio_absolute", cfg.tolerance_poisson_ratio)
                              .set("ucs_relative", cfg.tolerance_ucs)
                              .set("direct_tensile_strength_relative", cfg.tolerance_direct_tensile_strength))
        .set("history", history);
    if (!result.poisson_ceiling.empty()) {
      std::vector<double> k, nu;
      for (const auto& [kappa, v] : result.poisson_ceiling) {
        k.push_back(kappa);
        nu.push_back(v);
      }
      j.set("poisson_ceiling", JsonObject().set("stiffness_ratio", k).set("poisson_ratio", nu));
    }
    if (own) j.set("on_own_packings", lab_targets(*own, fit_tension));
    if (impact) j.set("impact", impact_step_json(cfg, *impact));
    j.set("particles", static_cast<std::uint64_t>(specimens.particles.empty() ? 0 : specimens.particles[0].size()))
        .set("strain_rate", u.test.strain_rate)
        .set("wall_clock_seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count())
        .set("provenance", provenance_json());
    write_file_atomically((fs::path(out) / "calibration.json").string(), j.str() + "\n");
  }
  log.precision(4);
  log << "calibrate: " << status << "; E " << fin.mean.youngs_modulus / 1e9 << " GPa (target " << cfg.youngs_modulus / 1e9
      << "), nu " << fin.mean.poisson_ratio << " (" << cfg.poisson_ratio << "), UCS " << fin.mean.ucs / 1e6 << " MPa ("
      << cfg.ucs / 1e6 << ")";
  if (fit_tension)
    log << ", direct sigma_t " << fin.mean.direct_tensile_strength / 1e6 << " MPa (" << cfg.direct_tensile_strength / 1e6
        << ") at phi-bar " << result.material.bond.friction_angle << " deg";
  log << "; wrote " << out << "/material.toml, calibration.json\n";
  if (fit_tension && !result.tension_reachable)
    log << "calibrate: the direct tensile strength " << cfg.direct_tensile_strength / 1e6
        << " MPa is out of reach within friction angles [" << cfg.friction_angle_min << ", " << cfg.friction_angle_max
        << "] degrees\n";
  if (!result.poisson_reachable) {
    log << "calibrate: Poisson's ratio " << cfg.poisson_ratio << " is out of reach within stiffness ratio ["
        << cfg.stiffness_ratio_min << ", " << cfg.stiffness_ratio_max << "]";
    for (const auto& [kappa, v] : result.poisson_ceiling) log << "; kappa " << kappa << ": nu " << v;
    log << "\n";
  }
  return 0;
}

}  // namespace agglo
