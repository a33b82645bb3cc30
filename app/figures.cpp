#include "figures.hpp"

#include "agglo/csv_units.hpp"
#include "agglo/breakage.hpp"
#include "agglo/ensemble.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <set>
#include <sstream>

#include "agglo/case_images.hpp"
#include "agglo/csv.hpp"
#include "agglo/json.hpp"
#include "agglo/render.hpp"
#include "agglo/series_reader.hpp"

namespace agglo {

namespace fs = std::filesystem;

SizeCurve size_curve(const std::vector<double>& diameters, const std::vector<double>& masses) {
  std::vector<std::size_t> order(diameters.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return diameters[a] < diameters[b]; });
  double total = 0.0;
  for (double m : masses) total += m;
  SizeCurve c;
  double passing = 0.0;
  for (std::size_t k : order) {
    // a step: the fraction finer jumps at each fragment's size
    c.size.push_back(diameters[k]);
    c.passing.push_back(passing);
    passing += total > 0 ? masses[k] / total : 0.0;
    c.size.push_back(diameters[k]);
    c.passing.push_back(passing);
  }
  return c;
}

SizeCurve size_curve(const FragmentReport& r) {
  std::vector<double> d, m;
  for (const auto& f : r.fragments) {
    d.push_back(f.equivalent_diameter);
    m.push_back(f.mass);
  }
  return size_curve(d, m);
}

namespace {

template <typename T>
T csv_number(const std::string& path, std::size_t line, const std::vector<std::string>& names,
             const std::vector<std::string>& cells, std::size_t column) {
  // 1-based column, as an editor or spreadsheet counts it
  const std::string where = path + ":" + std::to_string(line) + ", column " + std::to_string(column + 1) + " (" +
                            names[column] + ")";
  if (column >= cells.size())
    throw InputError(where + ": missing, the row has only " + std::to_string(cells.size()) + " columns");
  const std::string& cell = cells[column];
  T v{};
  const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (ec != std::errc() || ptr != cell.data() + cell.size()) throw InputError(where + ": '" + cell + "' is not a number");
  return v;
}

}  // namespace

FragmentRows read_fragments_csv(const std::string& path) {
  CsvReader csv(path, path);
  CsvLine line;
  if (!csv.next(line)) throw InputError(path + ": empty, expected a header");
  const std::vector<std::string> names = line.cells;
  const auto column = [&](const std::string& n) {
    const auto it = std::find(names.begin(), names.end(), n);
    if (it == names.end()) throw InputError(path + ":1: no column " + n);
    return static_cast<std::size_t>(it - names.begin());
  };
  const std::size_t dc = column("equivalent_diameter"), mc = column("mass"), pc = column("particles");
  FragmentRows rows;
  while (csv.next(line)) {
    rows.diameter.push_back(csv_number<double>(path, line.number, names, line.cells, dc));
    rows.mass.push_back(csv_number<double>(path, line.number, names, line.cells, mc));
    rows.particles.push_back(csv_number<std::int64_t>(path, line.number, names, line.cells, pc));
  }
  return rows;
}

namespace {

render::Line in_mm(std::string name, const SizeCurve& c) {
  render::Line l;
  l.name = std::move(name);
  for (std::size_t k = 0; k < c.size.size(); ++k) {
    l.x.push_back(c.size[k] * 1e3);
    l.y.push_back(c.passing[k]);
  }
  return l;
}

// PNG for the screen and SVG beside it for a paper
void write_chart(const render::Chart& chart, const fs::path& path) {
  fs::create_directories(path.parent_path());
  render::write_png(render::render_chart(chart), path.string());
  render::write_svg(render::chart_svg(chart), fs::path(path).replace_extension(".svg").string());
}


}  // namespace

