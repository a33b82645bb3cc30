#pragma once
// The impact step of `agglo calibrate` ([[calibration.targets.impact]]): the ensembles of impact
// runs each evaluation needs (in process, one packing per seed, reused by every evaluation),
// around the fit of validation/include/agglo/impact_calibration.hpp.
#include <iosfwd>
#include <string>
#include <vector>

#include "agglo/calibration.hpp"
#include "agglo/case_config.hpp"
#include "agglo/impact_calibration.hpp"

namespace agglo {

class JsonObject;

struct ImpactStepResult {
  std::vector<ImpactUnknown> unknowns;
  std::vector<ImpactFitTarget> targets;
  ImpactFitResult fit;
  Material material;              // the calibrated material with the impact unknowns, lab-corrected
  Evaluation compression;         // E, nu, UCS (and direct sigma_t) of `material`
  bool compression_met = false;   // within the calibration's tolerances
  std::vector<Evaluation> lab_before;  // per evaluation: the lab properties before its correction
  std::string status;             // converged, not_converged or out_of_reach
  // The strength level's uncertainty carried into the targets: sigma of ln(level) from the lab
  // fit's UCS (its seeds' standard error and the measured UCS's), each target's sensitivity
  // d value / d ln(level) (a finite difference at the start), and the standard deviation that
  // adds to each target's (in quadrature, as if independent).
  double level_sigma = 0.0;
  std::vector<double> level_sensitivity, level_contribution;
};

// Runs the impact step on the laboratory fit's result. `uniaxial` (and `tension` when the lab fit
// fitted it) are the lab fit's specimens, used to keep the compression targets met.
ImpactStepResult run_impact_step(const CalibrationConfig& cfg, const CalibrationResult& lab, const LabSpecimens& uniaxial,
                                 const LabSpecimens* tension, const CalibrationOptions& lab_options,
                                 const std::string& out, std::ostream& log);

// calibration.json's "impact" object, and impact_iterations.csv's text.
JsonObject impact_step_json(const CalibrationConfig& cfg, const ImpactStepResult& r);
std::string impact_iterations_csv(const ImpactStepResult& r);

}  // namespace agglo
