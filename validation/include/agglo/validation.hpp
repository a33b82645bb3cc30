#pragma once
// `agglo validate`: measured against simulated, the structure of the residuals, the candidate
// causes, the extensions of the model fitted to the data and their gain on held-out
// conditions. The simulations are behind `Simulator`, so the CLI runs them as child processes
// and the tests in process. Statistics in docs/validation.md.
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "agglo/json.hpp"
#include "agglo/measurements.hpp"

namespace agglo {

using Overrides = std::vector<std::pair<std::string, std::string>>;

// One simulation: a condition, a seed and material overrides (dotted keys as in --set).
struct SimJob {
  Conditions conditions;
  std::int64_t seed = 1;
  Overrides sets;
  std::string tag;  // a readable name: condition, extension, parameter, seed
};
struct SimOutcome {
  bool ok = false;
  std::string error;
  std::map<std::string, double> values;  // summary.json fields (numbers)
};
// Runs a batch (in any order, possibly in parallel); returns one outcome per job, in order.
using Simulator = std::function<std::vector<SimOutcome>(const std::vector<SimJob>&)>;

// A candidate extension: one parameter, swept over a grid; its value 0 is the base model.
struct Extension {
  std::string name;        // weibull | rate | rolling | bond_friction
  std::string cause;       // what it explains, in words
  std::string parameter;   // printed name of the fitted parameter
  std::string unit;
  // the overrides for parameter value x (x > 0); x is the scan variable (1/m for Weibull)
  std::function<Overrides(double)> sets;
  // the physical parameter for scan value x (m = 1/x for Weibull), for the report
  std::function<double(double)> physical;
  std::vector<double> grid;  // scan values > 0, increasing
  std::vector<std::string> linked_tests;  // cause tests whose significance points at it
};
// base_bond_friction_angle: the base material's phi-bar (degrees), the origin of bond_friction
std::vector<Extension> standard_extensions(double base_bond_friction_angle = 28.0);

struct ValidationOptions {
  std::vector<std::int64_t> seeds = {1, 2, 3};
  // bond_friction is not in the default set: it is fitted when named (--extensions)
  std::vector<std::string> extensions = {"weibull", "rate", "rolling"};
  double base_bond_friction_angle = 28.0;  // degrees, the base material's (the origin of bond_friction)
  // "all": fit every extension; "significant": only those a significant cause test points at
  std::string fit = "all";
  double alpha = 0.05;              // family-wise, Bonferroni over the cause tests applied
  double measurement_noise = 0.0;   // relative std of the measurement error, if known
  std::map<std::string, std::vector<double>> grids;  // replaces an extension's grid
  int bootstrap = 2000;
};

struct CauseTest {
  std::string name;        // level, rate_trend, size_trend, scatter, compression_tension
  std::string description;
  bool applicable = false;
  std::string why_not;     // when not applicable
  double statistic = 0.0;  // t or F
  double effect = 0.0;     // slope, ratio or difference
  double effect_error = 0.0;
  double p_value = 1.0;
  bool significant = false;
  std::string extension;   // the extension it points at ("" = recalibration)
  std::string caution;     // what may bias the test's evidence ("" = nothing known)
};

// One (condition, quantity) point.
struct Point {
  std::size_t condition = 0;
  std::string quantity;
  double measured = 0.0, measured_std = 0.0;  // mean and std of the repeats
  int repeats = 0;
  double simulated = 0.0, simulated_std = 0.0;  // mean and std over seeds
  int seeds = 0;
  double residual = 0.0;     // ln(measured / simulated)
  double uncertainty = 0.0;  // of the residual
  // the model's part of it (its seeds' standard error): the conditions that reuse a specimen's
  // packings share it, so it is common to their points, not independent between them
  double model_uncertainty = 0.0;
};

// The inverse-variance weighted mean of residuals r (uncertainties u, w = 1/u^2, W = sum w) and
// its standard error when the part `shared` of each u is common to the points of one packing
// (the model's seeds: the conditions that reuse a specimen geometry's packings, at other rates
// or crushed and pulled apart, share their offset, which does not average out over them):
// se^2 = S sum_i w_i^2 (u_i^2 - shared_i^2) / W^2 + sum_packings (sum_{i in it} w_i shared_i)^2 / W^2,
// S the reduced chi2 about the mean where there are 4 points or more and it exceeds 1, else 1.
// Every point a packing of its own (or shared = 0) gives the independent points' sqrt(S / W).
struct WeightedLevel {
  double mean = 0.0, se = 0.0;
};
WeightedLevel weighted_level(const std::vector<double>& r, const std::vector<double>& u,
                             const std::vector<double>& shared, const std::vector<std::string>& packing);

struct ExtensionFit {
  std::string name;
  bool fitted = false;
  std::string skipped;  // why not
  double estimate = 0.0, estimate_low = 0.0, estimate_high = 0.0;  // physical parameter and its ~1-sigma range
  double scan_estimate = 0.0;
  double train_objective_base = 0.0, train_objective = 0.0;
  // RMS relative, leave one condition out. The base it is judged against is the base model
  // recalibrated: its levels (the strengths' together, each other quantity's own: the mean
  // residual over the training conditions) taken out, so that an extension is not credited with a level shift recalibration would give
  // (packing scatter between the measured and the simulated specimens is one).
  double heldout_error_base = 0.0, heldout_error = 0.0;
  double heldout_error_base_as_is = 0.0;  // the base model without its level fitted
  double heldout_error_base_std = 0.0, heldout_error_std = 0.0;
  double gain = 0.0, gain_std = 0.0;  // heldout_error_base - heldout_error, bootstrap std
  // the two spreads gain_std is the larger of: the conditions resampled, the data redrawn
  double gain_std_conditions = 0.0, gain_std_data = 0.0;
  // accepted: gain > threshold x gain_std (threshold: two, or the one-sided normal quantile of
  // alpha / the number of extensions fitted when that is larger: Bonferroni over them)
  double threshold = 2.0;
  bool accepted = false;
  std::vector<double> scan;                 // grid values (0 first)
  std::vector<double> scan_objective;       // whole-data objective on the grid
  std::vector<Point> points;                // predictions at the final estimate
  std::vector<double> heldout_residuals;    // per point, LOO
};

struct ValidationResult {
  std::string data_file;
  std::vector<ConditionGroup> groups;
  std::vector<Point> points;  // base model
  double error = 0.0, error_std = 0.0;  // RMS relative error of the base model
  double chi2_per_point = 0.0;
  std::vector<CauseTest> tests;          // ranked: significant first, by p-value
  std::vector<ExtensionFit> fits;
  std::string named_cause;               // extension name, or "" when nothing significant
  std::string conclusion;                // in words
  std::size_t simulations = 0, failed_simulations = 0;
};

ValidationResult validate_measurements(const MeasurementSet& data, const Simulator& sim, const ValidationOptions& o);

JsonObject validation_json(const ValidationResult& r, const ValidationOptions& o);
std::string validation_markdown(const ValidationResult& r, const ValidationOptions& o,
                                const std::vector<std::string>& figures);

// The overrides that set a condition on its base case (configs/validation/TEST.toml): size ->
// specimen.diameter (lab) or specimen.equivalent_diameter (impact), strain_rate ->
// test.strain_rate, velocity -> impact.velocity, mode -> impact.mode, shape -> specimen.shape.
Overrides condition_overrides(const Conditions& c);

// A simulator that runs laboratory tests (uniaxial, Brazilian) in this process, one after the
// other, each specimen packed once (tests, small studies). `bases_dir` holds TEST.toml;
// `common` overrides every case (e.g. the material file).
Simulator in_process_lab_simulator(const std::string& bases_dir, const Overrides& common);

// Statistics (exposed for tests): regularised incomplete beta, Student t and F tails.
double incomplete_beta(double a, double b, double x);
double student_t_two_sided_p(double t, double dof);
double f_upper_p(double f, double d1, double d2);

}  // namespace agglo
