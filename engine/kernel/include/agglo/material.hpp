#pragma once
// Material parameters, SI units; each declared once in material_parameters() (key, range, unit,
// description), from which the config reader, validate() and docs/config.md take them.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace agglo {

enum class ContactModel { linear, hertz_mindlin };

std::string to_string(ContactModel m);

// The bond laws of the catalogue (bond_laws.hpp), as `[material.bond] model` names them.
enum class BondModel { parallel, flat_joint };

struct ContactParameters {
  ContactModel model = ContactModel::linear;
  double effective_modulus = 2.3e9;  // Pa, E_c of the linear model (k_n = A E_c / L)
  double stiffness_ratio = 2.17;     // k_n / k_s of the linear model
  double youngs_modulus = 2.3e9;     // Pa, E of the Hertz–Mindlin model
  double poisson_ratio = 0.29;       // Hertz–Mindlin
  double restitution = 1.0;          // Hertz–Mindlin viscous damping (1 = none)
  double friction = 0.3;             // Coulomb coefficient, also at walls
  // Rolling resistance at unbonded contacts (particle-particle and particle-wall): the
  // elastic-plastic spring of Ai, Chen, Rotter & Ooi 2011 (type C, no dashpot), k_r = 2.25
  // k_n mu_r^2 R*^2, |M_r| <= mu_r R* F_n; 0 = off. Ding & Zhang 2014 use it to raise the
  // UCS / tensile-strength ratio of bonded-particle models. See docs/models/rolling_resistance.md.
  double rolling_friction = 0.0;     // mu_r, dimensionless
  bool rolling_at_walls = false;     // also at particle-wall contacts (platens, the impact wall)
};

// The tensile stress where a bond's Mohr-Coulomb line tau_c = c - sigma tan phi reaches zero
// shear strength, if that comes before sigma_c: min(sigma_c, c / tan phi) (sigma_c for phi = 0).
// The tension cut-off's limit (parallel bond, flat-joint elements) and the reported effective
// tensile strength.
[[nodiscard]] inline double mohr_coulomb_tensile_limit(double tensile_strength, double cohesion, double tan_friction_angle) {
  return tan_friction_angle > 0.0 ? std::min(tensile_strength, cohesion / tan_friction_angle) : tensile_strength;
}

