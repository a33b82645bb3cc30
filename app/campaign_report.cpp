#include "campaign_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>

#include "agglo/ensemble.hpp"
#include "agglo/json.hpp"

namespace agglo {

namespace fs = std::filesystem;

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

std::string cell(double x) { return std::isfinite(x) ? format_double(x) : std::string(); }

// 3 significant digits, for the words of study.md (the CSVs keep full precision)
std::string short_number(double x) {
  if (!std::isfinite(x)) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

using Condition = std::tuple<std::string, std::string, double>;  // shape, mode, velocity

// Per condition and quantity, the values in the order of the seeds (NaN: not completed).
std::map<Condition, std::vector<std::vector<double>>> by_condition(const std::vector<CampaignRun>& runs,
                                                                   const std::vector<std::int64_t>& seeds) {
  std::map<Condition, std::vector<std::vector<double>>> v;
  const std::size_t nq = campaign_quantities().size();
  for (const auto& r : runs) {
    auto& c = v[{r.shape, r.mode, r.velocity}];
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
    const Condition c{r.shape, r.mode, r.velocity};
    if (std::find(order.begin(), order.end(), c) == order.end()) order.push_back(c);
  }
  return order;
}

struct Comparison {
  double velocity;
  std::size_t quantity;
  const char* kind;  // "mode" or "shape"
  std::string shape_a, mode_a, shape_b, mode_b;
  DifferenceSummary d;
};

// The modes of each shape against each other (paired: the same packings, seed by seed), and each
// shape in each mode against the sphere (unpaired: Welch). a minus b, as listed.
std::vector<Comparison> comparisons(const std::map<Condition, std::vector<std::vector<double>>>& values,
                                    const CampaignConfig& c) {
  std::vector<Comparison> out;
  const auto add = [&](double v, std::size_t q, const char* kind, const std::string& sa, const std::string& ma,
                       const std::string& sb, const std::string& mb, bool paired) {
    const auto a = values.find({sa, ma, v}), b = values.find({sb, mb, v});
    if (a == values.end() || b == values.end()) return;
    out.push_back({v, q, kind, sa, ma, sb, mb,
                   paired ? paired_difference(a->second[q], b->second[q]) : welch_difference(a->second[q], b->second[q])});
  };
  const bool sphere = std::find(c.shapes.begin(), c.shapes.end(), "sphere") != c.shapes.end();
  for (double v : c.velocities)
    for (std::size_t q = 0; q < campaign_quantities().size(); ++q) {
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
  double velocity;
  std::size_t quantity;
  std::string mode;
  std::size_t shapes;
  RankCorrelation r;
};

// Per velocity, quantity and mode: Spearman's rho of the quantity with sphericity over every
// completed run of that mode (the sphere, with its one mode, in every mode's set, as in the
// figures), over at least three shapes.
std::vector<Correlation> correlations(const std::vector<CampaignRun>& runs, const CampaignConfig& c) {
  std::vector<Correlation> out;
  for (double v : c.velocities)
    for (std::size_t q = 0; q < campaign_quantities().size(); ++q)
      for (const auto& mode : c.modes) {
        std::vector<double> x, y;
        std::vector<std::string> shapes;
        for (const auto& r : runs) {
          if (!r.completed || r.velocity != v || !(r.mode == mode || r.shape == "sphere")) continue;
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

}  // namespace

const std::vector<std::string>& campaign_quantities() {
  static const std::vector<std::string> q = {"max_wall_force", "damage_ratio", "fragment_count",
                                             "largest_fragment_mass_fraction", "t10"};
  return q;
}

CampaignRun campaign_run(const std::string& shape, const std::string& mode, double velocity, std::int64_t seed,
                         const SummaryFile& summary) {
  CampaignRun r{shape, mode, velocity, seed, summary.completed(), nan, {}};
  for (const auto& q : campaign_quantities()) r.values.push_back(r.completed ? summary.number(q) : nan);
  if (r.completed) r.sphericity = summary.number("sphericity");
  return r;
}

void write_campaign_report(const fs::path& out, const std::vector<CampaignRun>& runs, const CampaignConfig& c,
                           const std::string& campaign_path) {
  const auto& quantities = campaign_quantities();
  const auto values = by_condition(runs, c.seeds);
  const std::vector<Condition> order = conditions_in_order(runs);

  // conditions.csv: one row per condition; per quantity Q_n, mean, std, sem, 95 % interval
  {
    std::ostringstream csv;
    csv << "shape,mode,velocity,replicates,n";
    for (const auto& q : quantities)
      for (const char* stat : {"n", "mean", "std", "sem", "ci95_low", "ci95_high"}) csv << "," << q << "_" << stat;
    csv << "\n";
    for (const auto& cond : order) {
      const auto& [shape, mode, velocity] = cond;
      std::size_t replicates = 0, completed = 0;
      for (const auto& r : runs)
        if (r.shape == shape && r.mode == mode && r.velocity == velocity) {
          ++replicates;
          completed += r.completed;
        }
      csv << shape << "," << mode << "," << format_double(velocity) << "," << replicates << "," << completed;
      for (const auto& v : values.at(cond)) {
        const EnsembleSummary e = summarize_ensemble(v);
        csv << "," << e.n << "," << cell(e.mean) << "," << cell(e.std) << "," << cell(e.sem) << "," << cell(e.ci95_low) << ","
            << cell(e.ci95_high);
      }
      csv << "\n";
    }
    write_file_atomically((out / "conditions.csv").string(), csv.str());
  }

  const std::vector<Comparison> cmp = comparisons(values, c);
  {
    std::ostringstream csv;
    csv << "velocity,quantity,comparison,shape_a,mode_a,shape_b,mode_b,paired,n_a,n_b,difference,ci95_low,ci95_high,dof,"
           "resolved,replicates_needed\n";
    for (const auto& k : cmp)
      csv << format_double(k.velocity) << "," << quantities[k.quantity] << "," << k.kind << "," << k.shape_a << "," << k.mode_a
          << "," << k.shape_b << "," << k.mode_b << "," << (k.d.paired ? "true" : "false") << "," << k.d.n_a << "," << k.d.n_b
          << "," << cell(k.d.mean) << "," << cell(k.d.ci95_low) << "," << cell(k.d.ci95_high) << "," << cell(k.d.dof) << ","
          << (k.d.resolved ? "true" : "false") << ","
          << (k.d.replicates_needed ? std::to_string(k.d.replicates_needed) : std::string()) << "\n";
    write_file_atomically((out / "comparisons.csv").string(), csv.str());
  }

  const std::vector<Correlation> cor = correlations(runs, c);
  {
    std::ostringstream csv;
    csv << "velocity,quantity,mode,shapes,n,spearman_rho,ci95_low,ci95_high,resolved\n";
    for (const auto& k : cor)
      csv << format_double(k.velocity) << "," << quantities[k.quantity] << "," << k.mode << "," << k.shapes << "," << k.r.n
          << "," << cell(k.r.rho) << "," << cell(k.r.ci95_low) << "," << cell(k.r.ci95_high) << ","
          << (k.r.resolved ? "true" : "false") << "\n";
    write_file_atomically((out / "correlations.csv").string(), csv.str());
  }

  // study.md: the same in words, per velocity
  std::ostringstream md;
  std::size_t completed = 0;
  for (const auto& r : runs) completed += r.completed;
  md << "# Study report\n\n"
     << "Campaign `" << campaign_path << "`: " << order.size() << " conditions (shape, mode, velocity), " << c.seeds.size()
     << " replicate" << (c.seeds.size() == 1 ? "" : "s") << " each (seeds";
  for (auto s : c.seeds) md << " " << s;
  md << "), " << completed << " of " << runs.size() << " runs completed. Intervals are 95 %: Student's t for a condition "
     << "and for the paired mode differences (the modes of a shape share its packings), Welch's for a shape against the "
     << "sphere (independent packings), Fisher's z for Spearman's rank correlation with sphericity. A difference is "
     << "*resolved* when its interval excludes 0; otherwise the number of replicates per condition that would resolve "
     << "it at the observed scatter is given (a true difference near zero never resolves). The numbers are in "
     << "`conditions.csv`, `comparisons.csv` and `correlations.csv`.\n";
  for (double v : c.velocities) {
    md << "\n## " << format_double(v) << " m/s\n";
    std::size_t resolved = 0, total = 0;
    for (const char* kind : {"mode", "shape"}) {
      bool header = false;
      for (const auto& k : cmp) {
        if (k.velocity != v || std::string(k.kind) != kind) continue;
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
      if (k.velocity != v) continue;
      if (!header) {
        md << "\nRank correlation with sphericity (Spearman, over the runs of each mode; the sphere in every mode):\n\n"
           << "| quantity | mode | shapes | runs | rho | 95 % interval | verdict |\n|---|---|---|---|---|---|---|\n";
        header = true;
      }
      md << "| " << quantities[k.quantity] << " | " << k.mode << " | " << k.shapes << " | " << k.r.n << " | "
         << short_number(k.r.rho) << " | [" << short_number(k.r.ci95_low) << ", " << short_number(k.r.ci95_high) << "] | "
         << (k.r.resolved ? "resolved" : "unresolved") << " |\n";
    }
    md << "\nAt " << format_double(v) << " m/s the ensemble resolves " << resolved << " of " << total
       << " differences between conditions.\n";
  }
  write_file_atomically((out / "study.md").string(), md.str());
}

}  // namespace agglo
