#include "campaign_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>

#include "agglo/breakage.hpp"
#include "agglo/csv.hpp"
#include "agglo/csv_units.hpp"
#include "agglo/ensemble.hpp"
#include "agglo/json.hpp"
#include "agglo/size_distribution.hpp"

namespace agglo {

namespace fs = std::filesystem;

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

std::string cell(double x) { return std::isfinite(x) ? format_double(x) : std::string(); }

// a reported quantity's unit, as summary.json's units say
std::string unit_of(const std::string& quantity) {
  const char* unit = summary_unit(quantity);
  return unit ? unit : "";
}

// 3 significant digits, for the words of study.md (the CSVs keep full precision)
std::string short_number(double x) {
  if (!std::isfinite(x)) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

using Condition = std::tuple<std::string, std::string, CampaignSetting>;  // shape, mode, setting

// Per condition and quantity, the values in the order of the seeds (NaN: not completed).
std::map<Condition, std::vector<std::vector<double>>> by_condition(const std::vector<CampaignRun>& runs,
                                                                   const std::vector<std::int64_t>& seeds) {
  std::map<Condition, std::vector<std::vector<double>>> v;
  const std::size_t nq = campaign_quantities().size();
  for (const auto& r : runs) {
    auto& c = v[{r.shape, r.mode, r.setting}];
    if (c.empty()) c.assign(nq, std::vector<double>(seeds.size(), nan));
    const auto seed = static_cast<std::size_t>(std::find(seeds.begin(), seeds.end(), r.seed) - seeds.begin());
    if (!r.completed || seed >= seeds.size()) continue;
    for (std::size_t q = 0; q < nq; ++q) c[q][seed] = r.values[q];
  }
  return v;
}

// The conditions in the order the campaign runs them.
std::vector<Condition> conditions_in_order(const std::vector<CampaignRun>& runs) {
  std::vector<Condition> order;
  for (const auto& r : runs) {
    const Condition c{r.shape, r.mode, r.setting};
    if (std::find(order.begin(), order.end(), c) == order.end()) order.push_back(c);
  }
  return order;
}

struct Comparison {
  CampaignSetting setting;
  std::size_t quantity;
  const char* kind;  // "mode" or "shape"
  std::string shape_a, mode_a, shape_b, mode_b;
  DifferenceSummary d;
};

// The modes of each shape against each other (paired: the same packings, seed by seed), and each
// shape in each mode against the sphere (unpaired: Welch). a minus b, as listed.
std::vector<Comparison> comparisons(const std::map<Condition, std::vector<std::vector<double>>>& values,
                                    const CampaignConfig& c, const std::vector<CampaignSetting>& settings,
                                    const std::vector<std::size_t>& reported) {
  std::vector<Comparison> out;
  const auto add = [&](const CampaignSetting& v, std::size_t q, const char* kind, const std::string& sa, const std::string& ma,
                       const std::string& sb, const std::string& mb, bool paired) {
    const auto a = values.find({sa, ma, v}), b = values.find({sb, mb, v});
    if (a == values.end() || b == values.end()) return;
    out.push_back({v, q, kind, sa, ma, sb, mb,
                   paired ? paired_difference(a->second[q], b->second[q]) : welch_difference(a->second[q], b->second[q])});
  };
  const bool sphere = std::find(c.shapes.begin(), c.shapes.end(), "sphere") != c.shapes.end();
  for (const auto& v : settings)
    for (std::size_t q : reported) {
      for (const auto& shape : c.shapes) {
        if (shape == "sphere") continue;
        for (std::size_t i = 0; i < c.modes.size(); ++i)
          for (std::size_t j = i + 1; j < c.modes.size(); ++j) add(v, q, "mode", shape, c.modes[i], shape, c.modes[j], true);
      }
      if (sphere)
        for (const auto& shape : c.shapes) {
          if (shape == "sphere") continue;
          for (const auto& mode : c.modes) add(v, q, "shape", shape, mode, "sphere", "face", false);
        }
    }
  return out;
}

struct Correlation {
  CampaignSetting setting;
  std::size_t quantity;
  std::string mode;
  std::size_t shapes;
  RankCorrelation r;
};

// Per velocity, quantity and mode: Spearman's rho of the quantity with sphericity over every
// completed run of that mode (the sphere, with its one mode, in every mode's set, as in the
// figures), over at least three shapes.
std::vector<Correlation> correlations(const std::vector<CampaignRun>& runs, const CampaignConfig& c,
                                      const std::vector<CampaignSetting>& settings,
                                      const std::vector<std::size_t>& reported) {
  std::vector<Correlation> out;
  for (const auto& v : settings)
    for (std::size_t q : reported)
      for (const auto& mode : c.modes) {
        std::vector<double> x, y;
        std::vector<std::string> shapes;
        for (const auto& r : runs) {
          if (!r.completed || r.setting != v || !(r.mode == mode || r.shape == "sphere")) continue;
          x.push_back(r.sphericity);
          y.push_back(r.values[q]);
          if (std::find(shapes.begin(), shapes.end(), r.shape) == shapes.end()) shapes.push_back(r.shape);
        }
        if (shapes.size() < 3) continue;
        out.push_back({v, q, mode, shapes.size(), spearman_correlation(x, y)});
      }
  return out;
}

std::string verdict(const DifferenceSummary& d) {
  if (d.resolved) return "resolved";
  if (!std::isfinite(d.ci95_low)) return "unresolved (too few replicates for an interval)";
  if (d.replicates_needed > 0) return "unresolved, about " + std::to_string(d.replicates_needed) + " replicates needed";
  return "unresolved (no difference seen)";
}

// The resolution check: the same conditions at two or more particle sizes ([campaign]
// resolutions). Between each resolution and the next finer one, per velocity and angle: how each
// condition's mean moved, and how each mode contrast of a shape moved (paired seed by seed within
// a resolution, a - b). The resolutions pack independent specimens, so a change is Welch's
// difference (of the values, or of the per-seed contrasts). A change whose interval includes 0
// stayed within the intervals; one whose interval excludes 0 moved.
void write_resolution_check(const fs::path& out, const std::map<Condition, std::vector<std::vector<double>>>& values,
                            const CampaignConfig& c, const std::vector<CampaignSetting>& settings,
                            const std::vector<std::size_t>& reported,
                            std::ostringstream& md) {
  const auto& quantities = campaign_quantities();
  std::vector<double> res = c.resolutions;
  std::sort(res.begin(), res.end());
  // the settings but for their resolution (velocity, angle, size), each once
  std::vector<CampaignSetting> others;
  for (CampaignSetting v : settings) {
    v.resolution = 1.0;
    if (std::find(others.begin(), others.end(), v) == others.end()) others.push_back(v);
  }
  const auto judged = [](const DifferenceSummary& d) -> std::string {
    if (!std::isfinite(d.ci95_low)) return "";
    return d.resolved ? "false" : "true";
  };
  const auto words = [](const DifferenceSummary& d) -> std::string {
    if (!std::isfinite(d.ci95_low)) return "not judged (too few replicates for an interval)";
    return d.resolved ? "moved" : "within the intervals";
  };
  std::ostringstream csv;
  csv << "velocity,angle" << (c.sizes.empty() ? "" : ",size") << ",quantity,unit,kind,shape,mode_a,mode_b,resolution_coarse,resolution_fine,value_coarse,value_fine,"
         "change,ci95_low,ci95_high,n_coarse,n_fine,converged\n";
  struct Count {
    std::size_t total = 0, within = 0, moved = 0;
  } contrasts, conditions;
  md << "\n## Resolution\n\nThe same conditions with the spheres' radii (and the bonds' installation gap) divided by "
     << "each of the campaign's resolutions. Between each resolution and the next finer one, the change of each mode "
     << "contrast (a − b, paired seed by seed within a resolution) with its 95 % interval, Welch's over the per-seed "
     << "contrasts (the resolutions pack independent specimens): *within the intervals* when the interval includes 0, "
     << "*moved* when it excludes it. Each condition's own change is in `resolution.csv`.\n";
  bool header = false;
  for (const CampaignSetting& other : others)
    for (std::size_t i = 0; i + 1 < res.size(); ++i) {
      CampaignSetting coarse = other, fine = other;
      coarse.resolution = res[i];
      fine.resolution = res[i + 1];
      const bool finest = i + 2 == res.size();
      for (std::size_t q : reported) {
        auto row = [&](const char* kind, const std::string& shape, const std::string& ma, const std::string& mb,
                       const std::vector<double>& vc, const std::vector<double>& vf, const DifferenceSummary& d) {
          const EnsembleSummary ec = summarize_ensemble(vc), ef = summarize_ensemble(vf);
          csv << format_double(other.velocity) << "," << format_double(other.angle)
              << (c.sizes.empty() ? "" : ",") << (c.sizes.empty() ? std::string() : format_double(other.size)) << ","
              << quantities[q] << ","
              << unit_of(quantities[q]) << "," << kind << ","
              << shape << "," << ma << "," << mb << "," << format_double(res[i]) << "," << format_double(res[i + 1]) << ","
              << cell(ec.mean) << "," << cell(ef.mean) << "," << cell(d.mean) << "," << cell(d.ci95_low) << ","
              << cell(d.ci95_high) << "," << ec.n << "," << ef.n << "," << judged(d) << "\n";
          return std::pair{ec, ef};
        };
        for (const auto& shape : c.shapes)
          for (const auto& mode : c.modes) {
            if (shape == "sphere" && mode != "face") continue;
            const auto a = values.find({shape, mode, coarse}), b = values.find({shape, mode, fine});
            if (a == values.end() || b == values.end()) continue;
            const DifferenceSummary d = welch_difference(b->second[q], a->second[q]);
            row("condition", shape, mode, "", a->second[q], b->second[q], d);
            if (finest && std::isfinite(d.ci95_low)) {
              ++conditions.total;
              (d.resolved ? conditions.moved : conditions.within) += 1;
            }
          }
        for (const auto& shape : c.shapes) {
          if (shape == "sphere") continue;
          for (std::size_t x = 0; x < c.modes.size(); ++x)
            for (std::size_t y = x + 1; y < c.modes.size(); ++y) {
              std::vector<double> dc, df;
              bool found = true;
              for (const auto& [setting, into] : {std::pair{coarse, &dc}, std::pair{fine, &df}}) {
                const auto a = values.find({shape, c.modes[x], setting}), b = values.find({shape, c.modes[y], setting});
                if (a == values.end() || b == values.end()) {
                  found = false;
                  break;
                }
                for (std::size_t k = 0; k < a->second[q].size(); ++k) into->push_back(a->second[q][k] - b->second[q][k]);
              }
              if (!found) continue;
              const DifferenceSummary d = welch_difference(df, dc);
              const auto [ec, ef] = row("mode_contrast", shape, c.modes[x], c.modes[y], dc, df, d);
              if (finest) {
                ++contrasts.total;
                if (std::isfinite(d.ci95_low)) (d.resolved ? contrasts.moved : contrasts.within) += 1;
              }
              if (!header) {
                md << "\n| setting | quantity | shape | a − b | radii / coarse | contrast | radii / fine | contrast | change "
                      "| 95 % interval | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
                header = true;
              }
              md << "| " << other.label() << " | " << quantities[q] << " | " << shape << " | "
                 << c.modes[x] << " − " << c.modes[y] << " | " << format_double(res[i]) << " | " << short_number(ec.mean)
                 << " | " << format_double(res[i + 1]) << " | " << short_number(ef.mean) << " | " << short_number(d.mean)
                 << " | [" << short_number(d.ci95_low) << ", " << short_number(d.ci95_high) << "] | " << words(d) << " |\n";
            }
        }
      }
    }
  write_csv_with_units((out / "resolution.csv").string(), csv.str());
  const std::string finest = format_double(res.back()), next = format_double(res[res.size() - 2]);
  md << "\nBetween radii / " << next << " and radii / " << finest << ": " << contrasts.within << " of " << contrasts.total
     << " mode contrasts stayed within their intervals, " << contrasts.moved << " moved, "
     << contrasts.total - contrasts.within - contrasts.moved << " could not be judged; of the conditions' own values "
     << conditions.within << " of " << conditions.total << " stayed within their intervals. ";
  if (contrasts.total == 0)
    md << "The campaign has no mode contrasts to judge (one mode, or no shape with modes).\n";
  else if (contrasts.moved > 0)
    md << "The mode contrasts have not converged at radii / " << finest << ": " << contrasts.moved
       << " still move with the resolution.\n";
  else if (contrasts.within == contrasts.total)
    md << "The mode contrasts have converged within their confidence intervals at radii / " << finest
       << " (wide intervals say little: the replicates needed are in `comparisons.csv`).\n";
  else
    md << "Too few replicates to judge whether the mode contrasts have converged.\n";
}

// The JK drop-weight relation over a campaign's velocities: breakage_parameters.json (pooled over
// every completed run, the material's parameters as a drop-weight test over lumps of any shape
// measures them, and per shape, mode, angle and resolution) and a section of study.md.
// a lump is broken when less than this fraction of its mass goes on (issue 19)
constexpr double breakage_threshold = 0.8;

BreakageFitPoints write_breakage_parameters(const fs::path& out, const std::vector<CampaignRun>& runs,
                                            std::ostringstream& md) {
  const auto& quantities = campaign_quantities();
  const std::size_t t10 = static_cast<std::size_t>(std::find(quantities.begin(), quantities.end(), "t10") - quantities.begin());
  const auto jk_json = [](JsonObject& o, const JkFit& f) {
    o.set("points", static_cast<std::uint64_t>(f.n))
        .set("jk_A", f.A)
        .set("jk_A_low", f.A_low)
        .set("jk_A_high", f.A_high)
        .set("jk_b", f.b)
        .set("jk_b_low", f.b_low)
        .set("jk_b_high", f.b_high)
        .set("jk_Ab", f.Ab)
        .set("jk_Ab_low", f.Ab_low)
        .set("jk_Ab_high", f.Ab_high)
        .set("jk_identifiable", f.identifiable)
        .set("jk_residual_std", f.residual_std);
  };
  BreakageFitPoints all;
  bool resolved = true;
  std::vector<JsonObject> points;
  for (const auto& r : runs) {
    if (!r.completed || !std::isfinite(r.values[t10])) continue;
    all.ecs.push_back(specific_impact_energy_kwh_per_t(r.setting.velocity));
    all.t10.push_back(100.0 * r.values[t10]);
    all.label.push_back(r.shape == "sphere" ? r.shape : r.shape + " " + r.mode);
    resolved = resolved && r.t10_resolved;
    points.push_back(JsonObject()
                         .set("shape", r.shape)
                         .set("mode", r.mode)
                         .set("velocity", r.setting.velocity)
                         .set("angle", r.setting.angle)
                         .set("resolution", r.setting.resolution)
                         .set("size", r.size)
                         .set("seed", static_cast<std::int64_t>(r.seed))
                         .set("ecs", all.ecs.back())
                         .set("t10", all.t10.back()));
  }
  all.jk = fit_jk_drop_weight(all.ecs, all.t10);
  const JkFit& pooled = all.jk;
  JsonObject j;
  j.set("relation", "t10 = A (1 - exp(-b Ecs)), the JK drop-weight relation (Napier-Munn et al. 1996)");
  jk_json(j, pooled);
  // Vogel & Peukert: a trial per run and impact, broken when less than 80 % of the original goes on
  // (the figure groups the trials by velocity and nominal size: the packings' equal-volume sizes
  // scatter by a few percent around the nominal one)
  std::vector<BreakageTrial> trials;
  std::vector<JsonObject> trial_points;
  for (const auto& r : runs) {
    if (!r.completed) continue;
    for (std::size_t k = 0; k < r.largest_of_original.size(); ++k)
      if (std::isfinite(r.largest_of_original[k])) {
        trials.push_back({r.size, 0.5 * r.setting.velocity * r.setting.velocity, static_cast<double>(k + 1),
                          r.largest_of_original[k] < breakage_threshold});
        all.trial_group.push_back(CampaignSetting{r.setting.velocity, 0.0, 1.0, r.setting.size}.tag());
        trial_points.push_back(JsonObject()
                                   .set("shape", r.shape)
                                   .set("mode", r.mode)
                                   .set("velocity", r.setting.velocity)
                                   .set("seed", static_cast<std::int64_t>(r.seed))
                                   .set("size", r.size)
                                   .set("impact", static_cast<std::uint64_t>(k + 1))
                                   .set("w", trials.back().energy)
                                   .set("largest_fragment_of_original", r.largest_of_original[k])
                                   .set("broken", trials.back().broken));
      }
  }
  all.vp = fit_vogel_peukert(trials);
  const VogelPeukertFit& vp = all.vp;
  all.trials = trials;
  j.set("vp_relation", "S = 1 - exp(-f_Mat x k (W - W_min)), W = v^2/2, broken: largest fragment < 80 % of the mass "
                       "(Vogel & Peukert 2003)")
      .set("vp_trials", static_cast<std::uint64_t>(vp.trials))
      .set("vp_broken", static_cast<std::uint64_t>(vp.broken))
      .set("vp_f_mat", vp.f_mat)
      .set("vp_f_mat_low", vp.f_mat_low)
      .set("vp_f_mat_high", vp.f_mat_high)
      .set("vp_x_w_min", vp.x_w_min)
      .set("vp_x_w_min_low", vp.x_w_min_low)
      .set("vp_x_w_min_high", vp.x_w_min_high)
      .set("vp_identifiable", vp.identifiable);
  j.set("t10_resolved", resolved);
  const std::string warning =
      "t10 is not resolved: a tenth of the original size is below twice the smallest primary sphere's diameter, so "
      "t10 counts primary spheres and pairs, not the material's progeny; use smaller spheres or larger lumps";
  if (!resolved) j.set("warning", warning);
  std::vector<JsonObject> groups;
  std::vector<std::tuple<std::string, std::string, double, double, double>> keys;
  for (const auto& r : runs) {
    const auto key = std::tuple{r.shape, r.mode, r.setting.angle, r.setting.resolution, r.setting.size};
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
  }
  for (const auto& [shape, mode, angle, resolution, size] : keys) {
    std::vector<double> e, t;
    for (const auto& r : runs)
      if (r.completed && std::isfinite(r.values[t10]) && r.shape == shape && r.mode == mode &&
          r.setting.angle == angle && r.setting.resolution == resolution && r.setting.size == size) {
        e.push_back(specific_impact_energy_kwh_per_t(r.setting.velocity));
        t.push_back(100.0 * r.values[t10]);
      }
    JsonObject g;
    g.set("shape", shape).set("mode", mode).set("angle", angle).set("resolution", resolution);
    if (size != 0.0) g.set("size", size);
    jk_json(g, fit_jk_drop_weight(e, t));
    groups.push_back(g);
  }
  j.set("by_condition", groups);
  j.set("fitted_points", points);
  j.set("vp_fitted_trials", trial_points);
  j.set("units", JsonObject()
                     .set("jk_A", "%")
                     .set("jk_b", "t/kWh")
                     .set("jk_Ab", "% t/kWh")
                     .set("jk_residual_std", "%")
                     .set("ecs", "kWh/t")
                     .set("t10", "%")
                     .set("velocity", "m/s")
                     .set("angle", "degree")
                     .set("vp_f_mat", "kg/(J m)")
                     .set("vp_x_w_min", "J m/kg")
                     .set("size", "m")
                     .set("w", "J/kg"));
  write_file_atomically((out / "breakage_parameters.json").string(), j.str(2) + "\n");

  const auto bounds = [](double low, double high) {
    std::ostringstream b;
    b << "[" << (std::isfinite(low) ? short_number(low) : "unbounded") << ", "
      << (std::isfinite(high) ? short_number(high) : "unbounded") << "]";
    return b.str();
  };
  md << "\n## Breakage parameters\n\nThe JK drop-weight relation t10 = A (1 − exp(−b Ecs)) (t10 and A in %, Ecs = v²/2 "
     << "in kWh/t), fitted to every completed run by least squares, with 95 % profile-likelihood intervals "
     << "(`breakage_parameters.json`, also per shape and mode): A = " << short_number(pooled.A) << " % "
     << bounds(pooled.A_low, pooled.A_high) << ", b = " << short_number(pooled.b) << " t/kWh "
     << bounds(pooled.b_low, pooled.b_high) << ", A·b = " << short_number(pooled.Ab) << " "
     << bounds(pooled.Ab_low, pooled.Ab_high) << " over " << pooled.n << " runs.";
  if (!std::isfinite(pooled.A) && !std::isfinite(pooled.Ab))
    md << " Nothing to fit: t10 is 0 in every run, or the runs cover fewer than two velocities.";
  if (!pooled.identifiable && std::isfinite(pooled.Ab))
    md << " A and b are not separately bounded by these energies (t10 stays far below its plateau): A·b, the initial "
          "slope, is the parameter the data give.";
  if (!resolved) md << " **" << warning << ".**";
  md << "\n\nThe Vogel & Peukert breakage probability S = 1 − exp(−f_Mat x k (W − W_min)) (W = v²/2 in J/kg, x the lump's "
     << "size, k the impacts; a lump is broken when less than 80 % of its mass goes on), by maximum likelihood over "
     << vp.trials << " trials (" << vp.broken << " broken), 95 % profile-likelihood intervals: f_Mat = "
     << short_number(vp.f_mat) << " kg/(J m) " << bounds(vp.f_mat_low, vp.f_mat_high) << ", x·W_min = "
     << short_number(vp.x_w_min) << " J m/kg " << bounds(vp.x_w_min_low, vp.x_w_min_high) << ".";
  if (!std::isfinite(vp.f_mat))
    md << " Nothing to fit: every trial broke, or none did (the probability needs both).";
  md << "\n";
  return all;
}

}  // namespace

const std::vector<std::string>& campaign_quantities() {
  static const std::vector<std::string> q = {"max_wall_force", "damage_ratio", "fragment_count",
                                             "largest_fragment_mass_fraction", "t10", "max_wall_force_tangential",
                                             "cumulative_damage_ratio", "final_largest_fragment_of_original"};
  return q;
}

CampaignRun campaign_run(const std::string& shape, const std::string& mode, const CampaignSetting& setting,
                         std::int64_t seed, const SummaryFile& summary, const fs::path& case_dir) {
  CampaignRun r{shape, mode, setting, seed, summary.completed(), nan, {}, false, 0.0, {}};
  for (const auto& q : campaign_quantities()) r.values.push_back(r.completed ? summary.number(q) : nan);
  if (r.completed) r.sphericity = summary.number("sphericity");
  r.t10_resolved = r.completed && summary.number("original_diameter") / 10.0 >=
                                      resolved_size(summary.number("resolution_limit"));
  if (r.completed) {
    r.size = summary.number("original_diameter");
    const fs::path impacts = case_dir / "impacts.csv";
    if (std::filesystem::exists(impacts)) {
      CsvReader in(impacts.string(), impacts.string());
      CsvLine line;
      std::size_t column = 0;
      for (bool header = true; in.next(line); header = false) {
        if (header) {
          column = static_cast<std::size_t>(std::find(line.cells.begin(), line.cells.end(), "largest_fragment_of_original") -
                                            line.cells.begin());
          continue;
        }
        if (column < line.cells.size()) r.largest_of_original.push_back(std::strtod(line.cells[column].c_str(), nullptr));
      }
    } else {
      r.largest_of_original.push_back(summary.number("largest_fragment_mass_fraction"));
    }
  }
  return r;
}

BreakageFitPoints write_campaign_report(const fs::path& out, const std::vector<CampaignRun>& runs, const CampaignConfig& c,
                                        const std::string& campaign_path) {
  const auto& quantities = campaign_quantities();
  const auto values = by_condition(runs, c.seeds);
  const std::vector<Condition> order = conditions_in_order(runs);
  // the settings in the campaign's order, and whether any is oblique (then the tangential force too)
  std::vector<CampaignSetting> settings;
  for (const auto& r : runs)
    if (std::find(settings.begin(), settings.end(), r.setting) == settings.end()) settings.push_back(r.setting);
  const bool oblique = std::any_of(settings.begin(), settings.end(), [](const auto& v) { return v.angle != 0.0; });
  // the quantities reported: the tangential force where a setting is oblique (at normal incidence it
  // is rounding noise), the repeated impacts' totals where the runs made them
  std::vector<std::size_t> reported;
  for (std::size_t q = 0; q < quantities.size(); ++q) {
    const bool made = std::any_of(runs.begin(), runs.end(), [&](const CampaignRun& r) { return std::isfinite(r.values[q]); });
    const std::string& name = quantities[q];
    const bool repeated = name == "cumulative_damage_ratio" || name == "final_largest_fragment_of_original";
    if (name == "max_wall_force_tangential" ? oblique : !repeated || made) reported.push_back(q);
  }

  // a campaign over sizes has a size column (m) after the resolution; one without keeps its tables as before
  const std::string size_header = c.sizes.empty() ? "" : ",size";
  const auto size_cell = [&](const CampaignSetting& v) {
    std::string cell;  // appended: GCC 12 warns (-Wrestrict, a false positive) on "," + std::string
    if (!c.sizes.empty()) cell.append(",").append(format_double(v.size));
    return cell;
  };

  // conditions.csv: one row per condition; per quantity Q_n, mean, std, sem, 95 % interval
  {
    std::ostringstream csv;
    csv << "shape,mode,velocity,angle,resolution" << size_header << ",replicates,n";
    for (std::size_t q : reported)
      for (const char* stat : {"n", "mean", "std", "sem", "ci95_low", "ci95_high"}) csv << "," << quantities[q] << "_" << stat;
    csv << "\n";
    for (const auto& cond : order) {
      const auto& [shape, mode, setting] = cond;
      std::size_t replicates = 0, completed = 0;
      for (const auto& r : runs)
        if (r.shape == shape && r.mode == mode && r.setting == setting) {
          ++replicates;
          completed += r.completed;
        }
      csv << shape << "," << mode << "," << format_double(setting.velocity) << "," << format_double(setting.angle) << ","
          << format_double(setting.resolution) << size_cell(setting) << "," << replicates << "," << completed;
      for (std::size_t q : reported) {
        const EnsembleSummary e = summarize_ensemble(values.at(cond)[q]);
        csv << "," << e.n << "," << cell(e.mean) << "," << cell(e.std) << "," << cell(e.sem) << "," << cell(e.ci95_low) << ","
            << cell(e.ci95_high);
      }
      csv << "\n";
    }
    write_csv_with_units((out / "conditions.csv").string(), csv.str());
  }

  const std::vector<Comparison> cmp = comparisons(values, c, settings, reported);
  {
    std::ostringstream csv;
    csv << "velocity,angle,resolution" << size_header << ",quantity,unit,comparison,shape_a,mode_a,shape_b,mode_b,paired,n_a,n_b,difference,ci95_low,ci95_high,dof,"
           "resolved,replicates_needed\n";
    for (const auto& k : cmp)
      csv << format_double(k.setting.velocity) << "," << format_double(k.setting.angle) << ","
          << format_double(k.setting.resolution) << size_cell(k.setting) << "," << quantities[k.quantity] << ","
          << unit_of(quantities[k.quantity])
          << "," << k.kind << "," << k.shape_a << "," << k.mode_a
          << "," << k.shape_b << "," << k.mode_b << "," << (k.d.paired ? "true" : "false") << "," << k.d.n_a << "," << k.d.n_b
          << "," << cell(k.d.mean) << "," << cell(k.d.ci95_low) << "," << cell(k.d.ci95_high) << "," << cell(k.d.dof) << ","
          << (k.d.resolved ? "true" : "false") << ","
          << (k.d.replicates_needed ? std::to_string(k.d.replicates_needed) : std::string()) << "\n";
    write_csv_with_units((out / "comparisons.csv").string(), csv.str());
  }

  const std::vector<Correlation> cor = correlations(runs, c, settings, reported);
  {
    std::ostringstream csv;
    csv << "velocity,angle,resolution" << size_header << ",quantity,mode,shapes,n,spearman_rho,ci95_low,ci95_high,resolved\n";
    for (const auto& k : cor)
      csv << format_double(k.setting.velocity) << "," << format_double(k.setting.angle) << ","
          << format_double(k.setting.resolution) << size_cell(k.setting) << "," << quantities[k.quantity] << "," << k.mode
          << "," << k.shapes << "," << k.r.n
          << "," << cell(k.r.rho) << "," << cell(k.r.ci95_low) << "," << cell(k.r.ci95_high) << ","
          << (k.r.resolved ? "true" : "false") << "\n";
    write_csv_with_units((out / "correlations.csv").string(), csv.str());
  }

  // study.md: the same in words, per velocity
  std::ostringstream md;
  std::size_t completed = 0;
  for (const auto& r : runs) completed += r.completed;
  md << "# Study report\n\n"
     << "Campaign `" << campaign_path << "`: " << order.size() << " conditions (shape, mode, velocity"
     << (oblique ? ", angle" : "") << (c.resolutions.size() > 1 ? ", resolution" : "")
     << (c.sizes.size() > 1 ? ", size" : "") << "), " << c.seeds.size()
     << " replicate" << (c.seeds.size() == 1 ? "" : "s") << " each (seeds";
  for (auto s : c.seeds) md << " " << s;
  md << "), " << completed << " of " << runs.size() << " runs completed. Intervals are 95 %: Student's t for a condition "
     << "and for the paired mode differences (the modes of a shape share its packings), Welch's for a shape against the "
     << "sphere (independent packings), Fisher's z for Spearman's rank correlation with sphericity. A difference is "
     << "*resolved* when its interval excludes 0; otherwise the number of replicates per condition that would resolve "
     << "it at the observed scatter is given (a true difference near zero never resolves). The numbers are in "
     << "`conditions.csv`, `comparisons.csv` and `correlations.csv`.\n";
  for (const auto& v : settings) {
    md << "\n## " << v.label() << "\n";
    std::size_t resolved = 0, total = 0;
    for (const char* kind : {"mode", "shape"}) {
      bool header = false;
      for (const auto& k : cmp) {
        if (k.setting != v || std::string(k.kind) != kind) continue;
        if (!header) {
          md << "\n" << (std::string(kind) == "mode" ? "Between the impact modes of each shape (a − b, paired):"
                                                     : "Each shape against the sphere (a − b, unpaired):")
             << "\n\n| quantity | a | b | difference | 95 % interval | verdict |\n|---|---|---|---|---|---|\n";
          header = true;
        }
        ++total;
        resolved += k.d.resolved;
        md << "| " << quantities[k.quantity] << " | " << k.shape_a << " " << k.mode_a << " | " << k.shape_b << " " << k.mode_b
           << " | " << short_number(k.d.mean) << " | [" << short_number(k.d.ci95_low) << ", " << short_number(k.d.ci95_high)
           << "] | " << verdict(k.d) << " |\n";
      }
    }
    bool header = false;
    for (const auto& k : cor) {
      if (k.setting != v) continue;
      if (!header) {
        md << "\nRank correlation with sphericity (Spearman, over the runs of each mode; the sphere in every mode):\n\n"
           << "| quantity | mode | shapes | runs | rho | 95 % interval | verdict |\n|---|---|---|---|---|---|---|\n";
        header = true;
      }
      md << "| " << quantities[k.quantity] << " | " << k.mode << " | " << k.shapes << " | " << k.r.n << " | "
         << short_number(k.r.rho) << " | [" << short_number(k.r.ci95_low) << ", " << short_number(k.r.ci95_high) << "] | "
         << (k.r.resolved ? "resolved" : "unresolved") << " |\n";
    }
    md << "\nAt " << v.label() << " the ensemble resolves " << resolved << " of " << total
       << " differences between conditions.\n";
  }
  if (c.resolutions.size() > 1) write_resolution_check(out, values, c, settings, reported, md);
  BreakageFitPoints breakage;
  if (c.velocities.size() > 1 || c.sizes.size() > 1) breakage = write_breakage_parameters(out, runs, md);
  write_file_atomically((out / "study.md").string(), md.str());
  return breakage;
}

}  // namespace agglo
