#include "agglo/bond_laws.hpp"

#include <utility>

#include "agglo/types.hpp"

namespace agglo {

namespace {

template <class T>
struct LawTag {
  using type = T;
};

// Calls f(LawTag<Law>{}) for every alternative of BondLaw, in order.
template <class F, std::size_t... I>
void for_each_law(F&& f, std::index_sequence<I...>) {
  (f(LawTag<std::variant_alternative_t<I, BondLaw>>{}), ...);
}
template <class F>
void for_each_law(F&& f) {
  for_each_law(std::forward<F>(f), std::make_index_sequence<std::variant_size_v<BondLaw>>{});
}

}  // namespace

BondLaw make_bond_law(const Material& m) {
  const BondModel model = bond_model(m.bond);
  std::optional<BondLaw> law;
  for_each_law([&](auto tag) {
    using Law = typename decltype(tag)::type;
    if (!law && Law::model == model) law.emplace(std::in_place_type<Law>, m);
  });
  if (!law) throw InputError("material: bond.model has no law in the catalogue (bond_laws.hpp)");
  return std::move(*law);
}

std::vector<LawEntry> bond_law_entries() {
  std::vector<LawEntry> out;
  for_each_law([&](auto tag) {
    using Law = typename decltype(tag)::type;
    out.push_back({Law::key, Law::summary, Law::doc});
  });
  return out;
}

std::string to_string(BondModel model) {
  std::string key;
  for_each_law([&](auto tag) {
    using Law = typename decltype(tag)::type;
    if (Law::model == model) key = Law::key;
  });
  return key;
}

std::optional<BondModel> bond_model_from_key(std::string_view key) {
  std::optional<BondModel> model;
  for_each_law([&](auto tag) {
    using Law = typename decltype(tag)::type;
    if (key == Law::key) model = Law::model;
  });
  return model;
}

}  // namespace agglo
