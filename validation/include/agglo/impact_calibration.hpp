#pragma once
// The second calibration step: fitting to impact behaviour the micro-parameters that the
// compression fit leaves free or cannot see, as the study this project reproduces did with a
// single coal lump impact test after its uniaxial tests.
//
// Unknowns (each a named parameter of the material, applied by apply_impact_unknown):
//   - strength_cv: the scatter of both bond strengths, as a coefficient of variation (the normal
//     law's std / mean for tensile strength and cohesion alike; the Weibull law's modulus m whose
//     CV that is, CV^2 = Gamma(1 + 2/m) / Gamma(1 + 1/m)^2 - 1). Compression sees it mostly as a
//     lower UCS, which the strength level makes up (below); breakage in impact sees it as more
//     weak bonds to break.
//   - viscous_ratio: zeta of the contact dashpots (normal and shear): the restitution of a lump.
//   - bond_viscous_ratio: the bond dashpots' zeta (normal, shear and rotational alike).
// Targets: ensemble means over packings of damage_ratio, mass_fraction_broken (1 - the largest
// fragment's mass fraction), breakage_probability (the fraction of replicates whose largest
// fragment holds less than 80 % of the mass), t10, restitution (of the lump's centre of mass,
// rebound over approach speed) or max_wall_force, at a stated condition.
//
// The compression targets stay met: at every evaluation the strength level (tensile strength
// and cohesion with their scatter, in proportion) is scaled by UCS_target / UCS, the UCS of the
// uniaxial specimens with the evaluation's unknowns at the compression fit's level (the
// quasi-static test is nearly homogeneous of degree one in the strengths: forces and
// displacements scale with them); the caller reports E, nu and UCS after the fit.
//
// Each evaluation is an ensemble over the same packings (common random numbers: the map from
// unknowns to quantities is then deterministic, its chaos averaged over the replicates). Its
// standard error enters the fit: residuals are weighted by sigma_k^2 = se_sim,k^2 +
// se_measured,k^2, the fit stops once every residual is within max(tolerance_k, sigma_k / 4), and
// the unknowns' covariance is (J^T W J)^-1 at the returned point, W = diag(1 / sigma^2), J the
// Jacobian (finite differences of step `step` from the start, then Broyden's updates); the step to
// the least-squares point that remains is added to the standard errors in quadrature. With one
// unknown and one target the fit is a bracketed root search (secant steps until the residual
// changes sign, then false position), and the 95 % interval is the unknown's profile (the values
// whose chi^2 is within 3.84 of the best, found by evaluations: honest where the response
// saturates, open where the data do not bound it); otherwise the intervals are +-1.96 standard
// errors (normal approximation). With 8 replicates a side they cover the truth about 93 times in
// 100 (tests/test_impact_calibration.cpp).
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "agglo/material.hpp"

namespace agglo {

// The impact quantities a target may name, and their units.
const std::vector<std::string>& impact_quantities();
std::string impact_quantity_unit(const std::string& quantity);

// A parameter the impact step may fit: its bounds, finite-difference step and start value.
struct ImpactUnknown {
  std::string name;
  double start = 0.0, lower = 0.0, upper = 1.0, step = 0.1;
};

// The unknown `name` as it stands in `m` (the start of the fit).
ImpactUnknown impact_unknown_of(const std::string& name, const Material& m);
// `m` with the unknown set to `value`.
Material apply_impact_unknown(Material m, const std::string& name, double value);
// The default unknown for a target quantity: restitution -> viscous_ratio, otherwise strength_cv.
std::string default_impact_unknown(const std::string& quantity);

// The Weibull modulus whose coefficient of variation is `cv` (bisection on the Gamma formula);
// and the CV of a modulus.
double weibull_modulus_of_cv(double cv);
double weibull_cv(double modulus);

// An ensemble's statistic of one quantity: mean and standard error over the replicates (for
// breakage_probability the binomial one, from (k + 1/2) / (n + 1) so that 0 and n keep a spread).
struct EnsembleValue {
  double mean = 0.0, standard_error = 0.0;
  std::vector<double> per_replicate;
};
EnsembleValue ensemble_value(const std::string& quantity, const std::vector<double>& per_replicate);

struct ImpactFitTarget {
  std::string label;         // for logs and outputs
  double value = 0.0, uncertainty = 0.0, tolerance = 0.0;
};

// One evaluation of every target at a point of the unknowns.
struct ImpactEvaluation {
  std::vector<double> unknowns;
  std::vector<EnsembleValue> values;  // one per target
  double seconds = 0.0;
  std::string note;                   // what the evaluation was for (start, finite difference, step)
};

struct ImpactFitOptions {
  int iterations = 6;
  std::ostream* log = nullptr;
};

struct ImpactFitResult {
  std::vector<ImpactEvaluation> history;
  std::size_t best = 0;
  bool converged = false;                 // every residual within max(tolerance, sigma / 4)
  std::vector<double> standard_error;     // of each unknown, from (J^T W J)^-1
  std::vector<std::vector<double>> covariance;
  std::vector<std::vector<double>> jacobian;  // d value_k / d unknown_j at the end
  std::vector<bool> at_bound;             // the unknown ended at a bound with its residual pointing beyond
  // 95 % interval of each unknown: with one unknown its profile (chi^2 within 3.84 of the
  // returned point's, by evaluations; `open_*` where it reaches a bound), otherwise +-1.96
  // standard errors ("linearised"); with a profile, standard_error is its half width / 1.96
  std::vector<double> low, high;
  std::vector<bool> open_low, open_high;
  std::string interval = "linearised";
  std::vector<std::string> failures;      // evaluations whose simulation failed (the bounds closed in)
  [[nodiscard]] const ImpactEvaluation& final() const { return history.at(best); }
};

using ImpactEvaluator = std::function<std::vector<EnsembleValue>(const std::vector<double>& unknowns)>;

// Fits the unknowns (at least one target per unknown) to the targets by weighted Gauss-Newton
// steps from a finite-difference Jacobian, updated by Broyden's rule; steps kept within the
// bounds. Returns the evaluation of least weighted squared error.
ImpactFitResult fit_impact(const ImpactEvaluator& evaluate, const std::vector<ImpactUnknown>& unknowns,
                           const std::vector<ImpactFitTarget>& targets, const ImpactFitOptions& options = {});

}  // namespace agglo