void write_case_figures(const std::string& case_dir, const FragmentReport& r, bool series_plots) {
  const fs::path figures = fs::path(case_dir) / "figures";
  render::Chart sizes;
  sizes.title = "Fragment size distribution";
  sizes.x_label = "equivalent diameter (mm)";
  sizes.y_label = "cumulative mass fraction passing";
  sizes.log_x = true;
  sizes.lines.push_back(in_mm("mass passing", size_curve(r)));
  write_chart(sizes, figures / "fragment_sizes.png");
  if (!series_plots) return;
  const std::string h5 = (fs::path(case_dir) / "series.h5").string();
  const std::vector<double> t = read_series(h5, "time");
  std::vector<double> t_ms(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) t_ms[k] = t[k] * 1e3;
  const struct {
    const char* dataset;
    const char* title;
    const char* y;
    double scale;
  } plots[] = {{"wall_force", "Wall force", "wall force (N)", 1.0}, {"damage_ratio", "Damage ratio", "broken / initial bonds", 1.0}};
  for (const auto& p : plots) {
    render::Chart c;
    c.title = p.title;
    c.x_label = "time (ms)";
    c.y_label = p.y;
    c.lines.push_back({p.dataset, t_ms, read_series(h5, p.dataset), false});
    write_chart(c, figures / (std::string(p.dataset) + ".png"));
  }
}

void write_lab_figures(const std::string& case_dir, const LabResult& r) {
  const fs::path figures = fs::path(case_dir) / "figures";
  const bool uniaxial = r.kind == TestKind::uniaxial, tension = r.kind == TestKind::tension;
  render::Chart c;
  c.title = uniaxial ? "Uniaxial compression" : tension ? "Direct tension" : "Brazilian test";
  c.x_label = uniaxial ? "axial strain (%)" : tension ? "axial extension (%)" : "diametral strain (%)";
  c.y_label = uniaxial ? "axial stress (MPa)" : tension ? "grip force / (pi D^2 / 4) (MPa)" : "2F / (pi D t) (MPa)";
  render::Line stress{uniaxial ? "axial stress" : "tensile stress", {}, {}, false};
  render::Line tensile{"tensile cracks", {}, {}, false}, shear{"shear cracks", {}, {}, false};
  for (const auto& s : r.curve) {
    stress.x.push_back(100.0 * s.strain);
    stress.y.push_back(s.stress * 1e-6);
    tensile.x.push_back(100.0 * s.strain);
    tensile.y.push_back(static_cast<double>(s.cracks_tensile));
    shear.x.push_back(100.0 * s.strain);
    shear.y.push_back(static_cast<double>(s.cracks_shear));
  }
  c.lines.push_back(stress);
  if (uniaxial && r.youngs_modulus > 0) {
    // the fitted tangent modulus through the middle of its window, drawn over the curve
    const double s_mid = 0.5 * r.peak_stress;
    double e_mid = 0.0;
    for (std::size_t k = 0; k < r.peak_index && k < r.curve.size(); ++k)
      if (r.curve[k].stress <= s_mid) e_mid = r.curve[k].strain;
    render::Line fit{"tangent E = " + format_double(std::round(r.youngs_modulus * 1e-7) / 100.0) + " GPa", {}, {}, false};
    for (double f : {0.0, 1.0}) {
      const double stress_at = f * r.peak_stress;
      fit.x.push_back(100.0 * (e_mid + (stress_at - s_mid) / r.youngs_modulus));
      fit.y.push_back(stress_at * 1e-6);
    }
    c.lines.push_back(fit);
  }
  write_chart(c, figures / "stress_strain.png");
  render::Chart cracks;
  cracks.title = "Cracks (broken bonds) against strain";
  cracks.x_label = c.x_label;
  cracks.y_label = "broken bonds";
  cracks.lines = {tensile, shear};
  write_chart(cracks, figures / "cracks.png");
}

