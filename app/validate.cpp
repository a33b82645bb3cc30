#include "validate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "agglo/case_config.hpp"
#include "agglo/json.hpp"
#include "agglo/provenance.hpp"
#include "agglo/render.hpp"
#include "agglo/types.hpp"
#include "agglo/validation.hpp"
#include "campaign.hpp"
#include "agglo/summary_file.hpp"

namespace agglo {

namespace fs = std::filesystem;

namespace {


// The numbers and the status of a summary.json (read_summary_file).
SimOutcome read_summary(const fs::path& p) {
  SimOutcome o;
  const SummaryFile s = read_summary_file(p);
  if (!s.found) {
    o.error = "no summary.json";
    return o;
  }
  o.values = s.numbers;
  o.ok = s.completed();
  if (!o.ok) o.error = !s.parsed ? "summary.json is not a JSON object" : !s.error.empty() ? s.error : "not completed";
  return o;
}

std::string safe(const std::string& s) {
  std::string r;
  for (char ch : s) r += (std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' || ch == '_') ? ch : '_';
  return r;
}

void chart_png(const render::Chart& c, const fs::path& path) { render::write_png(render::render_chart(c), path.string()); }

// The condition variable that varies most among a quantity's points: its values (x) and name.
std::pair<std::vector<double>, std::string> axis_of(const ValidationResult& r, const std::vector<const Point*>& pts,
                                                    bool* log_x) {
  std::vector<double> rate, size, vel, idx;
  std::set<double> dr, ds, dv;
  for (const Point* p : pts) {
    const Conditions& c = r.groups[p->condition].conditions;
    rate.push_back(c.strain_rate);
    size.push_back(c.size * 1e3);
    vel.push_back(c.velocity);
    idx.push_back(static_cast<double>(p->condition) + 1);
    dr.insert(c.strain_rate);
    ds.insert(c.size);
    dv.insert(c.velocity);
  }
  *log_x = false;
  if (dr.size() > 1 && dr.size() >= ds.size() && dr.size() >= dv.size() && !dr.count(0.0)) {
    *log_x = true;
    return {rate, "strain rate (1/s)"};
  }
  if (dv.size() > 1 && dv.size() >= ds.size() && !dv.count(0.0)) return {vel, "impact velocity (m/s)"};
  if (ds.size() > 1 && !ds.count(0.0)) return {size, "specimen size (mm)"};
  return {idx, "condition (index in the data file)"};
}

std::vector<std::string> write_figures(const ValidationResult& r, const fs::path& dir) {
  fs::create_directories(dir / "figures");
  std::vector<std::string> names;
  const ExtensionFit* best = nullptr;
  for (const auto& f : r.fits)
    if (f.name == r.named_cause) best = &f;
  std::set<std::string> quantities;
  for (const auto& p : r.points) quantities.insert(p.quantity);
  for (const auto& q : quantities) {
    std::vector<const Point*> pts;
    std::vector<std::size_t> where;
    for (std::size_t i = 0; i < r.points.size(); ++i)
      if (r.points[i].quantity == q) {
        pts.push_back(&r.points[i]);
        where.push_back(i);
      }
    bool log_x = false;
    auto [x, xlabel] = axis_of(r, pts, &log_x);
    std::vector<std::size_t> order(x.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
    const double scale = (q == "ucs" || q == "tensile_strength" || q == "youngs_modulus") ? 1e-6 : 1.0;
    render::Line meas{"measured (mean)", {}, {}, true}, lo{"measured - 1 std", {}, {}, false},
        hi{"measured + 1 std", {}, {}, false}, base{"simulated, base model", {}, {}, true},
        fitted{best ? "simulated, with " + best->name : "", {}, {}, true};
    for (std::size_t k : order) {
      const Point& p = *pts[k];
      meas.x.push_back(x[k]);
      meas.y.push_back(p.measured * scale);
      lo.x.push_back(x[k]);
      lo.y.push_back((p.measured - p.measured_std) * scale);
      hi.x.push_back(x[k]);
      hi.y.push_back((p.measured + p.measured_std) * scale);
      base.x.push_back(x[k]);
      base.y.push_back(p.simulated * scale);
      if (best && where[k] < best->points.size()) {
        fitted.x.push_back(x[k]);
        fitted.y.push_back(best->points[where[k]].simulated * scale);
      }
    }
    render::Chart c;
    c.title = q + ": measured against simulated";
    c.x_label = xlabel;
    c.y_label = q + (scale != 1.0 ? " (MPa)" : "");
    c.log_x = log_x;
    c.lines = {meas, lo, hi, base};
    if (best) c.lines.push_back(fitted);
    const std::string name = "figures/measured_vs_simulated_" + q + ".png";
    chart_png(c, dir / name);
    names.push_back(name);
  }
  {  // the error figure: residual per point, base and fitted, with the base uncertainty band
    render::Chart c;
    c.title = "residuals ln(measured / simulated) per point";
    c.x_label = "point (condition, quantity: order of validation.json)";
    c.y_label = "residual";
    render::Line b{"base model", {}, {}, true}, up{"base + uncertainty", {}, {}, false}, dn{"base - uncertainty", {}, {}, false},
        f{best ? "with " + best->name + " (fitted)" : "", {}, {}, true}, zero{"zero", {}, {}, false};
    for (std::size_t i = 0; i < r.points.size(); ++i) {
      const double xi = static_cast<double>(i) + 1;
      b.x.push_back(xi);
      b.y.push_back(r.points[i].residual);
      up.x.push_back(xi);
      up.y.push_back(r.points[i].residual + r.points[i].uncertainty);
      dn.x.push_back(xi);
      dn.y.push_back(r.points[i].residual - r.points[i].uncertainty);
      zero.x.push_back(xi);
      zero.y.push_back(0.0);
      if (best && i < best->points.size()) {
        f.x.push_back(xi);
        f.y.push_back(best->points[i].residual);
      }
    }
    c.lines = {b, up, dn, zero};
    if (best) c.lines.push_back(f);
    chart_png(c, dir / "figures/residuals.png");
    names.push_back("figures/residuals.png");
  }
  for (const auto& f : r.fits) {  // the scans: whole-data objective against the parameter
    if (!f.fitted || f.scan.size() < 2) continue;
    render::Chart c;
    c.title = f.name + ": objective (-2 ln L) on all the data against the scan variable";
    c.x_label = f.name == "weibull"         ? "1 / weibull_modulus (0 = uniform strengths)"
                : f.name == "rate"          ? "rate_coefficient C"
                : f.name == "bond_friction" ? "rise of tan(bond friction_angle) over the base's"
                                            : "rolling_friction mu_r";
    c.y_label = "objective";
    c.lines = {render::Line{"objective", f.scan, f.scan_objective, true}};
    const std::string name = "figures/scan_" + f.name + ".png";
    chart_png(c, dir / name);
    names.push_back(name);
  }
  return names;
}

}  // namespace

int run_validate(const ValidateCommand& cmd, const std::string& self_exe) {
  const MeasurementSet data = read_measurements(cmd.data);
  const fs::path out = cmd.out.empty() ? fs::path("outputs") / ("validate_" + fs::path(cmd.data).stem().string()) : fs::path(cmd.out);
  fs::create_directories(out / "runs");
  fs::create_directories(out / "cache");
  fs::create_directories(out / "logs");
  fs::path bases = cmd.bases;
  if (bases.empty()) {
    // configs/validation beside the binary's source tree, else under the working directory
    for (fs::path p : {fs::path("configs/validation"), fs::path(self_exe).parent_path() / "../../configs/validation"})
      if (fs::exists(p / "uniaxial.toml")) {
        bases = p;
        break;
      }
    if (bases.empty()) throw InputError("validate: no configs/validation/ found; give --bases DIR");
  }
  for (const auto& row : data.rows)
    if (!fs::exists(bases / (row.conditions.test + ".toml")))
      throw InputError(cmd.data + ":" + std::to_string(row.line) + ": no base case " + (bases / (row.conditions.test + ".toml")).string());
  Overrides common;
  if (!cmd.material.empty()) {
    if (!fs::exists(cmd.material)) throw InputError("--material " + cmd.material + ": no such file");
    common.emplace_back("material.file", fs::absolute(cmd.material).string());
  }
  for (const auto& s : cmd.sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError("--set " + s + ": expected key=value");
    common.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  const int cores = thread_budget();  // OMP_NUM_THREADS, else every core
  const int slots = cmd.parallel > 0 ? cmd.parallel : cores;
  const int threads = std::max(1, cores / slots);

  Simulator sim = [&](const std::vector<SimJob>& jobs) {
    auto args_of = [&](const SimJob& j, const std::string& verb) {
      const fs::path base = bases / (j.conditions.test + ".toml");
      std::vector<std::string> a = {verb, base.string()};
      Overrides sets = common;
      const Overrides cond = condition_overrides(j.conditions);
      sets.insert(sets.end(), cond.begin(), cond.end());
      sets.emplace_back("specimen.seed", std::to_string(j.seed));
      const std::string cache = safe(j.conditions.test + "_" + j.conditions.shape + "_d" + format_double(j.conditions.size) + "_s" +
                                     std::to_string(j.seed)) + ".h5";
      sets.emplace_back("specimen.cache", fs::absolute(out / "cache" / cache).string());
      if (verb == "run") sets.insert(sets.end(), j.sets.begin(), j.sets.end());
      for (const auto& [k, v] : sets) a.insert(a.end(), {"--set", k + "=" + v});
      return std::pair{a, cache};
    };
    // 1. pack each specimen once (children running the same specimen at once would race on its cache)
    std::vector<Job> packs;
    std::set<std::string> queued;
    for (const auto& j : jobs) {
      auto [a, cache] = args_of(j, "pack");
      if (fs::exists(out / "cache" / cache) || !queued.insert(cache).second) continue;
      packs.push_back({"pack " + cache, a, (out / "logs" / ("pack_" + cache + ".log")).string()});
    }
    run_jobs(self_exe, packs, slots, threads, "validate");
    // 2. the runs not completed yet
    std::vector<Job> runs;
    for (const auto& j : jobs) {
      const fs::path dir = out / "runs" / safe(j.tag);
      if (read_summary(dir / "summary.json").ok) continue;
      auto [a, cache] = args_of(j, "run");
      a.insert(a.begin() + 2, {"--out", dir.string(), "--overwrite"});
      runs.push_back({j.tag, a, (out / "logs" / (safe(j.tag) + ".log")).string()});
    }
    if (runs.size() < jobs.size())
      std::fprintf(stderr, "validate: %zu of %zu runs already completed, not run again\n", jobs.size() - runs.size(), jobs.size());
    run_jobs(self_exe, runs, slots, threads, "validate");
    std::vector<SimOutcome> res;
    for (const auto& j : jobs) {
      SimOutcome o = read_summary(out / "runs" / safe(j.tag) / "summary.json");
      if (!o.ok) std::fprintf(stderr, "validate: run %s failed: %s\n", j.tag.c_str(), o.error.c_str());
      res.push_back(o);
    }
    return res;
  };

  ValidationOptions o;
  // the base material's bond friction angle: the origin of the bond_friction extension
  o.base_bond_friction_angle =
      read_case_config((bases / (data.rows.front().conditions.test + ".toml")).string(), common).material.bond.friction_angle;
  o.seeds = cmd.seeds;
  o.fit = cmd.fit;
  o.extensions = cmd.extensions;
  o.measurement_noise = cmd.noise;
  for (const auto& g : cmd.grids) {
    const auto eq = g.find('=');
    const std::string name = eq == std::string::npos ? "" : g.substr(0, eq);
    std::string names;
    bool known = false;
    for (const auto& e : standard_extensions()) {
      names += (names.empty() ? "" : "|") + e.name;
      known |= e.name == name;
    }
    if (!known)
      throw InputError("--grid " + g + ": expected " + names +
                       "=v1,v2,... (scan values: 1/m for weibull, the rise of tan(phi-bar) for bond_friction)");
    std::vector<double> v;
    std::stringstream in(g.substr(eq + 1));
    for (std::string t; std::getline(in, t, ',');) {
      char* end = nullptr;
      const double x = std::strtod(t.c_str(), &end);
      if (end == t.c_str() || *end != '\0' || !(x > 0)) throw InputError("--grid " + g + ": '" + t + "' is not a number > 0");
      if (!v.empty() && x <= v.back()) throw InputError("--grid " + g + ": values must increase");
      v.push_back(x);
    }
    if (v.empty()) throw InputError("--grid " + g + ": no values");
    o.grids[name] = v;
  }
  const ValidationResult r = validate_measurements(data, sim, o);
  std::vector<std::string> figures;
  try {
    figures = write_figures(r, out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "validate: figures failed: %s\n", e.what());
  }
  JsonObject j = validation_json(r, o);
  std::vector<JsonObject> figs;
  for (const auto& f : figures) {
    JsonObject x;
    x.set("file", f);
    figs.push_back(x);
  }
  j.set("figures", figs).set("provenance", provenance_json());
  write_file_atomically((out / "validation.json").string(), j.str(2) + "\n");
  write_file_atomically((out / "report.md").string(), validation_markdown(r, o, figures));
  std::fprintf(stderr, "validate: %s\nvalidate: wrote %s/report.md, validation.json, figures/\n", r.conclusion.c_str(),
               out.string().c_str());
  std::printf("%s\n", r.conclusion.c_str());
  return r.failed_simulations == r.simulations && r.simulations > 0 ? 4 : 0;
}

}  // namespace agglo
