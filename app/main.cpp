// agglo: the command-line workstation: parses the command line and calls the commands
// (commands.hpp), the campaign, the calibration and the validation.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <tuple>

#include "agglo/case_config.hpp"
#include "agglo/output_error.hpp"
#include "agglo/provenance.hpp"
#include "agglo/series_h5.hpp"
#include "agglo/types.hpp"
#include "calibrate.hpp"
#include "campaign.hpp"
#include "commands.hpp"
#include "distribution.hpp"
#include "keys.hpp"
#include "validate.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif
// MPI for the life of main where mpirun started this process (distribution.hpp)
struct DistributionScope {
  DistributionScope(int* argc, char*** argv) { agglo::start_distribution(argc, argv); }
  ~DistributionScope() { agglo::end_distribution(); }
  DistributionScope(const DistributionScope&) = delete;
  DistributionScope& operator=(const DistributionScope&) = delete;
};

int main(int argc, char** argv) {
  const DistributionScope ranks(&argc, &argv);
  agglo::keep_hdf5_out_of_exit();
  agglo::set_command_line(argc, argv);
  CLI::App app{"agglo: breakage of bonded agglomerates striking a wall (DEM, parallel bonds)"};
  app.require_subcommand(1);
  app.fallthrough();  // --threads, -q, -v after the subcommand too: agglo run CASE --threads 1
  app.set_version_flag("--version", agglo::version_line() + "; " + agglo::distribution_support());
  int thread_count = 0;
  app.add_option("--threads", thread_count, "OpenMP threads of this run (default: OMP_NUM_THREADS, else all cores)")
      ->check(CLI::Range(1, 1024));
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "no progress or info lines: errors and the summary's warnings only");
  app.add_flag("-v,--verbose", verbose, "progress lines every 1 % in batch jobs (every 10 % otherwise)");

  auto* run = app.add_subcommand("run", "Run one case: a specimen striking the wall");
  std::string case_path, out_dir;
  std::vector<std::string> sets;
  run->add_option("case", case_path, "case TOML file")->required()->check(CLI::ExistingFile);
  run->add_option("--out", out_dir, "output folder (overrides [output] dir)");
  run->add_option("--set", sets, "override a config key: --set impact.velocity=5 (repeatable)");
  bool overwrite = false;
  run->add_flag("--overwrite", overwrite, "remove an earlier run's files from the output folder first (else refused)");
  std::string restart_dir;
  run->add_option("--restart", restart_dir,
                  "continue from the newest checkpoint of this run folder; the output folder then holds the whole run")
      ->check(CLI::ExistingDirectory);

  auto* resume_cmd = app.add_subcommand("resume", "Continue a run in its own folder from its newest checkpoint");
  std::string resume_dir;
  std::vector<std::string> resume_sets;
  resume_cmd->add_option("case_dir", resume_dir, "output folder of the run")->required()->check(CLI::ExistingDirectory);
  resume_cmd->add_option("--set", resume_sets, "override a key: --set impact.duration=4e-4 runs on to a longer duration");

  auto* check_cmd = app.add_subcommand("check", "Resolve and check a case; print its time step, particles, steps and run time (no packing)");
  std::string check_path;
  std::vector<std::string> check_sets;
  check_cmd->add_option("case", check_path, "case TOML file")->required()->check(CLI::ExistingFile);
  check_cmd->add_option("--set", check_sets, "override a config key (repeatable)");

  auto* keys_cmd = app.add_subcommand("keys", "Print every key a case file may hold; --markdown: the [material] tables of docs/config.md");
  bool keys_markdown = false;
  keys_cmd->add_flag("--markdown", keys_markdown, "the material tables, generated from the parameters' declarations");
  auto* shapes = app.add_subcommand("shapes", "Print the six shapes: faces, edges, vertices, sphericity");
  double diameter = 0.01;
  shapes->add_option("--diameter", diameter, "equivalent (equal-volume) diameter in m")->capture_default_str();

  auto* pack_cmd = app.add_subcommand("pack", "Pack, carve and report the specimen of a case; save it with --out");
  std::string pack_case, pack_out;
  std::vector<std::string> pack_sets;
  pack_cmd->add_option("case", pack_case, "case TOML file")->required()->check(CLI::ExistingFile);
  pack_cmd->add_option("--out", pack_out, "agglomerate file to write (.csv or .h5)");
  pack_cmd->add_option("--set", pack_sets, "override a config key (repeatable)");

  auto* fragments_cmd = app.add_subcommand("fragments", "Label fragments over a case's saved frames; write fragments.csv");
  std::string fragments_dir;
  fragments_cmd->add_option("case_dir", fragments_dir, "output folder of a case")->required()->check(CLI::ExistingDirectory);

  auto* render_cmd = app.add_subcommand("render", "Render a case's saved frames to images/frame_NNNNNN.png (off screen)");
  std::string render_dir, render_images;
  std::vector<std::string> render_sets;
  bool render_movie = false;
  render_cmd->add_option("case_dir", render_dir, "output folder of a case")->required()->check(CLI::ExistingDirectory);
  render_cmd->add_option("--set", render_sets,
                         "image setting: --set output.colouring=speed, output.camera=side, output.image_width=1920, "
                         "output.image_interval=1e-5 (repeatable)");
  render_cmd->add_option("--images", render_images, "folder for the images (default CASE_DIR/images)");
  render_cmd->add_flag("--movie", render_movie, "also images/movie.mp4 when ffmpeg is installed");

  auto* campaign_cmd = app.add_subcommand("campaign", "Run a sweep of cases (shapes x modes x velocities x seeds)");
  std::string campaign_path;
  campaign_cmd->add_option("campaign", campaign_path, "campaign TOML file")->required()->check(CLI::ExistingFile);
  agglo::CampaignOptions campaign_options;
  std::vector<std::string> campaign_sets;
  campaign_cmd->add_option("--out", campaign_options.out, "campaign folder (overrides [campaign] out)");
  campaign_cmd->add_option("--set", campaign_sets, "override a key of every case, after the file's [set] (repeatable)");
  campaign_cmd->add_option("--jobs", campaign_options.jobs, "cases at once (default [campaign] parallel, else one per thread)")
      ->check(CLI::Range(1, 1024));
  std::string campaign_shard;
  campaign_cmd->add_option("--shard", campaign_shard,
                           "I/N: run only the I-th of N disjoint sets of cases (a job array); run again without it "
                           "for the report");

  auto* calibrate_cmd = app.add_subcommand("calibrate", "Fit the material's micro-parameters to measured E, nu and UCS");
  std::string calibration_path, calibration_out;
  calibrate_cmd->add_option("calibration", calibration_path, "calibration TOML file")->required()->check(CLI::ExistingFile);
  calibrate_cmd->add_option("--out", calibration_out, "calibration folder (overrides [calibration] out)");

  auto* validate_cmd = app.add_subcommand(
      "validate", "Compare measured data with the simulation, test the causes, fit the extensions (docs/validation.md)");
  agglo::ValidateCommand vc;
  validate_cmd->add_option("data", vc.data, "measurement CSV (docs/validation.md)")->required()->check(CLI::ExistingFile);
  validate_cmd->add_option("--material", vc.material, "material TOML for every simulation (default: the bases' own)");
  validate_cmd->add_option("--out", vc.out, "output folder (default outputs/validate_<data name>)");
  validate_cmd->add_option("--bases", vc.bases, "folder of the base cases uniaxial.toml, brazilian.toml, impact.toml (default configs/validation)");
  validate_cmd->add_option("--seeds", vc.seeds, "seeds per condition (default 1 2 3)");
  validate_cmd->add_option("--fit", vc.fit, "all | significant: which extensions to fit")->check(CLI::IsMember({"all", "significant"}));
  validate_cmd->add_option("--extensions", vc.extensions, "candidate extensions (default weibull rate rolling; also bond_friction)")
      ->check(CLI::IsMember({"weibull", "rate", "rolling", "bond_friction"}));
  validate_cmd->add_option("--grid", vc.grids, "replace a scan grid: --grid rate=0.3,1,2.5 (1/m for weibull; repeatable)");
  validate_cmd->add_option("--noise", vc.noise, "relative standard deviation of the measurement error, if known (default 0)");
  validate_cmd->add_option("--set", vc.sets, "override a key of every simulation (repeatable)");
  validate_cmd->add_option("--parallel", vc.parallel, "simulations at once (default one per core)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help prints and exits 0; every usage error is bad input, exit 2 like the rest
    return app.exit(e) == 0 ? 0 : 2;
  }
  agglo::commands::set_verbosity(quiet ? -1 : verbose ? 1 : 0);
