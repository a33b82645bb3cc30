#pragma once
// The figures of a case and of a campaign, as PNG (rendered off screen by the render room).
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "agglo/breakage.hpp"
#include "agglo/fragments.hpp"
#include "agglo/lab_test.hpp"
#include "campaign_setting.hpp"

namespace agglo {

// Cumulative mass fraction passing each size (m), a step per fragment, smallest first.
struct SizeCurve {
  std::vector<double> size, passing;
};
SizeCurve size_curve(const std::vector<double>& diameters, const std::vector<double>& masses);
SizeCurve size_curve(const FragmentReport& r);
// The columns of a case's fragments.csv that the campaign figures use, one entry per row
// (debris included), found by header name so that added or reordered columns do no harm.
struct FragmentRows {
  std::vector<double> diameter, mass;  // m (equivalent_diameter), kg
  std::vector<std::int64_t> particles;
};
// Throws InputError naming the file, and the line and column of a missing or bad value.
FragmentRows read_fragments_csv(const std::string& path);

// CASE_DIR/figures/fragment_sizes.png, and with `series_plots` wall_force.png and
// damage_ratio.png from series.h5.
void write_case_figures(const std::string& case_dir, const FragmentReport& r, bool series_plots);

// CASE_DIR/figures/stress_strain.png (stress, and for a uniaxial test the lateral strain, against
// axial strain, the modulus window marked) and cracks.png (tensile and shear cracks against strain).
void write_lab_figures(const std::string& case_dir, const LabResult& r);

struct CampaignCase {
  std::string name, shape, mode, dir;
  CampaignSetting setting;  // velocity, angle, resolution
  std::int64_t seed = 1;
  bool completed = false;
  double sphericity = 0.0, max_wall_force = 0.0, damage_ratio = 0.0, original_diameter = 0.0;
};

// CAMPAIGN/figures: wall force and damage ratio against sphericity (a line per mode, one
// figure per setting: velocity, angle, resolution), against time (one figure per shape), fragment
// size distributions per setting, montages of the final frames (shapes x modes, per setting); and
// CAMPAIGN/fragment_sizes.csv comparing the size distributions.
void write_campaign_figures(const std::string& campaign_dir, const std::vector<CampaignCase>& cases,
                            const std::vector<std::string>& shapes, const std::vector<std::string>& modes,
                            std::ostream& log);

// CAMPAIGN/figures/jk_t10_vs_energy.png: t10 (%) against the specific impact energy (kWh/t), the
// runs as points per label (shape and mode) and the pooled JK fit of breakage_parameters.json
// as a curve.
void write_jk_figure(const std::string& campaign_dir, const std::vector<double>& ecs, const std::vector<double>& t10,
                     const std::vector<std::string>& label, const JkFit& fit);
// CAMPAIGN/figures/vp_breakage_probability.png: the fraction broken of each condition (`groups`,
// one per trial: velocity and nominal size) and impact count k, with its 95 % Wilson interval,
// at the trials' mean x W (J m/kg), and the fitted Vogel & Peukert curve for each k.
void write_vp_figure(const std::string& campaign_dir, const std::vector<BreakageTrial>& trials,
                     const std::vector<std::string>& groups, const VogelPeukertFit& fit);

}  // namespace agglo
