#include "agglo/bond_laws.hpp"

#include "agglo/contact_laws.hpp"

#include <utility>

#include "agglo/types.hpp"

namespace agglo {

namespace {

template <class T>
struct LawTag {
  using type = T;
};

// Calls f(LawTag<Law>{}) for every alternative of the catalogue Laws (BondLaw, ContactLaw), in order.
template <class Laws, class F, std::size_t... I>
void for_each_law(F&& f, std::index_sequence<I...>) {
  (f(LawTag<std::variant_alternative_t<I, Laws>>{}), ...);
}
template <class Laws = BondLaw, class F>
void for_each_law(F&& f) {
  for_each_law<Laws>(std::forward<F>(f), std::make_index_sequence<std::variant_size_v<Laws>>{});
}

template <class Laws, class Model>
Laws make_law(const Material& m, Model model, const char* what) {
  std::optional<Laws> law;
  for_each_law<Laws>([&](auto tag) {
    using Law = typename decltype(tag)::type;
    if (!law && Law::model == model) law.emplace(std::in_place_type<Law>, m);
  });
  if (!law) throw InputError(std::string("material: ") + what + " has no law in the catalogue");
  return std::move(*law);
}

template <class Laws>
std::vector<LawEntry> entries() {
  std::vector<LawEntry> out;
  for_each_law<Laws>([&](auto tag) {
    using Law = typename decltype(tag)::type;
    out.push_back({Law::key, Law::summary, Law::doc});
  });
  return out;
}

template <class Laws, class Model>
std::optional<Model> model_from_key(std::string_view key) {
  std::optional<Model> model;
  for_each_law<Laws>([&](auto tag) {
    using Law = typename decltype(tag)::type;
    if (key == Law::key) model = Law::model;
  });
  return model;
}

template <class Laws, class Model>
std::string key_of(Model model) {
  std::string key;
  for_each_law<Laws>([&](auto tag) {
    using Law = typename decltype(tag)::type;
    if (Law::model == model) key = Law::key;
  });
  return key;
}

}  // namespace

BondLaw make_bond_law(const Material& m) { return make_law<BondLaw>(m, bond_model(m.bond), "bond.model"); }
std::vector<LawEntry> bond_law_entries() { return entries<BondLaw>(); }
std::string to_string(BondModel model) { return key_of<BondLaw>(model); }
std::optional<BondModel> bond_model_from_key(std::string_view key) { return model_from_key<BondLaw, BondModel>(key); }

ContactLaw make_contact_law(const Material& m) { return make_law<ContactLaw>(m, m.contact.model, "contact.model"); }
std::vector<LawEntry> contact_law_entries() { return entries<ContactLaw>(); }
std::string to_string(ContactModel model) { return key_of<ContactLaw>(model); }
std::optional<ContactModel> contact_model_from_key(std::string_view key) {
  return model_from_key<ContactLaw, ContactModel>(key);
}
double contact_stiffness_modulus(const Material& m) {
  return std::visit([&](const auto& law) { return std::decay_t<decltype(law)>::stiffness_modulus(m); }, make_contact_law(m));
}

}  // namespace agglo
