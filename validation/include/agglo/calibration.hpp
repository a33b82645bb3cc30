#pragma once
// Calibration of the parallel-bond micro-parameters against measured macro-properties, the
// iterative procedure PFC users follow (Potyondy & Cundall 2004, sec. 3.3; Itasca's PFC
// "material-modeling support" notes), made automatic:
//   - Young's modulus E scales about linearly with the moduli: the bond modulus E-bar and the
//     contact modulus E_c are scaled together (their ratio kept);
//   - Poisson's ratio nu is set by the stiffness ratio k_n/k_s (bond and contact together);
//   - the UCS scales with the bond strengths: tensile strength and cohesion (and their standard
//     deviations) scaled together, their ratio kept.
// Unknowns x = (ln E-bar, ln kappa, ln sigma-bar_c), residuals y = (ln E, nu, ln UCS), each
// macro-property the mean over the seeds (the same packed specimens at every iteration, so
// the map is deterministic). Steps are quasi-Newton (Broyden's "good" update, in log space)
// from the scaling Jacobian diag(1, 0.1, 1), limited to a factor 3 (moduli, strengths) and 2
// (stiffness ratio) per iteration, kappa kept within its bounds. When kappa sits at a bound
// and nu is still on the wrong side of its target, nu is out of reach: the other two are fitted
// with kappa fixed and the nu ceiling is tabulated over a sweep of kappa.
//
// With a direct tensile strength target (and a direct tension case) a fourth unknown is fitted:
// the bond friction angle phi-bar of the Mohr-Coulomb shear strength tau-bar_c = c-bar -
// sigma-bar tan(phi-bar) (PFC5's linear parallel bond and flat joint). It is the micro-parameter
// that moves the model's UCS / direct-tensile ratio most (docs/validation.md): a bond pulled
// apart fails in shear once tan(phi-bar) erodes its cohesion, a compressed one gains shear
// strength. Unknown ln tan(phi-bar), residual ln sigma_t; the start Jacobian's new row and
// column (d ln UCS / d ln tan = -0.4, d ln sigma_t / d ln tan = -0.8, d ln sigma_t / d ln
// sigma-bar_c = 1) are the slopes measured on the 10 x 20 mm cylinder between 28 and 70 degrees;
// phi-bar kept within its bounds, and when it sits at one with sigma_t still on the wrong side,
// sigma_t is out of reach and the others are fitted with phi-bar fixed.
//
// An evaluation whose nu is outside (0, 0.5) is no elastic response (a weak specimen dilating by
// its own cracks before mid-peak, as at a friction angle near 80 degrees): it is kept in the
// history but neither updates the Jacobian nor is returned, and the next step, from the last
// point, is halved.
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "agglo/case_config.hpp"
#include "agglo/lab_test.hpp"

