#include "agglo/material.hpp"

#include <cmath>
#include <sstream>

#include "agglo/types.hpp"

namespace agglo {

std::string to_string(ContactModel m) {
  return m == ContactModel::linear ? "linear" : "hertz_mindlin";
}

BondModel bond_model(const BondParameters& b) {
  if (b.model) return *b.model;
  return b.flat_joint_elements > 0 ? BondModel::flat_joint : BondModel::parallel;
}

namespace {
enum class Range { positive, non_negative, unit_interval, unit_open_closed };

void require(const char* name, double value, Range range) {
  bool ok = std::isfinite(value);
  const char* expected = "";
  switch (range) {
    case Range::positive:
      ok = ok && value > 0.0;
      expected = "> 0";
      break;
    case Range::non_negative:
      ok = ok && value >= 0.0;
      expected = ">= 0";
      break;
    case Range::unit_interval:
      ok = ok && value >= 0.0 && value < 1.0;
      expected = "in [0, 1)";
      break;
    case Range::unit_open_closed:
      ok = ok && value > 0.0 && value <= 1.0;
      expected = "in (0, 1]";
      break;
  }
  if (!ok) {
    std::ostringstream s;
    s.precision(17);
    s << "material: " << name << " = " << value << " is not physical (must be " << expected
      << ")";
    throw InputError(s.str());
  }
}
}  // namespace

void validate(const Material& m) {
  require("density", m.density, Range::positive);
  const auto& c = m.contact;
  require("contact.effective_modulus", c.effective_modulus, Range::positive);
  require("contact.stiffness_ratio", c.stiffness_ratio, Range::positive);
  require("contact.youngs_modulus", c.youngs_modulus, Range::positive);
  if (!(std::isfinite(c.poisson_ratio) && c.poisson_ratio > -1.0 && c.poisson_ratio < 0.5)) {
    std::ostringstream s;
    s << "material: contact.poisson_ratio = " << c.poisson_ratio
      << " is not physical (must be in (-1, 0.5))";
    throw InputError(s.str());
  }
  require("contact.restitution", c.restitution, Range::unit_open_closed);
  require("contact.friction", c.friction, Range::non_negative);
  require("contact.rolling_friction", c.rolling_friction, Range::non_negative);
  const auto& b = m.bond;
  require("bond.effective_modulus", b.effective_modulus, Range::positive);
  require("bond.stiffness_ratio", b.stiffness_ratio, Range::positive);
  require("bond.radius_multiplier", b.radius_multiplier, Range::positive);
  require("bond.tensile_strength", b.tensile_strength, Range::non_negative);
  require("bond.tensile_strength_std", b.tensile_strength_std, Range::non_negative);
  require("bond.cohesion", b.cohesion, Range::non_negative);
  require("bond.cohesion_std", b.cohesion_std, Range::non_negative);
  if (!(std::isfinite(b.friction_angle) && b.friction_angle >= 0.0 && b.friction_angle < 90.0)) {
    std::ostringstream s;
    s << "material: bond.friction_angle = " << b.friction_angle
      << " is not physical (must be in [0, 90) degrees)";
    throw InputError(s.str());
  }
  require("bond.moment_factor", b.moment_factor, Range::non_negative);
  require("bond.installation_gap", b.installation_gap, Range::non_negative);
  if (b.strength_distribution != "normal" && b.strength_distribution != "weibull")
    throw InputError("material: bond.strength_distribution = \"" + b.strength_distribution +
                     "\" is not known (expected \"normal\" or \"weibull\")");
  require("bond.weibull_modulus", b.weibull_modulus, Range::positive);
  require("bond.rate_coefficient", b.rate_coefficient, Range::non_negative);
  require("bond.rate_reference", b.rate_reference, Range::positive);
  require("bond.rate_time_constant", b.rate_time_constant, Range::non_negative);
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
  if (!(b.flat_joint_slit_fraction >= 0.0 && b.flat_joint_slit_fraction < 1.0)) {
    std::ostringstream s;
    s << "material: bond.flat_joint_slit_fraction = " << b.flat_joint_slit_fraction << " is not in [0, 1)";
    throw InputError(s.str());
  }
  require("damping.viscous_ratio", m.damping.viscous_ratio, Range::non_negative);
  require("damping.local", m.damping.local, Range::unit_interval);
}

}  // namespace agglo
