#pragma once
// A case: what `agglo run CASE.toml` simulates. Parsed from TOML (keys and defaults in
// docs/config.md); every value is kept so the resolved config can be written back.
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "agglo/material.hpp"

namespace agglo {

struct SpecimenConfig {
  std::string shape;               // "particles" (file) for now; packed shapes come with the specimen builder
  std::string file;                // resolved path of the particle CSV
  double equivalent_diameter = 0.01;  // m
  double radius_min = 0.4e-3;      // m
  double radius_max = 0.6e-3;      // m
  std::int64_t seed = 1;
  double overlap_tolerance = 0.01;  // largest accepted CSV overlap, fraction of the smaller radius
  double porosity = 0.38;          // packing target before carving
  std::int64_t min_neighbours = 3; // fewer neighbours within the installation gap: a floater
  double locked_in_overlap = 0.0;  // mean overlap / smaller radius left before bonding; 0 = as packed
  std::string genesis = "isotropic_stress";  // or "relaxed" (before 2026-12-19); Potyondy & Cundall 2004
  double isotropic_stress = 1e5;   // Pa, installed by the isotropic_stress genesis
  double min_solid_fraction = 0.5; // a packed specimen below is refused (not dense)
  double min_coordination = 5.0;   // mean bonded coordination below: refused
  std::string cache;               // agglomerate file reused if built alike, else written
  // cylinder and disc (laboratory specimens); resolved: height = 2 diameter and thickness =
  // diameter / 2 when not given
  double diameter = 0.0;           // m, required for cylinder and disc
  double height = 0.0;             // m, cylinder length along z
  double thickness = 0.0;          // m, disc length along y
};

// The laboratory tests of `[test]` (docs/config.md): platens, two walls moving toward each
// other, load a cylinder along its axis (uniaxial) or a disc across a diameter (Brazilian).
enum class TestKind { impact, uniaxial, brazilian, tension };
std::string to_string(TestKind k);

struct TestConfig {
  TestKind kind = TestKind::impact;
  double strain_rate = 20.0;       // 1/s: platen closing speed / initial height (or diameter)
  double stop_fraction = 0.7;      // stop once the stress falls below this fraction of the peak
  double stop_window = -1.0;       // the fall must last this fraction of the peak strain; < 0 = auto (0 uniaxial, 0.5 Brazilian)
  double max_strain = 0.05;        // stop at this strain at the latest
  double local_damping = 0.7;      // PFC local damping of the test (replaces the material's); < 0: the material's
  double strain_interval = 2e-5;   // strain between rows of the stress-strain record
  double fit_low = 0.3, fit_high = 0.7;  // window of the modulus fit, fractions of the peak stress
  std::string platen = "flat";     // Brazilian: "flat" platens or ISRM "curved" jaws
  double jaw_radius_ratio = 1.5;   // curved jaws: jaw radius / disc radius (ISRM 1978: 1.5)
  double grip_fraction = 0.1;      // tension: the grips hold the particles in this fraction of the height at each end
};

struct ImpactConfig {
  std::string mode = "face";   // face | edge | vertex
  double velocity = 10.0;      // m/s toward the wall
  double angle = 0.0;          // degrees between velocity and wall normal
  double gap = 1e-5;           // m, nearest particle surface to wall
  bool wall = true;
  double duration = 1e-3;      // s
  std::array<double, 3> rotation_axis = {0.0, 0.0, 1.0};  // extra rotation after the mode's
  double rotation_angle = 0.0;                             // degrees
  bool random_orientation = false;  // a uniform random rotation from the seed instead of the mode
  // Settle the bonded agglomerate before the launch: cycled with local damping 0.7 (no wall)
  // until the mean unbalanced force is below settle_ratio x the mean bond load.
  bool settle = true;
  double settle_ratio = 1e-4;
  std::int64_t settle_steps = 50000;  // at most; a specimen not settled by then is a warning
  // Repeated impacts: the largest fragment of each impact, settled and re-oriented, strikes the
  // wall again at the same velocity, `impacts` times in all (damage accumulates in its bonds).
  std::int64_t impacts = 1;
  std::string relaunch_orientation = "random";  // random | kept (as the fragment came to rest)
};

struct TimeConfig {
  double step = 0.0;           // s; 0 means "auto"
  double safety = 0.2;
  double runaway_speed = 0.0;  // m/s above which the run stops as blown up; 0 means "auto"
};

struct OutputConfig {
  std::string dir = "outputs/default";
  double frame_interval = 1e-4;  // s between saved frames
  double series_interval = 0.0;  // s between series samples; 0 = every step
  bool render = false;              // images/frame_NNNNNN.png while running
  double image_interval = 0.0;      // s between images; 0 = one per saved frame
  std::string colouring = "fragment";  // fragment | speed | broken_bonds | cutaway
  std::string camera = "oblique";   // oblique | side
  std::string background = "dark";  // dark | light (white, for print)
  bool scale_bar = false;           // a scale bar on the images
  std::int64_t image_width = 1280, image_height = 720;  // pixels
  bool movie = false;               // images/movie.mp4 with ffmpeg, when installed
  // Restart: the complete state into checkpoints/ every checkpoint_interval seconds of wall time
  // while stepping (0: none on the way), the last checkpoint_keep of them kept, and the final
  // state when the run ends (final_checkpoint). They do not change the run: left out of the
  // config hash, and written to case.resolved.toml only when not the defaults.
  double checkpoint_interval = 300.0;  // s of wall-clock time
  std::int64_t checkpoint_keep = 3;
  bool final_checkpoint = true;
};

// What a run may cost before it is refused as a mistake (a frame interval of 5e-324 s, radii of
// 5e-324 m): estimated before packing; raise a limit by setting it.
struct LimitsConfig {
  double particles = 2e6;  // primary spheres of a packed specimen (estimated from its volume)
  double steps = 1e8;      // time steps of the run (at most 2^53, where a step count stops being exact)
  double frames = 1e4;     // saved frames (and images)
};

struct CaseConfig {
  std::string source;          // the config file
  std::string material_file;   // resolved [material] file, or empty
  Material material;
  SpecimenConfig specimen;
  ImpactConfig impact;
  TestConfig test;
  TimeConfig time;
  OutputConfig output;
  LimitsConfig limits;
};

// Every key a case file may hold (dotted, sorted), as the reader itself knows them: what
// `agglo keys` prints and tests/check_config_docs.py holds docs/config.md to.
std::vector<std::string> accepted_case_keys();

// Reads a case file. `overrides` are key=value pairs (dotted keys, TOML values) applied on top.
// Throws InputError naming file, line and key for an unknown key, a wrong type or a value out
// of range.
CaseConfig read_case_config(const std::string& path,
                            const std::vector<std::pair<std::string, std::string>>& overrides = {});

// A campaign: a sweep of a base case over shapes x impact modes x velocities x seeds
// (format in docs/config.md).
struct CampaignConfig {
  std::string source;
  std::string base;                  // resolved path of the base case
  std::string out;                   // campaign folder
  std::vector<std::string> shapes, modes;
  std::vector<double> velocities;
  std::vector<double> angles;             // degrees, oblique impacts; empty = the base case's impact.angle
  std::vector<double> resolutions = {1};  // particle-size factors: radii (and installation gap) / factor
  std::vector<double> sizes;              // lumps' equivalent diameters (m); empty = the base case's
  bool spin = false;                      // each replicate turned about the wall normal by a random angle
  std::vector<std::int64_t> seeds = {1};
  std::int64_t parallel = 0;         // cases at once; 0 = one per core
  std::vector<std::pair<std::string, std::string>> set;  // overrides for every case
};

CampaignConfig read_campaign_config(const std::string& path);

// The second calibration step's target: an impact quantity measured at a stated condition
// ([[calibration.targets.impact]]; the quantities in impact_calibration.hpp).
struct ImpactTargetConfig {
  std::string quantity;             // damage_ratio, mass_fraction_broken, breakage_probability, t10,
                                    // restitution or max_wall_force
  double value = 0.0;               // measured, in the quantity's unit (N for the force, 1 otherwise)
  double uncertainty = 0.0;         // the measurement's standard error, same unit (0: exact)
  double tolerance = 0.0;           // good enough, same unit, besides the uncertainties (0: none)
  std::string shape, mode;          // empty: the impact case's
  double velocity = 0.0;            // m/s; 0: the impact case's
  double equivalent_diameter = 0.0; // m; 0: the impact case's
  std::string where;                // file:line:column of the target, for messages
};

// A calibration: fits the micro-parameters to measured macro-properties by repeated uniaxial
// tests (format in docs/config.md, scheme in calibration.hpp), then, with impact targets, the
// ones impact sees and compression does not (impact_calibration.hpp).
struct CalibrationConfig {
  std::string source;
  std::string uniaxial;              // resolved path of the uniaxial case (its material is the start)
  std::string brazilian;             // resolved path of a Brazilian case, or empty
  std::string tension;               // resolved path of a direct tension case, or empty
  std::string out;                   // calibration folder
  std::vector<std::int64_t> seeds = {1, 2, 3};
  std::int64_t iterations = 8;       // most uniaxial evaluations after the first
  std::int64_t parallel = 0;         // tests at once; 0 = one per core
  double youngs_modulus = 0.0, poisson_ratio = 0.0, ucs = 0.0;  // targets (Pa, -, Pa), required
  double tensile_strength = 0.0;     // Pa, reported against, not fitted; 0 = none
  double direct_tensile_strength = 0.0;  // Pa, fitted by the bond friction angle (needs `tension`); 0 = none
  double tolerance_youngs_modulus = 0.02, tolerance_poisson_ratio = 0.01, tolerance_ucs = 0.02;
  double tolerance_direct_tensile_strength = 0.03;
  // [calibration.uncertainty] ucs: the standard error of the measured UCS (Pa; 0 = exact). With the
  // lab fit's own seed scatter it makes the strength level's uncertainty, which the impact step
  // carries into its targets (a weaker lump breaks more).
  double uncertainty_ucs = 0.0;
  double start_modulus = 0.0, start_stiffness_ratio = 0.0, start_strength = 0.0;  // 0 = the case's
  double stiffness_ratio_min = 1.0, stiffness_ratio_max = 10.0;
  double friction_angle_min = 5.0, friction_angle_max = 80.0;  // degrees
  std::vector<double> poisson_sweep = {1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0};  // ceiling table when nu is out of reach
  // the fitted material rerun on specimens packed with it (P&C's genesis depends on the contact
  // modulus, and the fit's specimens were packed with the start's): reported, not fitted
  bool check_own_packings = true;
  std::vector<std::pair<std::string, std::string>> set;  // overrides for every case
  // [calibration.impact] and [[calibration.targets.impact]]: the second step
  std::string impact_case;                            // resolved path of an impact case, or empty
  std::vector<std::int64_t> impact_seeds = {1, 2, 3, 4};  // packings of each impact ensemble
  std::vector<std::string> impact_unknowns;           // empty: chosen by the targets' quantities
  std::int64_t impact_iterations = 6;                 // most impact evaluations after the first ones
  std::vector<ImpactTargetConfig> impact_targets;
};

CalibrationConfig read_calibration_config(const std::string& path);

// Every parameter actually used, defaults included, as TOML.
std::string resolved_toml(const CaseConfig& c);

// A hash of resolved_toml(c) (FNV-1a, 64 bits, 16 hex digits): two configs that resolve alike
// have the same hash; summary.json records it, and a campaign reruns a case whose hash moved.
std::string config_hash(const CaseConfig& c);
// The hash a checkpoint must match to be continued with `c`: config_hash with impact.duration and
// [limits] left out, so that a run may be continued to a longer duration (agglo resume --set
// impact.duration=T).
std::string restart_hash(const CaseConfig& c);

// The [material] tables alone, in the format of configs/materials/*.toml.
std::string material_toml(const Material& m);

}  // namespace agglo