void write_campaign_figures(const std::string& campaign_dir, const std::vector<CampaignCase>& cases,
                            const std::vector<std::string>& shapes, const std::vector<std::string>& modes,
                            std::ostream& log) {
  const fs::path figures = fs::path(campaign_dir) / "figures";
  fs::create_directories(figures);
  std::set<CampaignSetting> settings;
  for (const auto& k : cases)
    if (k.completed) settings.insert(k.setting);
  std::size_t written = 0;
  // cases of one (shape, mode, setting), all seeds
  auto matching = [&](const std::string& shape, const std::string& mode, const CampaignSetting& v) {
    std::vector<const CampaignCase*> out;
    for (const auto& k : cases)
      if (k.completed && k.shape == shape && k.setting == v && (k.mode == mode || shape == "sphere")) out.push_back(&k);
    return out;
  };

  // 1. against sphericity: a line per mode (the sphere, with one mode, ends every line)
  for (const auto& v : settings) {
    for (const auto& [field, title, unit] :
         {std::tuple{"max_wall_force", "Maximum wall force", "maximum wall force (N)"},
          std::tuple{"damage_ratio", "Final damage ratio", "damage ratio (broken / initial bonds)"}}) {
      render::Chart c;
      c.title = std::string(title) + " against sphericity, " + v.label() + " (mean and 95 % interval over replicates)";
      c.x_label = "sphericity";
      c.y_label = unit;
      for (const auto& mode : modes) {
        std::vector<std::pair<double, EnsembleSummary>> pts;
        for (const auto& shape : shapes) {
          const auto ks = matching(shape, mode, v);
          if (ks.empty()) continue;
          std::vector<double> values;
          for (const auto* k : ks) values.push_back(std::string(field) == "damage_ratio" ? k->damage_ratio : k->max_wall_force);
          pts.emplace_back(ks.front()->sphericity, summarize_ensemble(values));
        }
        std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        render::Line l{mode, {}, {}, true};
        // the modes' bars side by side where their lines meet (the sphere): 0.3 % of the range apart
        l.bar_offset = 0.003 * (static_cast<double>(c.lines.size()) - 0.5 * static_cast<double>(modes.size() - 1));
        for (const auto& [x, e] : pts) {  // one replicate: a point without a bar
          l.x.push_back(x);
          l.y.push_back(e.mean);
          l.y_low.push_back(e.ci95_low);
          l.y_high.push_back(e.ci95_high);
        }
        if (!l.x.empty()) c.lines.push_back(l);
      }
      if (c.lines.empty()) continue;
      write_chart(c, figures / (std::string(field) + "_vs_sphericity_" + v.tag() + ".png"));
      ++written;
    }
  }

  // 2. against time, one figure per shape: a line per mode and setting (first seed)
  for (const auto& shape : shapes) {
    for (const auto& [dataset, title, unit] : {std::tuple{"wall_force", "Wall force", "wall force (N)"},
                                               std::tuple{"damage_ratio", "Damage ratio", "broken / initial bonds"}}) {
      render::Chart c;
      c.title = std::string(title) + " against time, " + shape;
      c.x_label = "time (ms)";
      c.y_label = unit;
      for (const auto& mode : modes) {
        if (shape == "sphere" && mode != modes.front()) continue;
        for (const auto& v : settings) {
          const auto ks = matching(shape, mode, v);
          if (ks.empty()) continue;
          const std::string h5 = (fs::path(ks.front()->dir) / "series.h5").string();
          std::vector<double> t = read_series(h5, "time");
          for (double& x : t) x *= 1e3;
          c.lines.push_back({(shape == "sphere" ? std::string() : mode + ", ") + v.label(), t,
                             read_series(h5, dataset), false});
        }
      }
      if (c.lines.empty()) continue;
      write_chart(c, figures / (std::string(dataset) + "_vs_time_" + shape + ".png"));
      ++written;
    }
  }

  // parsed once per case, on first use: the size plots and the table share the first seed's file
  std::map<std::string, FragmentRows> fragment_rows;
  const auto fragments_of = [&](const CampaignCase& k) -> const FragmentRows& {
    auto it = fragment_rows.find(k.dir);
    if (it == fragment_rows.end())
      it = fragment_rows.emplace(k.dir, read_fragments_csv((fs::path(k.dir) / "fragments.csv").string())).first;
    return it->second;
  };

  // 3. fragment size distributions per setting, a line per shape and mode (first seed), and
  // the comparison table: mass passing at fixed fractions of the original size
  const std::vector<double> relative_sizes = {0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0};
  std::ostringstream table;
  table << "case,shape,mode,velocity,seed,fragments,largest_fragment_mass_fraction,d10,d50,d90,t10";
  for (double s : relative_sizes) table << ",passing_" << format_double(s) << "D";
  table << ",angle,resolution\n";
  for (const auto& v : settings) {
    render::Chart c;
    c.title = "Fragment size distributions, " + v.label();
    c.x_label = "equivalent diameter (mm)";
    c.y_label = "cumulative mass fraction passing";
    c.log_x = true;
    for (const auto& shape : shapes)
      for (const auto& mode : modes) {
        if (shape == "sphere" && mode != modes.front()) continue;
        const auto ks = matching(shape, mode, v);
        if (ks.empty()) continue;
        const FragmentRows& rows = fragments_of(*ks.front());
        c.lines.push_back(in_mm(shape == "sphere" ? shape : shape + " " + mode, size_curve(rows.diameter, rows.mass)));
      }
    if (c.lines.empty()) continue;
    write_chart(c, figures / ("fragment_sizes_" + v.tag() + ".png"));
    ++written;
  }
  for (const auto& k : cases) {
    if (!k.completed) continue;
    const FragmentRows& rows = fragments_of(k);
    const SizeCurve curve = size_curve(rows.diameter, rows.mass);
    auto passing_at = [&](double size) {
      double p = 0.0;
      for (std::size_t i = 0; i < curve.size.size(); ++i)
        if (curve.size[i] < size) p = curve.passing[i];  // strictly finer
      return p;
    };
    auto quantile = [&](double q) {
      for (std::size_t i = 0; i < curve.size.size(); ++i)
        if (curve.passing[i] >= q) return curve.size[i];
      return curve.size.empty() ? 0.0 : curve.size.back();
    };
    // debris (single particles) are not fragments
    const auto fragments = std::count_if(rows.particles.begin(), rows.particles.end(), [](std::int64_t n) { return n >= 2; });
    double largest = 0.0;
    for (std::size_t i = 1; i < curve.passing.size(); i += 2) largest = std::max(largest, curve.passing[i] - curve.passing[i - 1]);
    const double d0 = k.original_diameter;
    table << k.name << ',' << k.shape << ',' << k.mode << ',' << format_double(k.setting.velocity) << ',' << k.seed << ','
          << fragments << ',' << format_double(largest) << ',' << format_double(quantile(0.1)) << ','
          << format_double(quantile(0.5)) << ',' << format_double(quantile(0.9)) << ','
          << format_double(d0 > 0 ? passing_at(0.1 * d0) : 0.0);
    for (double s : relative_sizes) table << ',' << format_double(d0 > 0 ? passing_at(s * d0) : 0.0);
    table << ',' << format_double(k.setting.angle) << ',' << format_double(k.setting.resolution) << "\n";
  }
  write_csv_with_units((fs::path(campaign_dir) / "fragment_sizes.csv").string(), table.str());

  // 4. montages of the final frames: shapes down, modes across, one per setting
  for (const auto& v : settings) {
    std::vector<render::Image> tiles;
    bool any = false;
    for (const auto& shape : shapes)
      for (const auto& mode : modes) {
        const auto ks = matching(shape, mode, v);
        if (ks.empty() || (shape == "sphere" && mode != modes.front())) {
          tiles.emplace_back();
          continue;
        }
        render::CaseImageOptions o;
        o.image.width = 480;
        o.image.height = 270;
        // one replicate of the condition, named (the first seed that completed)
        o.title = (shape == "sphere" ? shape : shape + " · " + mode) + " · seed " + std::to_string(ks.front()->seed);
        tiles.push_back(render::render_last_frame(ks.front()->dir, o));
        any = true;
      }
    if (!any) continue;
    std::string mode_list;
    for (const auto& m : modes) {
      if (!mode_list.empty()) mode_list += ", ";
      mode_list += m;
    }
    render::write_png(render::montage(tiles, static_cast<int>(modes.size()),
                                      "Final frames at " + v.label() + ": shapes down, modes (" + mode_list +
                                          ") across"),
                      (figures / ("montage_" + v.tag() + ".png")).string());
    ++written;
  }
  log << "campaign: " << written << " figures in " << figures.string() << ", fragment_sizes.csv\n";
}

