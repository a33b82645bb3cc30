#pragma once
// Material parameters, SI units; each declared once in material_parameters() (key, range, unit,
// description), from which the config reader, validate() and docs/config.md take them.
#include <functional>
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
  double installation_gap = 1e-4;    // m, bonds where surface gap < this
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

struct DampingParameters {
  double viscous_ratio = 0.0;  // zeta of the linear contact dashpots
  double local = 0.0;          // PFC local non-viscous damping alpha
};

struct Material {
  double density = 1540.0;  // kg/m^3
  ContactParameters contact;
  BondParameters bond;
  DampingParameters damping;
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
