#pragma once
// What a campaign knows and how well: each condition as the ensemble of its replicates, the
// comparisons between conditions with their intervals, the rank correlation with sphericity, and
// study.md, which says in words what the ensemble resolves.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "agglo/breakage.hpp"
#include "agglo/case_config.hpp"
#include "agglo/summary_file.hpp"
#include "campaign_setting.hpp"

namespace agglo {

// One run of the campaign as the report sees it: its condition, its replicate (seed) and, when it
// completed, its sphericity and the ensemble quantities (campaign_quantities(), NaN where absent).
struct CampaignRun {
  std::string shape, mode;
  CampaignSetting setting;  // velocity, angle, resolution
  std::int64_t seed = 0;
  bool completed = false;
  double sphericity;
  std::vector<double> values;
  // t10 is the material's where a tenth of the original size is at least twice the smallest
  // sphere's diameter (size_distribution.hpp); below, it counts primary spheres
  bool t10_resolved = false;
  // the breakage trials of the run (Vogel & Peukert): the lump's equal-volume size, and after each
  // impact (one, or each of a repeated impact's) the mass fraction of the original that goes on
  double size = 0.0;  // m
  std::vector<double> largest_of_original;
};

// The JK drop-weight fit of a campaign over velocities (breakage_parameters.json): the points it
// was fitted to (Ecs in kWh/t, t10 in percent) and the pooled fit, for the figure.
struct BreakageFitPoints {
  std::vector<double> ecs, t10;
  std::vector<std::string> label;  // shape and mode of each point
  std::vector<BreakageTrial> trials;  // the Vogel & Peukert fit's
  std::vector<std::string> trial_group;  // per trial: its velocity and nominal size (the figure's points)
  JkFit jk;                           // the pooled fits of breakage_parameters.json
  VogelPeukertFit vp;
};

// The quantities reported per condition, named as in summary.json: the tangential wall force only
// where a setting is oblique (at normal incidence it is rounding noise), the totals of repeated
// impacts (cumulative damage, the original's mass that goes on) only where the runs made them.
const std::vector<std::string>& campaign_quantities();

// `case_dir` holds the run's impacts.csv where it made repeated impacts.
CampaignRun campaign_run(const std::string& shape, const std::string& mode, const CampaignSetting& setting,
                         std::int64_t seed, const SummaryFile& summary, const std::filesystem::path& case_dir);

// Writes out/conditions.csv, comparisons.csv, correlations.csv, with two resolutions or more
// resolution.csv, with two velocities or more breakage_parameters.json (the JK drop-weight fit,
// pooled and per condition), and study.md (format: docs/config.md, "agglo campaign"). Returns
// the pooled JK fit's points (empty without one).
BreakageFitPoints write_campaign_report(const std::filesystem::path& out, const std::vector<CampaignRun>& runs,
                                        const CampaignConfig& campaign, const std::string& campaign_path);

}  // namespace agglo
