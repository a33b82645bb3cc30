#pragma once
// Laboratory tests of a bonded specimen between two platens, the calibration tests of PFC
// (Potyondy & Cundall 2004, sec. 3.2): the platens are two rigid walls moving toward each
// other at a constant speed, with PFC local damping for quasi-static loading.
// - uniaxial: a cylinder (axis z) compressed along its axis; axial stress = mean platen force /
//   (pi D^2 / 4), axial strain = closure / initial platen separation, lateral strain from the
//   mean radial position of the particles in the middle third of the height; Young's modulus,
//   Poisson's ratio and the uniaxial compressive strength (UCS, the peak stress).
// - brazilian: a disc (axis y) pressed across a diameter by platens along z; tensile strength
//   sigma_t = 2 F / (pi D t) at the peak force (ISRM suggested method).
// - tension: a cylinder (axis z) pulled apart by two grips, the particles near its ends driven
//   at a prescribed speed (direct tension); tensile strength = peak mean grip force / (pi D^2/4).
// The runner is a function of the case and the particles, so a calibration can rerun a
// specimen with other micro-parameters without packing it again.
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "agglo/case_config.hpp"
#include "agglo/impact_case.hpp"
#include "agglo/simulation.hpp"
#include "agglo/specimen.hpp"

namespace agglo {

// One row of the stress-strain record: averages over the sampling interval that ends here.
struct LabSample {
  double time = 0.0;            // s
  double strain = 0.0;          // axial (uniaxial) or diametral (Brazilian) strain, compression positive
  double stress = 0.0;          // Pa: axial stress (uniaxial) or 2F/(pi D t) (Brazilian)
  double lateral_strain = 0.0;  // uniaxial: radial strain of the middle third, expansion positive
  double force_bottom = 0.0;    // N, compressive load on the lower platen
  double force_top = 0.0;       // N, on the upper platen
  std::size_t cracks_tensile = 0, cracks_shear = 0;  // bonds broken so far, by mode
};

struct LabResult {
  TestKind kind = TestKind::uniaxial;
  std::vector<LabSample> curve;
  std::size_t peak_index = 0;
  double peak_stress = 0.0;     // Pa: the UCS (uniaxial) or the tensile strength (Brazilian)
  double peak_strain = 0.0;
  double peak_force = 0.0;      // N, mean platen force at the peak
  double youngs_modulus = 0.0;  // Pa (uniaxial), see fit_elastic
  double poisson_ratio = 0.0;   // uniaxial
  std::size_t fit_points = 0;   // samples in the modulus window
  double tensile_strength = 0.0;  // Pa (Brazilian)
  std::string stop_reason;      // "post_peak" (stress below stop_fraction of the peak) or "max_strain"
  double initial_length = 0.0;  // m, platen separation at the start (height or diameter)
  double diameter = 0.0, thickness = 0.0, area = 0.0;  // m, m, m^2: the nominal section
  double platen_speed = 0.0;    // m/s, each platen
  double local_damping = 0.0;
  std::size_t particles = 0, bonds_initial = 0, bonds_broken = 0, bonds_broken_tensile = 0, bonds_broken_shear = 0;
  FlatJointDamage flat_joint;  // element-level damage (flat joints; zero counts otherwise)
  double coordination = 0.0;
  // Where the specimen failed: of the bonds broken up to the peak, the fraction whose midpoint
  // (at the start) lay in the outer 15 % of the platen separation at either end. A Brazilian
  // disc that splits from its centre (the ISRM condition for a valid test) breaks few bonds
  // there before the peak; one crushed under the platens breaks most (a uniform spread puts 19 %
  // of a disc's bonds there, 30 % of a cylinder's).
  std::size_t peak_cracks = 0;
  std::size_t grip_particles = 0;  // tension: the particles the two grips hold
  double peak_cracks_near_platens = 0.0;
  std::uint64_t steps = 0;
  double time_step = 0.0, critical_time_step = 0.0, simulated_time = 0.0, loop_seconds = 0.0;
  PhaseTimers timers;
};

// A laboratory test is quasi-static only when the platens creep: a step may strain the
// specimen by at most this (the shipped tests strain it by 1e-7 to 1e-6 a step), and the test
// must take at least min_lab_steps to max_strain. Beyond them a strain rate was typed in the
// wrong unit, and the curve has no points to fit.
inline constexpr double max_lab_strain_per_step = 1e-4;
inline constexpr std::uint64_t min_lab_steps = 10;

// Hooks of a run: log lines, output sinks (frames), progress (fraction of max_strain).
struct LabRunHooks {
  std::ostream* log = nullptr;
  std::vector<FrameSink*> sinks;
  std::function<void(double, const Simulation&)> progress;
  double frame_interval = 0.0;  // s between sink frames; 0: only the first and the last
  // Checkpoints ([output] checkpoint_interval, final_checkpoint) into checkpoint_dir/checkpoints
  // when it is set; control.restart continues one (the particles passed are then not used), and
  // control.stop ends the test at a checkpoint (RunInterrupted). `save_setup` adds what the
  // caller needs back from a continued test (how the specimen was made).
  std::string checkpoint_dir;
  RunControl control;
  std::function<void(StateArchive&)> save_setup;
};

// The packed (or cached) specimen of a lab-test case, in its shape's frame.
Specimen lab_specimen(const CaseConfig& c, bool* from_cache = nullptr, std::ostream* log = nullptr);

// Runs the case's test on `particles` (in the shape's frame, e.g. from lab_specimen): installs
// the bonds with the case's material and seed, sets the platens, runs until the stress falls
// below stop_fraction of the peak after the peak (with a bond broken) or max_strain, and
// analyses the record.
LabResult run_lab_test(const CaseConfig& c, Particles particles, const LabRunHooks& hooks = {});

// Axial stress of two platens carrying f_bottom and f_top (N) over `area` (m^2): their mean
// over the area (the two differ by the inertia of the specimen).
inline double platen_stress(double f_bottom, double f_top, double area) { return 0.5 * (f_bottom + f_top) / area; }

// ISRM Brazilian tensile strength: sigma_t = 2 F / (pi D t).
double brazilian_tensile_strength(double force, double diameter, double thickness);

struct ElasticFit {
  double youngs_modulus = 0.0;  // Pa
  double poisson_ratio = 0.0;
  std::size_t points = 0;
};

// Tangent Young's modulus and Poisson's ratio at mid-peak: the least-squares slopes of stress
// and of lateral strain against axial strain over the samples before the peak whose stress
// lies in [low, high] x the peak stress (defaults 0.3 and 0.7). NaN when fewer than 3 samples.
ElasticFit fit_elastic(const std::vector<LabSample>& curve, std::size_t peak_index, double low, double high);

// The CLI's `agglo run` of a lab test: writes case.resolved.toml, stress_strain.csv, series.h5
// and summary.json into `out_dir`, with checkpoints there as [output] says; `control` continues
// one (agglo resume, --restart) or stops at one (a signal).
LabResult run_lab_case(const CaseConfig& c, const std::string& out_dir, std::ostream& log,
                       const std::vector<FrameSink*>& sinks = {},
                       const std::function<void(double, const Simulation&)>& progress = {},
                       const RunControl& control = {});

// The stress-strain record as CSV (header, one row per sample, round-trip precision).
void write_stress_strain_csv(const std::string& path, const LabResult& r);

}  // namespace agglo
