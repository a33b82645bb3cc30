#pragma once
// The catalogue of contact laws (unbonded surfaces), as bond_laws.hpp is for bonds: the one list
// from which the kernel's dispatch (Simulation visits a ContactLaw), the key-to-law map of
// `[material.contact] model` and the table of laws in docs/config.md derive. A law is a struct
// of contact_law.hpp with `static constexpr ContactModel model; const char* key, summary, doc;`,
// `static double stiffness_modulus(const Material&)` and the force, energy and stiffness-bound
// members the kernels call (see LinearContactLaw).
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "agglo/bond_laws.hpp"
#include "agglo/contact_law.hpp"
#include "agglo/material.hpp"

namespace agglo {

using ContactLaw = std::variant<LinearContactLaw, HertzMindlinContactLaw>;

// The law of a material's contact model.
ContactLaw make_contact_law(const Material& m);
std::vector<LawEntry> contact_law_entries();
std::optional<ContactModel> contact_model_from_key(std::string_view key);
// The modulus that sets the contact stiffness of the material's law (Pa).
double contact_stiffness_modulus(const Material& m);

}  // namespace agglo
