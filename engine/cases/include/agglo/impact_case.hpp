#pragma once
// The impact scenario: a specimen moving toward the wall z = 0 (normal +z), run for a set
// duration, streaming the time series and writing the summary. Output sinks that live outside
// the cases room (VTK frames, fragments, images) plug in through FrameSink (frame_sink.hpp).
#include <csignal>
#include <functional>
#include <iosfwd>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "agglo/case_config.hpp"
#include "agglo/checkpoint_h5.hpp"
#include "agglo/frame_sink.hpp"
#include "agglo/simulation.hpp"
#include "agglo/specimen.hpp"

namespace agglo {

// How the bonded agglomerate was settled before the launch ([impact] settle).
struct SettleReport {
  bool requested = false;
  bool settled = false;              // the ratio was reached within settle_steps
  std::uint64_t steps = 0;
  double force_ratio = 0.0;          // mean unbalanced force / mean bond load at the end
  double kinetic_energy = 0.0;       // J, at the end (the velocities are then set to zero)
  std::size_t bonds_broken = 0;      // while settling (locked-in loads above the strength)
};

// Cycles the bonded agglomerate with PFC local damping 0.7, no wall and no gravity, until the
// mean unbalanced force is below `ratio` x the mean load of the intact bonds (PFC's "solve
// ratio"), or `max_steps`; leaves it at rest with the bonds' loads of the settled state.
SettleReport settle_agglomerate(Particles& particles, Bonds& bonds, const Material& material,
                                const SimulationOptions& options, double ratio, std::uint64_t max_steps);

// The specimen object of summary.json: how the packed specimen was made and how dense it is.
class JsonObject;
JsonObject specimen_json(const SpecimenReport& report, bool from_cache);
// What a run cost, as every summary.json (impact and laboratory) records it: the steps and their
// time, the threads, the wall-clock and loop seconds, the particle-steps per second, the phases'
// seconds and the peak resident memory. One place, so the two kinds of summary cannot drift apart.
struct RunCost {
  std::uint64_t steps = 0;
  double time_step = 0.0, critical_time_step = 0.0, simulated_time = 0.0;
  int threads = 1;
  double wall_clock_seconds = 0.0, loop_seconds = 0.0;
  std::size_t particles = 0;
  const PhaseTimers& timers;
};
// Appends the run-cost keys to `summary`, in the order the summaries have always written them.
void set_run_cost(JsonObject& summary, const RunCost& cost);
// summary.json's flat_joint_elements: elements bonded at the start, broken in tension and in
// shear, and their damage ratio (broken / initially bonded).
JsonObject flat_joint_json(const FlatJointDamage& damage);

struct ImpactSetup {
  Particles particles;
  Bonds bonds;
  std::vector<Wall> walls;
  SimulationOptions options;
  bool packed = false;        // built from a shape (not a particle file)
  SpecimenReport specimen;    // how it was built (packed shapes)
  bool from_cache = false;    // reloaded from [specimen] cache
  double sphericity = 1.0;
  SettleReport settle;        // with [impact] settle
  bool relaunch = false;      // the largest fragment of an earlier impact (prepare_relaunch)
  std::uint64_t bonds_intact_at_launch = 0;  // a relaunch's: its bonds that survived the impacts before
};

// The packed shape of a case: one of the six at its equivalent diameter, a cylinder (axis z) or
// a disc (axis y). Not for shape = "particles".
Shape case_shape(const CaseConfig& c);

// The specimen of a case in its shape's frame: a particle file taken as it is, or a packed
// shape (reloaded from [specimen] cache when that file was built with the same parameters,
// otherwise built and, with a cache path, saved there).
// With `log`, the packing says how it goes there ("agglo: packing: ...").
Specimen case_specimen(const CaseConfig& c, bool* from_cache = nullptr, std::ostream* log = nullptr);

// The log line of how a case's specimen was made: reloaded from `cache`, or packed and carved.
void log_specimen(std::ostream& log, const SpecimenReport& report, bool from_cache, const std::string& cache);

// Builds the specimen, orients it for the impact mode, places it at the gap above the wall and
// gives it the impact velocity.
ImpactSetup prepare_impact(const CaseConfig& c, std::ostream* log = nullptr);

// The relaunch of a repeated impact ([impact] impacts): the particles `members` (ascending) of a
// final state, the largest fragment, at rest and with the bonds among them as they ended (broken
// ones stay broken: the damage accumulates); settled as [impact] settle does (always: the
// fragment rings with the loads the impact left), turned by a uniformly random rotation drawn
// from `orientation_seed` (relaunch_orientation = "random") or left as it came to rest ("kept"),
// and launched as prepare_impact launches a specimen.
ImpactSetup prepare_relaunch(const CaseConfig& c, const Particles& particles, const Bonds& bonds,
                             const std::vector<Index>& members, std::uint64_t orientation_seed);

// What a case will cost, estimated from its config alone (no packing, no stepping).
struct CostEstimate {
  double particles = 0.0;  // of a packed specimen; 0 for a particle file (its rows decide)
  double time_step = 0.0;  // s: the explicit step, or the auto step estimated from radius_min
  double steps = 0.0;
  double frames = 0.0;
  double duration = 0.0;   // s of simulated time (a lab test's: max_strain / strain_rate)
  bool auto_step = false;  // time_step is an estimate (about 3x the packed specimen's)
};

// Refuses (InputError naming the key and the limit) a case whose estimated cost is beyond its
// [limits]: the particles of the specimen from its volume and radii, the saved frames and images
// from the duration and intervals, and the steps (with an auto step, estimated from the
// smallest sphere). Runs before packing, in milliseconds; returns the estimate.
CostEstimate check_run_cost(const CaseConfig& c);

// The steps that cover `duration` (s) at `dt`: an InputError naming `duration_key` when dt is
// not a positive finite step, the count is zero, or it is beyond limits.steps.
std::uint64_t checked_step_count(double duration, double dt, const std::string& duration_key, const LimitsConfig& limits);

// A run whose energy balance error (summary.json's energy_balance_error, relative to the input
// energy) exceeds this says so in its summary ("warnings") and on stderr: the integrator's own
// error stays below 1e-3 in the tests, so a larger one means a step too large or a law leaking.
inline constexpr double energy_balance_bound = 1e-2;

// Restart: how a run keeps checkpoints and what it continues from. A checkpoint holds the whole
// state (the simulation's, every sink's, the run loop's peaks and counters, how the specimen was
// made) in OUT/checkpoints/checkpoint_SSSSSSSSSSSS.h5 (S the step); the last
// output.checkpoint_keep of them are kept.
struct RunControl {
  const Checkpoint* restart = nullptr;  // continue from this checkpoint
  std::string restart_dir;              // the folder of the run that wrote it (may be the run's own)
  // set by a signal handler: the run writes a checkpoint at the next step and throws RunInterrupted
  const volatile std::sig_atomic_t* stop = nullptr;
  bool checkpoints = true;              // write them (periodic and final, as [output] says)
  // the folder `agglo resume` continues (a repeated impact's run lives in a subfolder of it);
  // empty: the run's own folder
  std::string resume_dir;
};

// A run stopped by a signal once its checkpoint was written.
class RunInterrupted : public std::runtime_error {
 public:
  RunInterrupted(const std::string& what, std::string checkpoint_path)
      : std::runtime_error(what), checkpoint(std::move(checkpoint_path)) {}
  std::string checkpoint;
};

// The newest checkpoint in DIR/checkpoints ("" when there is none).
std::string latest_checkpoint(const std::string& dir);

// Writes `archive` as DIR/checkpoints/checkpoint_<step>.h5 (atomically: a temporary, then a
// rename) with the build's and the config's attributes (config_hash, restart_hash, step, time,
// final), keeps the newest output.checkpoint_keep and removes a killed run's temporaries. Returns
// the path written. Impact runs and laboratory tests write theirs through it.
std::string write_run_checkpoint(const std::string& dir, const StateArchive& archive, const CaseConfig& c,
                                 std::uint64_t step, double time, bool final_state);

// How a packed specimen was made, into a checkpoint and back (the summary of a continued run).
void save_specimen_report(StateArchive& archive, const SpecimenReport& report, bool from_cache);
SpecimenReport specimen_report_of(const StateArchive& archive, bool* from_cache);

// Whether a checkpoint's attributes name this build (version, commit, build type): a continued
// run is bit-identical only on the build that began it.
bool written_by_this_build(const std::map<std::string, std::string>& attributes);

// Refuses (InputError naming the file and what differs) a checkpoint written by another build or
// for a config that cannot continue it (restart_hash), or one beyond the config's duration.
void check_checkpoint(const Checkpoint& checkpoint, const std::string& path, const CaseConfig& c);

struct RunSummary {
  std::size_t particles = 0, bonds_initial = 0, bonds_broken = 0, bonds_broken_tensile = 0, bonds_broken_shear = 0;
  double damage_ratio = 0.0, max_wall_force = 0.0, time_of_max_wall_force = 0.0, time_step = 0.0,
         critical_time_step = 0.0;
  double max_wall_force_tangential = 0.0;  // N, the peak in-plane force on the wall (oblique impacts)
  double sphericity = 1.0;  // of the packed shape; 1 for a particle file (unknown)
  double simulated_time = 0.0, loop_seconds = 0.0;
  std::uint64_t steps = 0;
  PhaseTimers timers;
  bool packed = false;
  SpecimenReport specimen;
  double coordination = 0.0;  // mean bonded coordination at the start
  bool from_cache = false;    // the specimen was reloaded from [specimen] cache
  SettleReport settle;
  FlatJointDamage flat_joint;  // element-level damage (flat joints; zero counts otherwise)
  // max over the series samples of |energy_error| / the largest input_energy (series.h5)
  double energy_balance_error = 0.0;
  std::vector<std::string> warnings;  // what the summary and stderr must tell (energy balance)
};

// Runs the case into `out_dir` (series.h5 and case.resolved.toml; the caller writes
// summary.json with the whole-run wall clock). Messages go to `log`; `progress` is called now
// and then with the fraction done.
// With control.restart, the run continues from that checkpoint (no packing): series.h5 and the
// sinks' files then hold the whole run from t = 0, those of the checkpointed run included.
RunSummary run_impact_case(const CaseConfig& c, const std::string& out_dir, std::ostream& log,
                           const std::vector<FrameSink*>& sinks = {},
                           const std::function<void(double, const Simulation&)>& progress = {},
                           const std::vector<SeriesColumn>& extra_series = {}, const RunControl& control = {});

// Runs an impact already prepared (prepare_impact, prepare_relaunch) into `out_dir` (series.h5
// and the sinks' outputs), as run_impact_case does after preparing it.
RunSummary run_prepared_impact(const CaseConfig& c, ImpactSetup setup, const std::string& out_dir, std::ostream& log,
                               const std::vector<FrameSink*>& sinks = {},
                               const std::function<void(double, const Simulation&)>& progress = {},
                               const std::vector<SeriesColumn>& extra_series = {}, const RunControl& control = {});

}  // namespace agglo
