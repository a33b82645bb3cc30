// The commands of the agglo CLI (run, resume, check, shapes, pack, fragments, render): the only
// place that wires the engine to its sinks. A library of its own, so that the CLI and the Python
// module (python/src/core.cpp) run a case the same way.
#include "commands.hpp"

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>

#include "agglo/csv_units.hpp"
#include "agglo/agglomerate_file.hpp"
#include "agglo/case_config.hpp"
#include "agglo/frame_files.hpp"
#include "agglo/impact_case.hpp"
#include "agglo/json.hpp"
#include "agglo/lab_test.hpp"
#include "agglo/shapes.hpp"
#include "agglo/specimen.hpp"
#include "agglo/fragment_analysis.hpp"
#include "agglo/fragment_sink.hpp"
#include "agglo/size_distribution.hpp"
#include "agglo/vtk_frames.hpp"
#include "agglo/case_images.hpp"
#include "agglo/output_error.hpp"
#include "agglo/provenance.hpp"
#include "agglo/series_h5.hpp"
#include "null_stream.hpp"
#include "figures.hpp"
#include "movie.hpp"
#include "output_folder.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace agglo::commands {

std::vector<std::pair<std::string, std::string>> parse_sets(const std::vector<std::string>& sets) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw agglo::InputError("--set " + s + ": expected key=value");
    out.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  return out;
}

namespace {

// SIGTERM and SIGINT (a cluster's wall-time limit, Ctrl-C) during an impact: the run writes a
// checkpoint at its next step and exits (impact_case.hpp, RunControl). A second signal is not
// caught: the default action ends the process at once.
volatile std::sig_atomic_t stop_signal = 0;
extern "C" void on_stop_signal(int signal_number) {
  stop_signal = signal_number;
  std::signal(signal_number, SIG_DFL);
}
// on_stop_signal for SIGTERM and SIGINT while it lives, the handlers before it afterwards
struct StopSignalHandlers {
  using Handler = void (*)(int);
  Handler previous_term, previous_int;
  StopSignalHandlers() : previous_term(std::signal(SIGTERM, on_stop_signal)), previous_int(std::signal(SIGINT, on_stop_signal)) {}
  ~StopSignalHandlers() {
    std::signal(SIGTERM, previous_term == SIG_ERR ? SIG_DFL : previous_term);
    std::signal(SIGINT, previous_int == SIG_ERR ? SIG_DFL : previous_int);
  }
  StopSignalHandlers(const StopSignalHandlers&) = delete;
  StopSignalHandlers& operator=(const StopSignalHandlers&) = delete;
};

int verbosity = 0;

// The run's info lines, or a stream that drops them under -q.
std::ostream& info_stream() {
  static agglo::NullBuffer null_buffer;
  static std::ostream null(&null_buffer);
  return verbosity < 0 ? null : std::cerr;
}

int threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

agglo::render::CaseImageOptions image_options(const agglo::CaseConfig& c) {
  agglo::render::CaseImageOptions o;
  o.image.width = static_cast<int>(c.output.image_width);
  o.image.height = static_cast<int>(c.output.image_height);
  o.image.colouring = agglo::render::parse_colouring(c.output.colouring);
  o.image.camera = agglo::render::parse_camera(c.output.camera);
  o.image.light_background = c.output.background == "light";
  o.image.scale_bar = c.output.scale_bar;
  o.image_interval = c.output.image_interval;
  o.title = agglo::render::case_title(c.specimen.shape, c.impact.mode, c.impact.velocity);
  return o;
}

void make_case_movie(const std::filesystem::path& images) {
  std::string why;
  if (agglo::make_movie(images.string(), (images / "movie.mp4").string(), 10.0, &why))
    std::cerr << "agglo: wrote " << (images / "movie.mp4").string() << "\n";
  else
    std::cerr << "agglo: no movie: " << why << "\n";
}

}  // namespace

void set_verbosity(int level) { verbosity = level; }

int render_command(const std::string& dir, const std::vector<std::string>& sets, const std::string& images_dir,
                   bool movie) {
  // the case's own image settings, with --set output.KEY=VALUE on top
  const std::string resolved = (std::filesystem::path(dir) / "case.resolved.toml").string();
  agglo::render::CaseImageOptions o;
  if (std::filesystem::exists(resolved)) {
    o = image_options(agglo::read_case_config(resolved, parse_sets(sets)));
  } else if (!sets.empty()) {
    throw agglo::InputError(dir + ": no case.resolved.toml to apply --set to");
  }
  const auto r = agglo::render::render_case_frames(dir, o, images_dir, std::cerr);
  std::printf("%zu images, %.3g s rendering, %.3g frames/s\n", r.images, r.seconds,
              r.seconds > 0 ? static_cast<double>(r.images) / r.seconds : 0.0);
  if (movie) make_case_movie(images_dir.empty() ? std::filesystem::path(dir) / "images" : std::filesystem::path(images_dir));
  return 0;
}