namespace agglo {

// The fitted micro-parameters (the bond's; the contact's follow in proportion).
struct MicroParameters {
  double modulus = 0.0;          // Pa, bond effective modulus E-bar
  double stiffness_ratio = 0.0;  // bond k-bar_n / k-bar_s
  double strength = 0.0;         // Pa, bond tensile strength sigma-bar_c
  std::optional<double> friction_angle;  // degrees, bond phi-bar; empty: the start material's
};

// `start` with the micro-parameters of p: E_c scaled with E-bar, the contact stiffness ratio
// with the bond's, cohesion and the standard deviations with the tensile strength; the bond
// friction angle when p has one.
Material with_micro(const Material& start, const MicroParameters& p);
MicroParameters micro_of(const Material& m);

struct MacroProperties {
  double youngs_modulus = 0.0, poisson_ratio = 0.0, ucs = 0.0;
  double direct_tensile_strength = 0.0;  // Pa; 0 when not measured or not simulated
};

struct Evaluation {
  MicroParameters micro;
  std::vector<MacroProperties> per_seed;
  MacroProperties mean, std;  // over the seeds (std: sample standard deviation, 0 for one seed)
  double seconds = 0.0;
};

// Packed specimens of one case, one per seed, reused by every evaluation.
struct LabSpecimens {
  CaseConfig config;
  std::vector<std::int64_t> seeds;
  std::vector<Particles> particles;
};

// Packs (or reloads from the case's cache, one file per seed) the specimen of each seed.
LabSpecimens prepare_specimens(const CaseConfig& c, const std::vector<std::int64_t>& seeds, int parallel);

// Runs the case's test with `material` on every specimen, `parallel` at once (0 = cores).
std::vector<LabResult> run_on_specimens(const LabSpecimens& s, const Material& material, int parallel);

struct CalibrationOptions {
  MacroProperties target;
  double tolerance_youngs_modulus = 0.02;  // relative
  double tolerance_poisson_ratio = 0.01;   // absolute
  double tolerance_ucs = 0.02;             // relative
  double tolerance_direct_tensile_strength = 0.03;  // relative
  int iterations = 8;
  double stiffness_ratio_min = 1.0, stiffness_ratio_max = 10.0;
  double friction_angle_min = 5.0, friction_angle_max = 80.0;  // degrees, bounds of phi-bar when fitted
  int parallel = 0;
  std::vector<double> poisson_sweep;       // kappa values of the ceiling table (empty: none)
  std::ostream* log = nullptr;
};

// Whether a bounded unknown's target (nu through kappa, sigma_t through phi-bar) is within reach,
// from where the unknown is and `want`, the residual in the direction the unknown must move (> 0:
// it must rise) against its tolerance: reachable wherever it is once the target is met; out of
// reach at a bound with the residual still beyond it; reachable inside the bounds during the
// iterations (`final_state` false); otherwise unchanged (nullopt).
std::optional<bool> bounded_target_reachable(bool at_min, bool at_max, double want, double tolerance, bool final_state);

struct CalibrationResult {
  std::vector<Evaluation> history;  // every evaluation, the start first
  std::size_t best = 0;             // index in history of the one returned
  Material material;                // start with the best micro-parameters
  bool converged = false;
  bool poisson_reachable = true;
  bool tension_reachable = true;    // the direct tensile target within the friction-angle bounds
  std::vector<std::pair<double, double>> poisson_ceiling;  // (kappa, mean nu) when out of reach
  std::vector<LabResult> runs;      // the tests of the returned evaluation, one per seed
  std::vector<LabResult> tension_runs;  // its direct tension tests (when fitted), one per seed
  // the last quasi-Newton Jacobian d(ln E, nu, ln UCS[, ln sigma_t]) / d(ln E-bar, ln kappa,
  // ln sigma-bar_c[, ln tan phi-bar]), row-major: what correct_lab_fit steps with
  std::vector<std::vector<double>> jacobian;
  bool fitted_tension = false;
  [[nodiscard]] const Evaluation& final() const { return history.at(best); }
};

// Fits `start`'s micro-parameters on the uniaxial specimens, and its bond friction angle on the
// direct tension specimens when o.target.direct_tensile_strength > 0 (`tension` then required).
CalibrationResult calibrate(const LabSpecimens& uniaxial, const Material& start, const CalibrationOptions& o,
                            const LabSpecimens* tension = nullptr);

// A material that differs from a calibrated one in parameters the laboratory fit did not fit
// (an impact step's strength scatter or damping) moves its E, nu, UCS (and direct sigma_t):
// evaluated on the same specimens, its micro-parameters are stepped once by the calibration's
// final Jacobian toward the targets (bounds as in calibrate). `before` is that evaluation.
struct LabCorrection {
  Material material;
  Evaluation before;
};
LabCorrection correct_lab_fit(const LabSpecimens& uniaxial, const LabSpecimens* tension, const Material& m,
                              const CalibrationResult& fit, const CalibrationOptions& o);

// Runs job(i) for i < count on `parallel` threads (0 = one per core); rethrows the first failure.
void run_in_parallel(std::size_t count, int parallel, const std::function<void(std::size_t)>& job);

// The calibration's evaluation of one material: every seed's E, nu, UCS (and direct sigma_t).
Evaluation evaluate_material(const LabSpecimens& uniaxial, const LabSpecimens* tension, const Material& m, int parallel);

}  // namespace agglo