void write_jk_figure(const std::string& campaign_dir, const std::vector<double>& ecs, const std::vector<double>& t10,
                     const std::vector<std::string>& label, const JkFit& f) {
  render::Chart c;
  c.title = "JK drop-weight relation: t10 against the specific impact energy (mean and 95 % interval)";
  c.x_label = "Ecs (kWh/t)";
  c.y_label = "t10 (%)";
  std::vector<std::string> names;
  for (const auto& l : label)
    if (std::find(names.begin(), names.end(), l) == names.end()) names.push_back(l);
  // per label and energy, the replicates' mean with its 95 % interval
  for (const auto& name : names) {
    render::Line points{name, {}, {}, true};
    std::set<double> energies;
    for (std::size_t i = 0; i < ecs.size(); ++i)
      if (label[i] == name) energies.insert(ecs[i]);
    for (double e : energies) {
      std::vector<double> values;
      for (std::size_t i = 0; i < ecs.size(); ++i)
        if (label[i] == name && ecs[i] == e) values.push_back(t10[i]);
      const EnsembleSummary s = summarize_ensemble(values);
      points.x.push_back(e);
      points.y.push_back(s.mean);
      points.y_low.push_back(s.ci95_low);
      points.y_high.push_back(s.ci95_high);
    }
    points.bar_offset = 0.004 * (static_cast<double>(c.lines.size()) - 0.5 * static_cast<double>(names.size() - 1));
    c.lines.push_back(points);
  }
  const double e_top = ecs.empty() ? 0.0 : *std::max_element(ecs.begin(), ecs.end());
  if (!std::isfinite(f.A) && std::isfinite(f.Ab)) {  // the linear limit: only the slope is known
    c.lines.push_back({"t10 = " + format_double(std::round(f.Ab * 10) / 10) + " Ecs (the linear limit: A, b unbounded)",
                       {0.0, e_top}, {0.0, f.Ab * e_top}, false});
  }
  if (std::isfinite(f.A) && std::isfinite(f.b)) {
    render::Line curve{"t10 = " + format_double(std::round(f.A * 10) / 10) + " (1 - exp(-" +
                           format_double(std::round(f.b * 1000) / 1000) + " Ecs))",
                       {}, {}, false};
    const double e_max = *std::max_element(ecs.begin(), ecs.end());
    for (int k = 0; k <= 100; ++k) {
      const double e = e_max * k / 100.0;
      curve.x.push_back(e);
      curve.y.push_back(f.A * -std::expm1(-f.b * e));
    }
    c.lines.push_back(curve);
  }
  write_chart(c, fs::path(campaign_dir) / "figures" / "jk_t10_vs_energy.png");
}