namespace {

// One impact into `dir`: the fragment detector, the VTK frames and (with output.render) the
// images as sinks; fragments.csv, its history, the size distribution and the case figures written
// there. `prepared` is a relaunched fragment (null: the case's own specimen). Keeps the final
// state, for a repeated impact.
struct ImpactRun {
  agglo::RunSummary summary;
  agglo::FragmentReport fragments;
  agglo::SizeDistribution sizes;
  double original_diameter = 0.0;
  std::size_t images = 0;
  double render_seconds = 0.0, render_wait_seconds = 0.0;
  agglo::Particles final_particles;
  agglo::Bonds final_bonds;
  std::vector<std::int64_t> final_labels;
  agglo::SettleReport settle;
};

struct FinalState final : agglo::FrameSink {
  ImpactRun* run;
  explicit FinalState(ImpactRun* r) : run(r) {}
  void on_frame(const agglo::Simulation&, std::size_t) override {}
  void finish(const agglo::Simulation& sim) override {
    run->final_particles = sim.particles();
    run->final_bonds = sim.bonds();
  }
};

template <class Progress>
ImpactRun run_one_impact(const agglo::CaseConfig& c, agglo::ImpactSetup* prepared, const std::string& dir,
                         double original, std::ostream& log, Progress& progress, const agglo::RunControl& control = {}) {
  ImpactRun run;
  agglo::VtkFrameWriter frames(dir);
  agglo::FragmentSink fragments(original);
  frames.add_point_field("fragment_id", [&]() -> const std::vector<std::int64_t>& { return fragments.labels(); });
  // the fragment count changes only when bonds break: recount then, reuse otherwise
  std::size_t counted_at = static_cast<std::size_t>(-1), fragment_count = 0;
  agglo::SeriesColumn fragment_column{"fragment_count", "1", "fragments of two or more particles over intact bonds",
                                      [&](const agglo::Simulation& sim) {
                                        if (sim.bonds_broken() != counted_at) {
                                          fragment_count = agglo::count_fragments(sim.particles().size(), sim.bonds());
                                          counted_at = sim.bonds_broken();
                                        }
                                        return static_cast<double>(fragment_count);
                                      }};
  // the final state (a copy of every particle and bond) only where a relaunch will start from it
  FinalState final_state(&run);
  std::vector<agglo::FrameSink*> sinks = {&fragments, &frames};
  if (c.impact.impacts > 1) sinks.push_back(&final_state);
  std::unique_ptr<agglo::render::RenderSink> images;
  if (c.output.render) {
    // after the fragment sink, which labels the frame first
    images = std::make_unique<agglo::render::RenderSink>(
        dir, image_options(c), c.impact.velocity,
        [&]() -> const std::vector<std::int64_t>& { return fragments.labels(); });
    sinks.push_back(images.get());
  }
  // a relaunch (prepared) runs on the fragment it was given, or continues its checkpoint
  run.summary = prepared ? agglo::run_prepared_impact(c, std::move(*prepared), dir, log, sinks, progress,
                                                      {fragment_column}, control)
                         : agglo::run_impact_case(c, dir, log, sinks, progress, {fragment_column}, control);
  run.settle = run.summary.settle;
  run.fragments = fragments.report();
  run.final_labels = fragments.labels();
  run.original_diameter = fragments.original_diameter();
  agglo::write_fragments_csv((std::filesystem::path(dir) / "fragments.csv").string(), run.fragments);
  agglo::write_fragment_history_csv((std::filesystem::path(dir) / "fragments_history.csv").string(),
                                    fragments.history().rows());
  agglo::write_fragment_history_h5((std::filesystem::path(dir) / "series.h5").string(), fragments.history().rows());
  run.sizes = agglo::size_distribution(run.fragments, fragments.original_diameter(), fragments.resolution());
  agglo::write_size_distribution_csv((std::filesystem::path(dir) / "size_distribution.csv").string(), run.sizes);
  agglo::write_case_figures(dir, run.fragments, c.output.render);
  if (images) {
    run.images = images->images();
    run.render_seconds = images->seconds();
    run.render_wait_seconds = images->wait_seconds();
    if (c.output.movie) make_case_movie(std::filesystem::path(dir) / "images");
  }
  return run;
}

// [impact] impacts = k: after the first impact (in `out`), the largest fragment is relaunched k - 1
// times at the same velocity, each impact in out/impacts/impact_N/; impacts.csv and the returned
// rows (summary.json's `impacts`) say after each impact what broke. The damage accumulates: the
// bonds broken in one impact stay broken in the fragment that strikes next. A sequence ends early
// when no fragment of two or more particles is left to relaunch.
//
// Continued (agglo resume, --restart): each impact's folder has its own checkpoints. An impact whose
// folder in `restart_root` has one continues from it (a finished impact's final checkpoint replays
// its end at no cost and gives back its final state); the first impact without one is run from the
// relaunch, as are all after an impact that ran on to a longer duration (their start has changed).
struct ImpactTotals {
  double cumulative_damage_ratio = 0.0, largest_fragment_of_original = 0.0;
};

template <class Progress>
std::vector<agglo::JsonObject> repeat_impacts(const agglo::CaseConfig& c, ImpactRun& first, const std::string& out,
                                              std::ostream& log, Progress& progress, ImpactTotals& totals,
                                              const agglo::RunControl& control, bool first_replayed) {
  namespace fs = std::filesystem;
  // the later impacts' checkpoints hold while every impact before them ends where it ended before
  bool continue_chain = control.restart != nullptr && first_replayed;
  const double original_mass = first.fragments.total_mass;
  const double original_bonds = static_cast<double>(first.summary.bonds_initial);
  std::vector<agglo::JsonObject> rows;
  std::ostringstream header, body;
  std::size_t cumulative_broken = 0;
  ImpactRun previous_storage;
  ImpactRun* run = &first;
  std::size_t launched_particles = first.summary.particles;
  std::size_t intact_at_launch = first.summary.bonds_initial;
  double launched_mass = original_mass;
  for (std::int64_t impact = 1;; ++impact) {
    const agglo::RunSummary& r = run->summary;
    const agglo::FragmentReport& fr = run->fragments;
    // this impact's own breaks: the relaunched fragment brings its earlier broken bonds along
    std::size_t intact_after = 0;
    for (auto st : run->final_bonds.status) intact_after += st == agglo::BondStatus::intact;
    const std::size_t broken_now = intact_at_launch > intact_after ? intact_at_launch - intact_after : 0;
    cumulative_broken += broken_now;
    const double largest_fraction = fr.largest_fragment_mass_fraction;  // of the launched mass
    const double of_original = original_mass > 0.0 ? largest_fraction * launched_mass / original_mass : 0.0;
    // one list of the row's values for summary.json and impacts.csv alike (counts are exact as doubles)
    const double damage_ratio = intact_at_launch ? static_cast<double>(broken_now) / static_cast<double>(intact_at_launch) : 0.0;
    const double cumulative_ratio = original_bonds > 0.0 ? static_cast<double>(cumulative_broken) / original_bonds : 0.0;
    const std::pair<const char*, double> fields[] = {
        {"impact", static_cast<double>(impact)},
        {"particles", static_cast<double>(launched_particles)},
        {"launched_mass_fraction", original_mass > 0.0 ? launched_mass / original_mass : 0.0},
        {"bonds_intact_at_launch", static_cast<double>(intact_at_launch)},
        {"bonds_broken", static_cast<double>(broken_now)},
        {"damage_ratio", damage_ratio},
        {"cumulative_bonds_broken", static_cast<double>(cumulative_broken)},
        {"cumulative_damage_ratio", cumulative_ratio},
        {"max_wall_force", r.max_wall_force},
        {"max_wall_force_tangential", r.max_wall_force_tangential},
        {"fragment_count", static_cast<double>(fr.fragment_count)},
        {"debris_count", static_cast<double>(fr.debris_count)},
        {"largest_fragment_mass_fraction", largest_fraction},
        {"breakage", 1.0 - largest_fraction},
        {"largest_fragment_of_original", of_original},
        {"t10", fr.t10},
        {"settle_steps", static_cast<double>(run->settle.steps)},
        {"settle_bonds_broken", static_cast<double>(run->settle.bonds_broken)},
    };
    agglo::JsonObject row;
    for (std::size_t k = 0; k < std::size(fields); ++k) {
      row.set(fields[k].first, fields[k].second);
      if (impact == 1) header << (k ? "," : "") << fields[k].first;
      body << (k ? "," : "") << agglo::format_double(fields[k].second);
    }
    body << "\n";
    rows.push_back(row);
    totals.cumulative_damage_ratio = cumulative_ratio;
    totals.largest_fragment_of_original = of_original;
    if (impact >= c.impact.impacts) break;
    // the largest fragment (fragments are by mass, largest first; debris has one particle)
    if (fr.fragments.empty() || fr.fragments.front().particles < 2) {
      log << "agglo: impact " << impact << " left no fragment of two or more particles: the sequence ends after "
          << impact << " of " << c.impact.impacts << " impacts\n";
      break;
    }
    const std::int64_t id = fr.fragments.front().id;
    std::vector<agglo::Index> members;
    for (std::size_t i = 0; i < run->final_labels.size(); ++i)
      if (run->final_labels[i] == id) members.push_back(static_cast<agglo::Index>(i));
    const std::string name = "impact_" + std::to_string(impact + 1);
    const fs::path dir = fs::path(out) / "impacts" / name;
    agglo::RunControl next_control = control;
    next_control.restart = nullptr;
    agglo::Checkpoint checkpoint;
    if (continue_chain) {
      const fs::path from = fs::path(control.restart_dir) / "impacts" / name;
      const std::string path = agglo::latest_checkpoint(from.string());
      if (!path.empty()) {
        checkpoint = agglo::read_checkpoint(path);
        agglo::check_checkpoint(checkpoint, path, c);
        next_control.restart = &checkpoint;
        next_control.restart_dir = from.string();
      }
    }
    agglo::ImpactSetup next;
    if (next_control.restart) {
      // the launched body as its checkpoint holds it
      const agglo::StateArchive& a = checkpoint.archive;
      std::vector<double> mass;
      a.get("simulation/particles/mass", mass);
      launched_particles = mass.size();
      launched_mass = 0.0;
      for (double m : mass) launched_mass += m;
      intact_at_launch = static_cast<std::size_t>(a.scalar<std::uint64_t>("setup/bonds_intact_at_launch"));
      log << "agglo: impact " << impact + 1 << " of " << c.impact.impacts << ": continued from "
          << next_control.restart_dir << " (" << launched_particles << " particles)\n";
    } else {
      // a different orientation per impact and per replicate
      const std::uint64_t orientation_seed =
          static_cast<std::uint64_t>(c.specimen.seed) * 1000003ULL + static_cast<std::uint64_t>(impact);
      next = agglo::prepare_relaunch(c, run->final_particles, run->final_bonds, members, orientation_seed);
      launched_particles = next.particles.size();
      launched_mass = 0.0;
      for (double m : next.particles.mass) launched_mass += m;
      intact_at_launch = static_cast<std::size_t>(next.bonds_intact_at_launch);
      log << "agglo: impact " << impact + 1 << " of " << c.impact.impacts << ": the largest fragment, "
          << launched_particles << " particles (" << launched_mass / original_mass << " of the mass), "
          << intact_at_launch << " intact bonds, settled in " << next.settle.steps << " steps\n";
      // what an earlier run left in the folder belongs to another start
      std::error_code ec;
      fs::remove_all(dir, ec);
      continue_chain = false;
    }
    fs::create_directories(dir);
    // t10 of each impact against the size of the fragment launched (the JK drop-weight convention)
    previous_storage = run_one_impact(c, &next, dir.string(), 0.0, log, progress, next_control);
    // a checkpoint continued beyond its own step (a longer duration) changes where the next starts
    if (next_control.restart &&
        previous_storage.summary.steps != checkpoint.archive.scalar<std::uint64_t>("simulation/step"))
      continue_chain = false;
    // the storage of the run before is no longer read: keep only the newest final state
    run = &previous_storage;
  }
  agglo::write_csv_with_units((fs::path(out) / "impacts.csv").string(), header.str() + "\n" + body.str());
  return rows;
}

// A run into its folder (owned by the caller): the case from the start, or continued from
// `restart` (agglo run --restart, agglo resume).
int execute_run(const agglo::CaseConfig& c, const std::string& case_path, std::chrono::steady_clock::time_point start,
                const agglo::Checkpoint* restart = nullptr, const std::string& restart_dir = "") {
  const std::string out = c.output.dir;
  agglo::RunControl control;
  control.restart = restart;
  control.restart_dir = restart_dir;
  control.resume_dir = out;
  // a signal stops the run (an impact, each of repeated impacts, a laboratory test) at a checkpoint;
  // the caller's handlers come back when it ends (the Python module runs cases one after another)
  stop_signal = 0;
  control.stop = &stop_signal;
  const StopSignalHandlers handlers;
  const std::string summary_path = (std::filesystem::path(out) / "summary.json").string();
  const std::string hash = agglo::config_hash(c);
  // a killed run leaves this: never "completed", so a campaign runs the case again
  agglo::write_file_atomically(summary_path, agglo::JsonObject()
                                                 .set("status", "running")
                                                 .set("config_hash", hash)
                                                 .set("provenance", agglo::provenance_json())
                                                 .str() +
                                                 "\n");
  std::ostream& log = info_stream();
  log << "agglo: case " << case_path << " -> " << out << " (" << threads() << " threads)\n";

  const bool tty = isatty(STDERR_FILENO) != 0 && verbosity >= 0;
  // in a batch job (stderr a file), a line every 10 % (1 % with -v) with an ETA
  const double batch_step = verbosity > 0 ? 0.01 : 0.1;
  double next_line = batch_step;
  auto progress = [&, next_line](double fraction, const agglo::Simulation& sim) mutable {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!tty) {
      if (verbosity < 0 || fraction + 1e-12 < next_line) return;
      while (next_line <= fraction + 1e-12) next_line += batch_step;
      std::fprintf(stderr, "agglo: %3.0f %%  t = %.3e s  %.3g steps/s  %zu bonds broken  ETA %.0f s\n", 100.0 * fraction,
                   sim.time(), elapsed > 0 ? static_cast<double>(sim.step_count()) / elapsed : 0.0, sim.bonds_broken(),
                   fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0);
      std::fflush(stderr);
      return;
    }
    std::fprintf(stderr, "\r  %5.1f %%  t = %.3e s  %.3g steps/s  %zu bonds broken  ETA %.0f s   ", 100.0 * fraction,
                 sim.time(), elapsed > 0 ? static_cast<double>(sim.step_count()) / elapsed : 0.0, sim.bonds_broken(),
                 fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0);
    std::fflush(stderr);
  };
  try {
    if (c.test.kind != agglo::TestKind::impact) {  // a laboratory test (uniaxial, Brazilian): lab_test.cpp
      agglo::VtkFrameWriter frames(out);
      const agglo::LabResult lab = agglo::run_lab_case(c, out, log, {&frames}, progress, control);
      agglo::write_lab_figures(out, lab);
      if (tty) std::fputs("\n", stderr);
      return 0;
    }
    // the original size for t10: the equal-volume diameter of the shape, or of the file's particles
    const double original = c.specimen.shape == "particles" ? 0.0 : c.specimen.equivalent_diameter;
    ImpactRun first = run_one_impact(c, nullptr, out, original, log, progress, control);
    const agglo::RunSummary& r = first.summary;
    const agglo::FragmentReport& fr = first.fragments;
    const agglo::SizeDistribution& sizes = first.sizes;
    // [impact] impacts: the largest fragment strikes again (damage accumulation, Tavares 2009)
    ImpactTotals last_impact;
    // the first impact ended where its checkpoint ended: the later impacts' checkpoints still hold
    const bool first_replayed =
        restart != nullptr && r.steps == restart->archive.scalar<std::uint64_t>("simulation/step");
    const std::vector<agglo::JsonObject> impacts =
        c.impact.impacts > 1 ? repeat_impacts(c, first, out, log, progress, last_impact, control, first_replayed)
                             : std::vector<agglo::JsonObject>{};
    if (tty) std::fputs("\n", stderr);
    const double wall_clock = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    agglo::JsonObject s;
    s.set("status", "completed")
        .set("config_hash", hash)
        .set("provenance", agglo::provenance_json())
        .set("particles", static_cast<std::uint64_t>(r.particles))
        .set("bonds_initial", static_cast<std::uint64_t>(r.bonds_initial))
        .set("bonds_broken", static_cast<std::uint64_t>(r.bonds_broken))
        .set("bonds_broken_tensile", static_cast<std::uint64_t>(r.bonds_broken_tensile))
        .set("bonds_broken_shear", static_cast<std::uint64_t>(r.bonds_broken_shear))
        .set("damage_ratio", r.damage_ratio)
        .set("max_wall_force", r.max_wall_force)
        .set("max_wall_force_tangential", r.max_wall_force_tangential);
    agglo::set_run_cost(s, {r.steps, r.time_step, r.critical_time_step, r.simulated_time, threads(), wall_clock,
                            r.loop_seconds, r.particles, r.timers});
    s.set("shape", c.specimen.shape)
        .set("mode", c.specimen.shape == "particles" ? std::string("file") : c.impact.mode)
        .set("velocity", c.impact.velocity)
        .set("angle", c.impact.angle)
        .set("sphericity", r.sphericity)
        .set("time_of_max_wall_force", r.time_of_max_wall_force)
        .set("fragment_count", static_cast<std::uint64_t>(fr.fragment_count))
        .set("debris_count", static_cast<std::uint64_t>(fr.debris_count))
        .set("largest_fragment_mass_fraction", fr.largest_fragment_mass_fraction)
        .set("d10", fr.d10)
        .set("d50", fr.d50)
        .set("d90", fr.d90)
        .set("t10", fr.t10)
        .set("original_diameter", first.original_diameter)
        .set("resolution_limit", sizes.resolution)
        .set("rosin_rammler_x63", sizes.rosin_rammler_x63)
        .set("rosin_rammler_n", sizes.rosin_rammler_n)
        .set("gates_gaudin_schuhmann_k", sizes.gates_gaudin_schuhmann_k)
        .set("gates_gaudin_schuhmann_m", sizes.gates_gaudin_schuhmann_m)
        .set("specific_impact_energy", 0.5 * c.impact.velocity * c.impact.velocity)
        .set("mean_coordination", r.coordination)
        .set("bond_effective_tensile_strength", c.material.bond.effective_tensile_strength())
        .set("images", static_cast<std::uint64_t>(first.images))
        .set("render_seconds", first.render_seconds)
        .set("render_wait_seconds", first.render_wait_seconds)
        .set("energy_balance_error", r.energy_balance_error);
    if (!r.warnings.empty()) {
      std::string w;
      for (const auto& x : r.warnings) {
        if (!w.empty()) w += "; ";
        w += x;
      }
      s.set("warnings", w);
    }
    {
      // the JK t-family; a t_n whose size D0 / n lies below the primary spheres is not resolved: null
      agglo::JsonObject t;
      for (std::size_t k = 0; k < agglo::t_family.size(); ++k) {
        std::string name = "t";
        name += std::to_string(agglo::t_family[k]);
        t.set(name, sizes.t_resolved[k] ? sizes.t[k] : std::numeric_limits<double>::quiet_NaN());
      }
      s.set("t_family", t);
    }
    if (r.flat_joint.initial > 0) s.set("flat_joint_elements", agglo::flat_joint_json(r.flat_joint));
    if (c.impact.impacts > 1) {
      // the sequence's totals, for a campaign's conditions: after its last impact
      s.set("impacts_done", static_cast<std::uint64_t>(impacts.size()))
          .set("cumulative_damage_ratio", last_impact.cumulative_damage_ratio)
          .set("final_largest_fragment_of_original", last_impact.largest_fragment_of_original)
          .set("impacts", impacts);
    }
    if (r.packed) s.set("specimen", agglo::specimen_json(r.specimen, r.from_cache));
    if (r.settle.requested) {
      agglo::JsonObject st;
      st.set("settled", r.settle.settled)
          .set("steps", static_cast<std::uint64_t>(r.settle.steps))
          .set("unbalanced_force_ratio", r.settle.force_ratio)
          .set("kinetic_energy", r.settle.kinetic_energy)
          .set("bonds_broken", static_cast<std::uint64_t>(r.settle.bonds_broken));
      s.set("settle", st);
    }
    s.set("units", agglo::summary_units());  // last: readers that take a key's first occurrence see the value
    agglo::write_file_atomically(summary_path, s.str() + "\n");
    if (verbosity < 0)  // -q: the warnings still reach stderr
      for (const auto& w : r.warnings) std::cerr << "agglo: warning: " << w << "\n";
    log << "agglo: " << r.steps << " steps in " << r.loop_seconds << " s; damage ratio " << r.damage_ratio
              << ", max wall force " << r.max_wall_force << " N; wrote " << out << "\n";
    return 0;
  } catch (const agglo::RunInterrupted& e) {
    if (tty) std::fputs("\n", stderr);
    agglo::JsonObject s;
    s.set("status", "interrupted")
        .set("config_hash", hash)
        .set("checkpoint", e.checkpoint)
        .set("error", e.what())
        .set("provenance", agglo::provenance_json());
    agglo::write_file_atomically(summary_path, s.str() + "\n");
    std::cerr << "agglo: " << e.what() << "\n";
    return 128 + static_cast<int>(stop_signal);
  } catch (const std::exception& e) {
    if (tty) std::fputs("\n", stderr);
    // a failed run still leaves a valid summary that says so; series.h5 is closed cleanly. When
    // the disk is full that write fails too: the first error is the one to report.
    try {
      agglo::JsonObject s;
      s.set("status", "failed").set("config_hash", hash).set("error", e.what()).set("provenance", agglo::provenance_json());
      agglo::write_file_atomically(summary_path, s.str() + "\n");
    } catch (const std::exception& second) {
      std::cerr << "agglo: the failed run's summary could not be written either: " << second.what() << "\n";
    }
    throw;
  }
}

