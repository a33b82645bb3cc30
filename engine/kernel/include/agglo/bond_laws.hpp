#pragma once
// The catalogue of bond laws: the one list from which the kernel's dispatch (Simulation holds a
// BondLaw and visits it), the key-to-law map of `[material.bond] model` and the table of laws
// in the docs (`agglo laws --markdown`) derive. Adding a law: its header (the law, its
// parameters, its per-bond state; see bond_law.hpp), one entry here, a page in docs/models/ and
// its tests; the conformance tests of tests/test_bond_laws.cpp run for every entry.
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "agglo/flat_joint.hpp"
#include "agglo/material.hpp"
#include "agglo/parallel_bond.hpp"

namespace agglo {

using BondLaw = std::variant<ParallelBondModel, FlatJointModel>;

// The law of a material (bond_model(m.bond)); throws InputError for a model with no entry.
BondLaw make_bond_law(const Material& m);

struct LawEntry {
  std::string key, summary, doc;
};
// One entry per law, in catalogue order.
std::vector<LawEntry> bond_law_entries();

std::string to_string(BondModel model);
// The model a key names, or nullopt for a key of no law.
std::optional<BondModel> bond_model_from_key(std::string_view key);

}  // namespace agglo