#ifdef _OPENMP
  if (thread_count > 0) omp_set_num_threads(thread_count);
#endif
  try {
    if (agglo::distribution() && !campaign_cmd->parsed())
      throw agglo::InputError("started by mpirun with " + std::to_string(agglo::distribution()->size()) +
                              " ranks: only agglo campaign shares its cases out over ranks; run this command alone");
    if (run->parsed()) return agglo::commands::run_case(case_path, out_dir, sets, overwrite, restart_dir);
    if (resume_cmd->parsed()) return agglo::commands::resume_case(resume_dir, resume_sets);
    if (shapes->parsed()) return agglo::commands::print_shapes(diameter);
    if (keys_cmd->parsed()) {
      keys_markdown ? agglo::print_material_markdown(std::cout) : agglo::print_case_keys(std::cout);
      return 0;
    }
    if (check_cmd->parsed()) return agglo::commands::check_case(check_path, check_sets);
    if (pack_cmd->parsed()) return agglo::commands::pack(pack_case, pack_out, pack_sets);
    if (fragments_cmd->parsed()) return agglo::commands::fragments_command(fragments_dir);
    if (render_cmd->parsed()) return agglo::commands::render_command(render_dir, render_sets, render_images, render_movie);
    if (calibrate_cmd->parsed()) return agglo::run_calibration(calibration_path, calibration_out, std::cerr);
    if (validate_cmd->parsed()) return agglo::run_validate(vc, std::filesystem::read_symlink("/proc/self/exe").string());
    if (campaign_cmd->parsed()) {
      campaign_options.sets = agglo::commands::parse_sets(campaign_sets);
      if (!campaign_shard.empty())
        std::tie(campaign_options.shard_index, campaign_options.shard_count) = agglo::parse_shard(campaign_shard);
      return agglo::run_campaign(campaign_path, std::filesystem::read_symlink("/proc/self/exe").string(), campaign_options);
    }
  } catch (const agglo::InputError& e) {
    std::cerr << "agglo: error: " << e.what() << "\n";
    return 2;
  } catch (const agglo::SimulationError& e) {
    std::cerr << "agglo: error: " << e.what() << "\n";
    return 3;
  } catch (const agglo::OutputError& e) {
    std::cerr << "agglo: error: an output could not be written: " << e.what() << "\n";
    return 5;
  } catch (const std::filesystem::filesystem_error& e) {
    std::cerr << "agglo: error: an output could not be written: " << e.what() << "\n";
    return 5;
  } catch (const std::exception& e) {
    std::cerr << "agglo: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