// The newest checkpoint of `dir`, read and checked against `c`.
agglo::Checkpoint checked_checkpoint(const std::string& dir, const agglo::CaseConfig& c, const std::string& option,
                                     std::string* path_out) {
  const std::string path = agglo::latest_checkpoint(dir);
  if (path.empty())
    throw agglo::InputError(option + " " + dir + ": no checkpoint in " + dir +
                            "/checkpoints (a run writes one every output.checkpoint_interval seconds, at a SIGTERM "
                            "or SIGINT, and when it ends)");
  agglo::Checkpoint checkpoint = agglo::read_checkpoint(path);
  agglo::check_checkpoint(checkpoint, path, c);
  *path_out = path;
  return checkpoint;
}

}  // namespace

int run_case(const std::string& case_path, const std::string& out_override, const std::vector<std::string>& sets,
             bool overwrite, const std::string& restart_dir) {
  const auto start = std::chrono::steady_clock::now();
  agglo::CaseConfig c = agglo::read_case_config(case_path, parse_sets(sets));
  if (!out_override.empty()) c.output.dir = out_override;
  const std::string out = c.output.dir;
  agglo::Checkpoint checkpoint;
  if (!restart_dir.empty()) {
    if (!std::filesystem::is_directory(restart_dir))
      throw agglo::InputError("--restart " + restart_dir + ": no such folder");
    if (agglo::same_folder(restart_dir, out))
      throw agglo::InputError("--restart " + restart_dir + " is the output folder itself: continue a run in place with "
                              "agglo resume " + restart_dir);
    std::string path;
    checkpoint = checked_checkpoint(restart_dir, c, "--restart", &path);
    info_stream() << "agglo: restart from " << path << "\n";
  }
  // the config is valid before the folder is touched; from here the run owns the folder
  const agglo::OutputFolder folder(out, agglo::run_outputs(), overwrite, out_override.empty() ? "[output] dir" : "--out");
  return execute_run(c, case_path, start, restart_dir.empty() ? nullptr : &checkpoint, restart_dir);
}