void write_vp_figure(const std::string& campaign_dir, const std::vector<BreakageTrial>& trials,
                     const std::vector<std::string>& groups, const VogelPeukertFit& fit) {
  render::Chart c;
  c.title = "Breakage probability (Vogel & Peukert): fraction broken and 95 % Wilson interval";
  c.x_label = "x W (J m/kg)";
  c.y_label = "fraction broken (largest fragment < 80 % of the mass)";
  std::set<double> ks;
  double xw_max = 0.0;
  for (const auto& t : trials) {
    ks.insert(t.impacts);
    xw_max = std::max(xw_max, t.size * t.energy);
  }
  for (double k : ks) {
    // per condition (velocity and nominal size): the trials' mean x W, broken, trials
    struct Count {
      double xw_sum = 0.0;
      int broken = 0, trials = 0;
    };
    std::map<std::string, Count> counts;
    for (std::size_t i = 0; i < trials.size(); ++i)
      if (const auto& t = trials[i]; t.impacts == k) {
        auto& n = counts[i < groups.size() ? groups[i] : format_double(t.size * t.energy)];
        n.xw_sum += t.size * t.energy;
        n.broken += t.broken;
        n.trials += 1;
      }
    const std::string name = format_double(k) + (k == 1.0 ? " impact" : " impacts");
    render::Line points{name, {}, {}, true};
    std::vector<std::pair<double, Count>> sorted;
    for (const auto& [group, n] : counts) sorted.emplace_back(n.xw_sum / n.trials, n);
    std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [xw, n] : sorted) {
      // Wilson's score interval (Wilson 1927): sensible at 0 and at 1 of few trials
      const double z = 1.959963984540054, m = n.trials, p = n.broken / m;
      const double centre = (p + z * z / (2 * m)) / (1 + z * z / m);
      const double half = z / (1 + z * z / m) * std::sqrt(p * (1 - p) / m + z * z / (4 * m * m));
      points.x.push_back(xw);
      points.y.push_back(p);
      points.y_low.push_back(centre - half);
      points.y_high.push_back(centre + half);
    }
    c.lines.push_back(points);
    if (std::isfinite(fit.f_mat)) {
      render::Line curve{"fit, " + name, {}, {}, false};
      for (int i = 0; i <= 100; ++i) {
        const double xw = xw_max * i / 100.0;
        curve.x.push_back(xw);
        curve.y.push_back(-std::expm1(-fit.f_mat * k * std::max(0.0, xw - fit.x_w_min)));
      }
      c.lines.push_back(curve);
    }
  }
  write_chart(c, fs::path(campaign_dir) / "figures" / "vp_breakage_probability.png");
}

}  // namespace agglo
