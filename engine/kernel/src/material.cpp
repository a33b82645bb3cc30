#include "agglo/material.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "agglo/bond_laws.hpp"
#include "agglo/contact_laws.hpp"
#include "agglo/types.hpp"

namespace agglo {

BondModel bond_model(const BondParameters& b) {
  if (b.model) return *b.model;
  return b.flat_joint_elements > 0 ? BondModel::flat_joint : BondModel::parallel;
}

bool in_range(double v, ParameterRange range, std::string* expected) {
  bool ok = std::isfinite(v);
  const char* words = "a finite number";
  switch (range) {
    case ParameterRange::any: break;
    case ParameterRange::positive: ok = ok && v > 0.0; words = "> 0"; break;
    case ParameterRange::non_negative: ok = ok && v >= 0.0; words = ">= 0"; break;
    case ParameterRange::unit_interval: ok = ok && v >= 0.0 && v < 1.0; words = "in [0, 1)"; break;
    case ParameterRange::unit_open_closed: ok = ok && v > 0.0 && v <= 1.0; words = "in (0, 1]"; break;
    case ParameterRange::poisson: ok = ok && v > -1.0 && v < 0.5; words = "in (-1, 0.5)"; break;
    case ParameterRange::angle_0_90: ok = ok && v >= 0.0 && v < 90.0; words = "in [0, 90) degrees"; break;
  }
  if (expected) *expected = words;
  return ok;
}

namespace {

using R = ParameterRange;

// A double member reached by `member`.
template <class F>
MaterialParameter number(std::string key, R range, std::string unit, std::string description, F member) {
  MaterialParameter p;
  p.key = std::move(key);
  p.kind = ParameterKind::number;
  p.range = range;
  p.unit = std::move(unit);
  p.description = std::move(description);
  p.get_number = [member](const Material& m) { return member(const_cast<Material&>(m)); };
  p.set_number = [member](Material& m, double v) { member(m) = v; };
  return p;
}

// An optional double member (NaN while unset, `means` standing for it).
template <class F>
MaterialParameter optional_number(std::string key, R range, std::string unit, std::string means, std::string description,
                                  F member) {
  MaterialParameter p = number(std::move(key), range, std::move(unit), std::move(description), member);
  p.optional = true;
  p.unset_means = std::move(means);
  return p;
}

std::vector<std::string> keys_of(const std::vector<LawEntry>& laws) {
  std::vector<std::string> keys;
  for (const LawEntry& e : laws) keys.push_back(e.key);
  return keys;
}

std::vector<MaterialParameter> make_parameters() {
  std::vector<MaterialParameter> t;
  t.push_back(number("density", R::positive, "kg/m³", "particle density", [](Material& m) -> double& { return m.density; }));

  {
    MaterialParameter p;
    p.key = "contact.model";
    p.kind = ParameterKind::choice;
    p.choices = keys_of(contact_law_entries());
    p.unit = "—";
    p.description = "`linear` (PFC) or `hertz_mindlin`; see [models/contact_linear.md](models/contact_linear.md), "
                    "[models/contact_hertz_mindlin.md](models/contact_hertz_mindlin.md)";
    p.get_choice = [](const Material& m) { return to_string(m.contact.model); };
    p.set_choice = [](Material& m, const std::string& v) {
      if (const auto model = contact_model_from_key(v)) m.contact.model = *model;
    };
    t.push_back(std::move(p));
  }
  t.push_back(number("contact.effective_modulus", R::positive, "Pa", "E_c of `linear`: k_n = π min(R)² E_c / (R_a + R_b)",
                     [](Material& m) -> double& { return m.contact.effective_modulus; }));
  t.push_back(number("contact.stiffness_ratio", R::positive, "—", "k_n / k_s of `linear`",
                     [](Material& m) -> double& { return m.contact.stiffness_ratio; }));
  t.push_back(number("contact.youngs_modulus", R::positive, "Pa", "E of `hertz_mindlin`",
                     [](Material& m) -> double& { return m.contact.youngs_modulus; }));
  t.push_back(number("contact.poisson_ratio", R::poisson, "—", "ν of `hertz_mindlin`, in (−1, 0.5)",
                     [](Material& m) -> double& { return m.contact.poisson_ratio; }));
  t.push_back(number("contact.restitution", R::unit_open_closed, "—", "e of the `hertz_mindlin` dashpots, in (0, 1]; 1 = undamped",
                     [](Material& m) -> double& { return m.contact.restitution; }));
  t.push_back(number("contact.friction", R::non_negative, "—", "Coulomb coefficient μ, also at walls",
                     [](Material& m) -> double& { return m.contact.friction; }));
  t.push_back(number("contact.rolling_friction", R::non_negative, "—",
                     "μ_r of the rolling resistance at unbonded contacts (0 = none): k_r = 2.25 k_n μ_r² R*², \\|M_r\\| ≤ μ_r R* F_n; "
                     "see [models/rolling_resistance.md](models/rolling_resistance.md)",
                     [](Material& m) -> double& { return m.contact.rolling_friction; }));
  {
    MaterialParameter p;
    p.key = "bond.tension_cutoff";
    p.kind = ParameterKind::boolean;
    p.unit = "—";
    p.description = "the tension cut-off of the parallel bond and the flat joint's elements: tensile limit min(σ̄_c, c̄ / tan φ̄), "
                    "a failure there tensile (off: σ̄_c, and beyond c̄ / tan φ̄ every failure is shear); see "
                    "[models/parallel_bond.md](models/parallel_bond.md)";
    p.get_number = [](const Material& m) { return m.bond.tension_cutoff ? 1.0 : 0.0; };
    p.set_number = [](Material& m, double v) { m.bond.tension_cutoff = v != 0.0; };
    t.push_back(std::move(p));
  }
  {
    MaterialParameter p;
    p.key = "contact.rolling_at_walls";
    p.kind = ParameterKind::boolean;
    p.unit = "—";
    p.description = "whether the rolling resistance acts at particle–wall contacts too (platens, jaws, the impact wall)";
    p.get_number = [](const Material& m) { return m.contact.rolling_at_walls ? 1.0 : 0.0; };
    p.set_number = [](Material& m, double v) { m.contact.rolling_at_walls = v != 0.0; };
    t.push_back(std::move(p));
  }

  {
    MaterialParameter p;
    p.key = "bond.model";
    p.kind = ParameterKind::choice;
    p.choices = keys_of(bond_law_entries());
    p.unit = "—";
    p.description = "the bond law: `parallel` (Potyondy & Cundall 2004, [models/parallel_bond.md](models/parallel_bond.md)) or "
                    "`flat_joint` (Potyondy 2012, [models/flat_joint.md](models/flat_joint.md)); when not given, `flat_joint` "
                    "if `flat_joint_elements` > 0";
    p.get_choice = [](const Material& m) { return to_string(bond_model(m.bond)); };
    p.set_choice = [](Material& m, const std::string& v) { m.bond.model = bond_model_from_key(v); };
    t.push_back(std::move(p));
  }
  t.push_back(number("bond.effective_modulus", R::positive, "Pa", "Ē: k̄_n = Ē / (R_a + R_b)",
                     [](Material& m) -> double& { return m.bond.effective_modulus; }));
  t.push_back(number("bond.stiffness_ratio", R::positive, "—", "k̄_n / k̄_s", [](Material& m) -> double& { return m.bond.stiffness_ratio; }));
  t.push_back(number("bond.radius_multiplier", R::positive, "—", "λ̄: bond radius R̄ = λ̄ min(R_a, R_b)",
                     [](Material& m) -> double& { return m.bond.radius_multiplier; }));
  t.push_back(number("bond.tensile_strength", R::non_negative, "Pa", "mean σ̄_c",
                     [](Material& m) -> double& { return m.bond.tensile_strength; }));
  t.push_back(number("bond.tensile_strength_std", R::non_negative, "Pa", "standard deviation (normal, truncated at 0)",
                     [](Material& m) -> double& { return m.bond.tensile_strength_std; }));
  t.push_back(number("bond.cohesion", R::non_negative, "Pa", "mean c̄", [](Material& m) -> double& { return m.bond.cohesion; }));
  t.push_back(number("bond.cohesion_std", R::non_negative, "Pa", "standard deviation (normal, truncated at 0)",
                     [](Material& m) -> double& { return m.bond.cohesion_std; }));
  t.push_back(number("bond.friction_angle", R::angle_0_90, "degree", "φ̄ of the Mohr–Coulomb shear strength, in [0, 90)",
                     [](Material& m) -> double& { return m.bond.friction_angle; }));
  t.push_back(number("bond.moment_factor", R::non_negative, "—", "β̄, weight of the moments in the bond stresses",
                     [](Material& m) -> double& { return m.bond.moment_factor; }));
  t.push_back(number("bond.viscous_ratio_normal", R::non_negative, "—",
                     "ζ̄_n of the bond's normal dashpot, c̄_n = 2ζ̄_n √(m* k̄_n A) (0 = none, the default); see "
                     "[models/parallel_bond.md](models/parallel_bond.md)",
                     [](Material& m) -> double& { return m.bond.viscous_ratio_normal; }));
  t.push_back(number("bond.viscous_ratio_shear", R::non_negative, "—",
                     "ζ̄_s of the bond's shear dashpot, c̄_s = 2ζ̄_s √(m* k̄_s A) (0 = none)",
                     [](Material& m) -> double& { return m.bond.viscous_ratio_shear; }));
  t.push_back(number("bond.viscous_ratio_rotational", R::non_negative, "—",
                     "ζ̄_r of the bond's twist and bending dashpots, c̄ = 2ζ̄_r √(I* k̄ J) and 2ζ̄_r √(I* k̄_n I) (0 = none)",
                     [](Material& m) -> double& { return m.bond.viscous_ratio_rotational; }));
  t.push_back(number("bond.installation_gap", R::non_negative, "m",
                     "a bond joins every pair whose surface gap is below this; a config may give at most 1e-3",
                     [](Material& m) -> double& { return m.bond.installation_gap; }));
  t.push_back(number("bond.installation_gap_ratio", R::non_negative, "—",
                     "the gap relative to the radii, added to `installation_gap`: a pair bonds below installation_gap + "
                     "ratio × min(R_a, R_b) (set installation_gap = 0 for a purely relative gap); at most 1",
                     [](Material& m) -> double& { return m.bond.installation_gap_ratio; }));
  {
    MaterialParameter p;
    p.key = "bond.strength_distribution";
    p.kind = ParameterKind::choice;
    p.choices = {"normal", "weibull"};
    p.unit = "—";
    p.description = "law of both strengths: `normal` (mean, std) or `weibull` (mean, `weibull_modulus`; the two strengths of a "
                    "bond share one quantile); see [models/bond_strength_weibull.md](models/bond_strength_weibull.md)";
    p.get_choice = [](const Material& m) { return m.bond.strength_distribution; };
    p.set_choice = [](Material& m, const std::string& v) { m.bond.strength_distribution = v; };
    t.push_back(std::move(p));
  }
  t.push_back(number("bond.weibull_modulus", R::positive, "—", "m of the Weibull law, > 0; scale = mean / Γ(1 + 1/m)",
                     [](Material& m) -> double& { return m.bond.weibull_modulus; }));
  t.push_back(number("bond.rate_coefficient", R::non_negative, "—",
                     "C: both strengths × [1 + C log₁₀(max(ε̇, ε̇₀)/ε̇₀)] with ε̇ the bond's own normal strain rate; 0 = "
                     "rate-independent; see [models/bond_rate_dependence.md](models/bond_rate_dependence.md)",
                     [](Material& m) -> double& { return m.bond.rate_coefficient; }));
  t.push_back(number("bond.rate_reference", R::positive, "1/s", "ε̇₀ of that law, > 0",
                     [](Material& m) -> double& { return m.bond.rate_reference; }));
  t.push_back(number("bond.rate_time_constant", R::non_negative, "s",
                     "τ of the low-pass filter on the bond's strain rate (an exponential moving average), so that the bond's "
                     "vibration does not count as loading rate; 0 = the instantaneous rate",
                     [](Material& m) -> double& { return m.bond.rate_time_constant; }));
  {
    MaterialParameter p;
    p.key = "bond.flat_joint_elements";
    p.kind = ParameterKind::integer;
    p.min = 0;
    p.max = 8;
    p.unit = "—";
    p.description = "N, the elements of a flat joint's interface, 3 to 8 (0 with parallel bonds): they break one at a time "
                    "and, broken, carry compression and friction; see [models/flat_joint.md](models/flat_joint.md)";
    p.get_number = [](const Material& m) { return static_cast<double>(m.bond.flat_joint_elements); };
    p.set_number = [](Material& m, double v) { m.bond.flat_joint_elements = static_cast<int>(v); };
    t.push_back(std::move(p));
  }
  t.push_back(number("bond.flat_joint_slit_fraction", R::unit_interval, "—",
                     "φ_S in [0, 1): the fraction of the flat joints' elements that start unbonded (slit: compression and "
                     "friction only), drawn per element",
                     [](Material& m) -> double& { return m.bond.flat_joint_slit_fraction; }));

  t.push_back(number("damping.viscous_ratio", R::non_negative, "—",
                     "ζ of the `linear` contact dashpots, c = 2ζ√(m* k), normal and shear",
                     [](Material& m) -> double& { return m.damping.viscous_ratio; }));
  t.push_back(optional_number("damping.viscous_ratio_normal", R::non_negative, "—", "`viscous_ratio`",
                              "ζ_n of the `linear` law's normal dashpot alone",
                              [](Material& m) -> double& { return m.damping.viscous_ratio_normal; }));
  t.push_back(optional_number("damping.viscous_ratio_shear", R::non_negative, "—", "`viscous_ratio`",
                              "ζ_s of the `linear` law's shear dashpot alone",
                              [](Material& m) -> double& { return m.damping.viscous_ratio_shear; }));
  {
    MaterialParameter p;
    p.key = "damping.dashpot_mode";
    p.kind = ParameterKind::choice;
    p.choices = {"no_tension", "full"};
    p.unit = "—";
    p.description = "the `linear` law's normal dashpot: `no_tension` clips spring + dashpot at zero (the dashpot never "
                    "pulls: ζ = 0.75 gives e = 0.195), `full` lets it pull while the surfaces overlap (PFC's default "
                    "dashpot mode: e = exp(−ζπ/√(1−ζ²)), 0.028 at ζ = 0.75); see [models/contact_linear.md](models/contact_linear.md)";
    p.get_choice = [](const Material& m) { return std::string(m.damping.dashpot_mode == DashpotMode::full ? "full" : "no_tension"); };
    p.set_choice = [](Material& m, const std::string& v) {
      m.damping.dashpot_mode = v == "full" ? DashpotMode::full : DashpotMode::no_tension;
    };
    t.push_back(std::move(p));
  }
  t.push_back(number("damping.local", R::unit_interval, "—", "PFC local damping α in [0, 1), for quasi-static runs",
                     [](Material& m) -> double& { return m.damping.local; }));

  const std::string own = "the particles'";
  t.push_back(optional_number("wall.friction", R::non_negative, "—", own, "μ at particle–wall contacts",
                              [](Material& m) -> double& { return m.wall.friction; }));
  t.push_back(optional_number("wall.effective_modulus", R::positive, "Pa", own,
                              "`linear`: E_c of particle–wall contacts (k_n = π R E_c)",
                              [](Material& m) -> double& { return m.wall.effective_modulus; }));
  t.push_back(optional_number("wall.youngs_modulus", R::positive, "Pa", "rigid",
                              "`hertz_mindlin`: the wall's E; the contact's E* = 1 / ((1 − ν²)/E + (1 − ν_w²)/E_w) "
                              "(rigid: E/(1 − ν²))",
                              [](Material& m) -> double& { return m.wall.youngs_modulus; }));
  t.push_back(optional_number("wall.poisson_ratio", R::poisson, "—", "the particles'",
                              "`hertz_mindlin`: the wall's ν_w, with `youngs_modulus`",
                              [](Material& m) -> double& { return m.wall.poisson_ratio; }));
  t.push_back(optional_number("wall.viscous_ratio", R::non_negative, "—", own + " (`damping.viscous_ratio_*`)",
                              "`linear`: ζ of particle–wall dashpots, normal and shear",
                              [](Material& m) -> double& { return m.wall.viscous_ratio; }));
  t.push_back(optional_number("wall.restitution", R::unit_open_closed, "—", own,
                              "`hertz_mindlin`: the normal restitution of a particle–wall impact",
                              [](Material& m) -> double& { return m.wall.restitution; }));
  return t;
}

}  // namespace

const std::vector<MaterialTable>& material_tables() {
  static const std::vector<MaterialTable> tables = {
      {"", ""},
      {"contact", "unbonded contacts, particle–particle and particle–wall"},
      {"bond", "the bonds: parallel bonds (Potyondy & Cundall 2004) or flat joints (Potyondy 2012)"},
      {"damping", ""},
      {"wall", "particle–wall contacts (the impact target, platens), each unset key the particles' own"},
  };
  return tables;
}

const std::vector<MaterialParameter>& material_parameters() {
  static const std::vector<MaterialParameter> table = make_parameters();
  return table;
}

void validate(const Material& m) {
  for (const MaterialParameter& p : material_parameters()) {
    if (p.kind == ParameterKind::number) {
      const double v = p.get_number(m);
      if (p.optional && !is_set(v)) continue;
      std::string expected;
      if (!in_range(v, p.range, &expected)) {
        std::ostringstream s;
        s.precision(17);
        s << "material: " << p.key << " = " << v << " is not physical (must be " << expected << ")";
        throw InputError(s.str());
      }
    } else if (p.kind == ParameterKind::integer) {
      const double v = p.get_number(m);
      if (!(v >= static_cast<double>(p.min) && v <= static_cast<double>(p.max))) {
        std::ostringstream s;
        s << "material: " << p.key << " = " << v << " is out of range (" << p.min << " to " << p.max << ")";
        throw InputError(s.str());
      }
    } else if (p.kind == ParameterKind::choice) {
      const std::string v = p.get_choice(m);
      if (std::find(p.choices.begin(), p.choices.end(), v) == p.choices.end()) {
        std::string list;
        for (const auto& c : p.choices) list += (list.empty() ? "\"" : ", \"") + c + "\"";
        throw InputError("material: " + p.key + " = \"" + v + "\" is not known (expected " + list + ")");
      }
    }
  }
  const auto& b = m.bond;
  if (b.flat_joint_elements != 0 && (b.flat_joint_elements < 3 || b.flat_joint_elements > 8)) {
    std::ostringstream s;
    s << "material: bond.flat_joint_elements = " << b.flat_joint_elements
      << " is not possible (0 for parallel bonds, or 3 to 8 elements)";
    throw InputError(s.str());
  }
  if (b.model == BondModel::flat_joint && b.flat_joint_elements == 0)
    throw InputError("material: bond.model = \"flat_joint\" needs bond.flat_joint_elements, the element count (3 to 8)");
  if (b.model == BondModel::parallel && b.flat_joint_elements != 0)
    throw InputError("material: bond.model = \"parallel\" with bond.flat_joint_elements = " +
                     std::to_string(b.flat_joint_elements) + ": a parallel bond has no elements (0, or model = \"flat_joint\")");
}

}  // namespace agglo