// agglo resume DIR: the run in DIR continued in place from its newest checkpoint, with its own
// config (DIR/case.resolved.toml) and --set on top (impact.duration, to run longer).
int resume_case(const std::string& dir, const std::vector<std::string>& sets) {
  const auto start = std::chrono::steady_clock::now();
  const std::string resolved = (std::filesystem::path(dir) / "case.resolved.toml").string();
  if (!std::filesystem::is_regular_file(resolved))
    throw agglo::InputError("resume " + dir + ": no case.resolved.toml (not the folder of an agglo run)");
  agglo::CaseConfig c = agglo::read_case_config(resolved, parse_sets(sets));
  c.output.dir = dir;
  // owned as a run owns its folder (a second run or resume is refused), its files kept
  const agglo::OutputFolder folder(dir, {}, false, "resume");
  std::string path;
  const agglo::Checkpoint checkpoint = checked_checkpoint(dir, c, "resume", &path);
  info_stream() << "agglo: resume from " << path << "\n";
  return execute_run(c, resolved, start, &checkpoint, dir);
}

// agglo check: the config resolved and checked, and what the run will cost, in milliseconds.
int check_case(const std::string& case_path, const std::vector<std::string>& sets) {
  const agglo::CaseConfig c = agglo::read_case_config(case_path, parse_sets(sets));
  const agglo::CostEstimate e = agglo::check_run_cost(c);
  std::printf("%s: valid (config hash %s)\n", case_path.c_str(), agglo::config_hash(c).c_str());
  std::printf("test %s, shape %s\n", agglo::to_string(c.test.kind).c_str(), c.specimen.shape.c_str());
  if (e.particles > 0) std::printf("particles      about %.0f (packed specimen, from its volume and radii)\n", e.particles);
  else std::printf("particles      the rows of %s\n", c.specimen.file.c_str());
  std::printf("simulated time %.4g s\n", e.duration);
  if (e.time_step > 0)
    std::printf("time step      %.4g s%s\nsteps          about %.0f%s\n", e.time_step,
                e.auto_step ? " (auto: estimated from radius_min; the packed specimen's is about a third of it)" : "",
                e.steps, e.auto_step ? " (about 3 times more with the packed specimen's step)" : "");
  std::printf("frames         %.0f\n", e.frames);
  if (e.particles > 0 && e.steps > 0) {
    // a particle-step costs about 0.2-0.3 us on one core (README, Performance); 3x the steps for auto
    const double work = e.particles * e.steps * (e.auto_step ? 3.0 : 1.0);
    std::printf("run time       about %.2g s on one core (%.3g particle-steps at ~4 M/s), packing aside\n", work / 4e6,
                work);
  }
  return 0;
}