struct BondParameters {
  // The bond law; unset: flat joints when flat_joint_elements > 0, else parallel bonds (the
  // meaning flat_joint_elements had before the key existed). See bond_model().
  std::optional<BondModel> model;
  double effective_modulus = 2.3e9;  // Pa, bond E-bar
  double stiffness_ratio = 2.17;     // k-bar_n / k-bar_s
  double radius_multiplier = 1.0;    // lambda-bar, bond radius = lambda-bar * min(R_a, R_b)
  double tensile_strength = 7.9e6;   // Pa, mean sigma-bar_c
  double tensile_strength_std = 0.0; // Pa
  double cohesion = 3.95e6;          // Pa, mean c-bar
  double cohesion_std = 0.0;         // Pa
  double friction_angle = 28.0;      // degrees, phi-bar
  double moment_factor = 1.0;        // beta-bar, weight of the moment terms in the stresses
  // The tension cut-off: the tensile limit is min(sigma-bar_c, c-bar / tan phi-bar), where the
  // Mohr-Coulomb line reaches zero shear strength, and a failure there is tensile. Off: the
  // limit is sigma-bar_c and a bond beyond c-bar / tan phi-bar fails in shear at any shear (the
  // behaviour before the cut-off existed; the shipped materials are calibrated with it on).
  bool tension_cutoff = true;
  // Dashpots across an intact bond, beside its springs (LAMMPS bond_style bpm/rotational's
  // damping, MUSEN's Kelvin bond), as fractions of the critical damping of the pair on each
  // spring: c-bar_n = 2 zeta_n sqrt(m* k-bar_n A), c-bar_s likewise with k-bar_s A, and the
  // twist and bending ones 2 zeta_r sqrt(I* k-bar_s J), 2 zeta_r sqrt(I* k-bar_n I). 0 = none.
  double viscous_ratio_normal = 0.0;
  double viscous_ratio_shear = 0.0;
  double viscous_ratio_rotational = 0.0;
  [[nodiscard]] bool has_dashpots() const {
    return viscous_ratio_normal > 0.0 || viscous_ratio_shear > 0.0 || viscous_ratio_rotational > 0.0;
  }
  double installation_gap = 1e-4;    // m, bonds where surface gap < this (+ the ratio's part)
  // The gap relative to the radii, added to installation_gap: a pair bonds where its surface gap
  // is below installation_gap + installation_gap_ratio x min(R_a, R_b), so a sweep of particle
  // sizes keeps its coordination (installation_gap = 0 for a purely relative gap).
  double installation_gap_ratio = 0.0;
  // Where a bond of the mean strengths fails in tension: min(sigma-bar_c, c-bar / tan phi-bar),
  // the end of its Mohr-Coulomb line if that comes first (with tension_cutoff it is the tensile
  // limit; without, any shear breaks the bond there).
  [[nodiscard]] double effective_tensile_strength() const {
    return mohr_coulomb_tensile_limit(tensile_strength, cohesion, std::tan(friction_angle * 3.14159265358979323846 / 180.0));
  }
  [[nodiscard]] double installation_gap_of(double radius_a, double radius_b) const {
    return installation_gap + installation_gap_ratio * (radius_a < radius_b ? radius_a : radius_b);
  }
  // Distribution of both strengths: "normal" (mean, std: P&C 2004) or "weibull" (mean and
  // modulus m, scale = mean / Gamma(1 + 1/m)); see docs/models/bond_strength_weibull.md.
  std::string strength_distribution = "normal";
  double weibull_modulus = 10.0;     // m, > 0
  // Strain-rate dependence of both strengths, driven by each bond's own normal strain rate
  // |d delta_n / dt| / L: sigma_c(rate) = sigma_c0 [1 + C log10(max(rate, rate_0) / rate_0)];
  // C = 0 = off. See docs/models/bond_rate_dependence.md.
  double rate_coefficient = 0.0;     // C, dimensionless
  double rate_reference = 1.0;       // 1/s, rate_0
  // The bond's rate is its stretch rate low-pass filtered over this time (an exponential
  // moving average), so the bond's vibration does not count as loading rate; 0 = instantaneous.
  double rate_time_constant = 1e-5;  // s
  // Flat-jointed bonds (Potyondy 2012): the interface split into this many elements that break
  // one at a time and, broken, still carry compression and friction; 0 with parallel bonds. See
  // docs/models/flat_joint.md.
  int flat_joint_elements = 0;       // N, 0 or 3..8
  // Fraction of the flat joints' elements that start unbonded but in contact ("slit", Potyondy
  // 2012): they carry compression and friction, never tension.
  double flat_joint_slit_fraction = 0.0;  // phi_S, in [0, 1)
};

// An optional number: NaN while unset (then what its description says stands in for it).
inline constexpr double unset = std::numeric_limits<double>::quiet_NaN();
[[nodiscard]] inline bool is_set(double v) { return !std::isnan(v); }
[[nodiscard]] inline double or_else(double v, double fallback) { return is_set(v) ? v : fallback; }

// How the linear law's normal dashpot meets the no-attraction rule (PFC's dashpot modes).
enum class DashpotMode {
  no_tension,  // the normal force (spring + dashpot) is clipped at zero: the dashpot never pulls
  full,        // the dashpot acts in full while the surfaces overlap, pulling as they part
};

struct DampingParameters {
  double viscous_ratio = 0.0;  // zeta of the linear contact dashpots, normal and shear
  // The normal and shear ratios apart; unset: viscous_ratio for both.
  double viscous_ratio_normal = unset, viscous_ratio_shear = unset;
  DashpotMode dashpot_mode = DashpotMode::no_tension;
  double local = 0.0;          // PFC local non-viscous damping alpha
  [[nodiscard]] double normal_ratio() const { return or_else(viscous_ratio_normal, viscous_ratio); }
  [[nodiscard]] double shear_ratio() const { return or_else(viscous_ratio_shear, viscous_ratio); }
};