int print_shapes(double diameter) {
  std::printf("%-13s %5s %5s %8s %10s %12s %12s\n", "shape", "faces", "edges", "vertices", "sphericity", "volume_m3",
              "area_m2");
  for (const auto& name : agglo::shape_names()) {
    const agglo::Shape s = agglo::make_shape(name, diameter);
    if (s.sphere)
      std::printf("%-13s %5s %5s %8s %10.3f %12.5g %12.5g\n", name.c_str(), "-", "-", "-", s.sphericity, s.volume,
                  s.area);
    else
      std::printf("%-13s %5zu %5zu %8zu %10.3f %12.5g %12.5g\n", name.c_str(), s.faces.size(), s.edges.size(),
                  s.vertices.size(), s.sphericity, s.volume, s.area);
  }
  std::printf("(equal volume: equivalent diameter %g m)\n", diameter);
  return 0;
}

int pack(const std::string& case_path, const std::string& out, const std::vector<std::string>& sets) {
  const agglo::CaseConfig c = agglo::read_case_config(case_path, parse_sets(sets));
  if (c.specimen.shape == "particles") throw agglo::InputError(case_path + ": [specimen] shape is a particle file: nothing to pack");
  const auto start = std::chrono::steady_clock::now();
  bool from_cache = false;
  const agglo::Specimen sp = agglo::case_specimen(c, &from_cache, &info_stream());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const agglo::Bonds b = agglo::install_bonds(sp.particles, c.material.bond, static_cast<std::uint64_t>(c.specimen.seed));
  const auto& r = sp.report;
  std::printf("shape %s, equivalent diameter %g m, genesis %s\n", r.shape.c_str(), c.specimen.equivalent_diameter,
              r.genesis.c_str());
  if (from_cache) {
    std::printf("reloaded from %s\n", c.specimen.cache.c_str());
  } else {
    std::printf("packed %zu particles, porosity %.4f away from the walls\n", r.packed, r.packing_porosity);
    if (r.genesis == "isotropic_stress")
      std::printf("isotropic stress %.4g Pa, floaters grown %zu\n", r.isotropic_stress, r.floaters_grown);
    std::printf("carved %zu, floaters removed %zu, left %zu\n", r.carved, r.floaters_removed, r.particles);
  }
  std::printf("solid fraction %.4f (porosity %.4f), contact coordination %.3f\nbonds %zu, mean bonded coordination %.3f\n"
              "built in %.2f s\n",
              r.solid_fraction, r.porosity, r.contact_coordination, b.size(),
              agglo::mean_coordination(b, sp.particles.size()), seconds);
  if (!out.empty()) {
    agglo::save_agglomerate(out, sp.particles, "packed by agglo pack from " + case_path);
    std::printf("wrote %s\n", out.c_str());
  }
  return 0;
}

int fragments_command(const std::string& dir) {
  const std::string resolved = (std::filesystem::path(dir) / "case.resolved.toml").string();
  double original = 0.0;
  if (std::filesystem::exists(resolved)) {
    const agglo::CaseConfig c = agglo::read_case_config(resolved);
    if (c.specimen.shape != "particles") original = c.specimen.equivalent_diameter;
  }
  const agglo::CaseFragments cf = agglo::analyse_case_frames(dir, original);
  agglo::write_fragments_csv((std::filesystem::path(dir) / "fragments.csv").string(), cf.final);
  agglo::write_fragment_series_csv((std::filesystem::path(dir) / "fragments_series.csv").string(), cf.frames);
  agglo::write_fragment_history_csv((std::filesystem::path(dir) / "fragments_history.csv").string(), cf.history.rows());
  if (std::filesystem::exists(std::filesystem::path(dir) / "series.h5"))
    agglo::write_fragment_history_h5((std::filesystem::path(dir) / "series.h5").string(), cf.history.rows());
  const agglo::FragmentReport& r = cf.final;
  std::printf("%zu frames; final: %zu fragments, %zu debris, largest fragment %.4f of the mass\n"
              "d10 %.4g m, d50 %.4g m, d90 %.4g m, t10 %.4f\nwrote %s/fragments.csv, fragments_series.csv and "
              "fragments_history.csv\n",
              cf.frames.size(), r.fragment_count, r.debris_count, r.largest_fragment_mass_fraction, r.d10, r.d50, r.d90,
              r.t10, dir.c_str());
  return 0;
}

}  // namespace agglo::commands