// The particle-wall contact's own parameters (a steel target is not coal); each unset stands
// for the particles' own (ContactParameters, DampingParameters).
struct WallParameters {
  double friction = unset;           // Coulomb coefficient at the walls
  double effective_modulus = unset;  // Pa, the linear law's E_c at a wall (k_n = pi R E_c)
  double youngs_modulus = unset;     // Pa, Hertz-Mindlin: the wall's E (the wall is rigid while unset)
  double poisson_ratio = unset;      // Hertz-Mindlin: the wall's nu, with youngs_modulus
  double viscous_ratio = unset;      // the linear law's zeta at a wall (normal and shear)
  double restitution = unset;        // Hertz-Mindlin: the normal restitution of a wall impact
};

struct Material {
  double density = 1540.0;  // kg/m^3
  ContactParameters contact;
  BondParameters bond;
  DampingParameters damping;
  WallParameters wall;
};

// The densities of real solids, kg/m^3 (cork ~120 to osmium 22,600): a config's density outside
// them was typed in another unit (1.54 for coal is g/cm^3), and packing would blow up for that
// reason. Only configs are held to it: the engine takes any positive density (density scaling).
inline constexpr double min_solid_density = 100.0, max_solid_density = 25000.0;

// The widest bond installation gap a config may give, m: the gap is between surfaces, and a gap
// of 1 mm already bonds spheres of 0.5 mm radius to neighbours two layers away; a wider one
// bonds every pair in reach (20,100 bonds for a 201-sphere ball) and runs for hours.
inline constexpr double max_installation_gap = 1e-3;

// The bond law of the parameters: `model`, or when unset flat joints for flat_joint_elements > 0.
BondModel bond_model(const BondParameters& b);

// One material parameter, declared once: its key under [material], unit, range, description and
// where it lives in Material (its default is that of a default Material). The config reader, the
// checks of validate(), the resolved-config writer and the tables of docs/config.md
// (`agglo keys --markdown`) all come from material_parameters(). Kept beside the structs above:
// a law's new parameter is a member there and a row there.
enum class ParameterKind { number, integer, boolean, choice };
enum class ParameterRange { any, positive, non_negative, unit_interval, unit_open_closed, poisson, angle_0_90 };

struct MaterialParameter {
  std::string key;          // "density", "contact.friction", "bond.tensile_strength"
  ParameterKind kind = ParameterKind::number;
  ParameterRange range = ParameterRange::any;  // number
  bool optional = false;    // number: may be unset (NaN), then `unset_means` stands for it
  std::string unset_means;  // the docs' default of an unset optional number
  long long min = 0, max = 0;                  // integer: inclusive bounds
  std::vector<std::string> choices;            // choice
  std::string unit;         // SI; "—" when dimensionless
  std::string description;  // the docs' meaning (Markdown)
  // number, integer and boolean (0 or 1) values
  std::function<double(const Material&)> get_number;
  std::function<void(Material&, double)> set_number;
  // choice values
  std::function<std::string(const Material&)> get_choice;
  std::function<void(Material&, const std::string&)> set_choice;
};

// The tables [material], [material.contact], [material.bond], [material.damping] in order:
// key prefix ("" for [material] itself) and the docs' heading after the table name.
struct MaterialTable {
  std::string prefix, heading;
};
const std::vector<MaterialTable>& material_tables();
const std::vector<MaterialParameter>& material_parameters();

// Whether `v` lies in `range`; `expected` says the range in words ("> 0", "in [0, 1)").
bool in_range(double v, ParameterRange range, std::string* expected = nullptr);

// Throws InputError naming the first non-physical parameter and its value.
void validate(const Material& m);

}  // namespace agglo
