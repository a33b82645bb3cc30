#include "keys.hpp"

#include <charconv>
#include <cmath>
#include <ostream>
#include <string>

#include "agglo/bond_laws.hpp"
#include "agglo/case_config.hpp"
#include "agglo/contact_laws.hpp"
#include "agglo/material.hpp"

namespace agglo {

namespace {

// A default as the docs write it: shortest round-trip digits, scientific below 1e-3 and from
// 1e5 on (2.3e9, 1e-4), a plain number otherwise (1540, 0.29).
std::string doc_number(double v) {
  char buf[64];
  const bool scientific = v != 0.0 && (std::abs(v) < 1e-3 || std::abs(v) >= 1e5);
  const auto r = std::to_chars(buf, buf + sizeof buf, v, scientific ? std::chars_format::scientific : std::chars_format::fixed);
  std::string s(buf, r.ptr);
  if (scientific) {  // 2.3e+09 -> 2.3e9, 1e-04 -> 1e-4
    const auto e = s.find('e');
    std::string mantissa = s.substr(0, e), exponent = s.substr(e + 1);
    const bool negative = exponent[0] == '-';
    exponent = exponent.substr(exponent[0] == '-' || exponent[0] == '+' ? 1 : 0);
    while (exponent.size() > 1 && exponent[0] == '0') exponent.erase(0, 1);
    s = mantissa + "e" + (negative ? "-" : "") + exponent;
  }
  return s;
}

std::string doc_default(const MaterialParameter& p, const Material& m) {
  switch (p.kind) {
    case ParameterKind::number:
      return p.optional && !is_set(p.get_number(m)) ? p.unset_means : doc_number(p.get_number(m));
    case ParameterKind::integer: return std::to_string(static_cast<long long>(p.get_number(m)));
    case ParameterKind::boolean: return p.get_number(m) != 0.0 ? "true" : "false";
    case ParameterKind::choice: return "`\"" + p.get_choice(m) + "\"`";
  }
  return "";
}

}  // namespace

void print_case_keys(std::ostream& out) {
  for (const std::string& k : accepted_case_keys()) out << k << "\n";
}

void print_material_markdown(std::ostream& out) {
  const Material defaults;
  bool first = true;
  for (const MaterialTable& t : material_tables()) {
    if (!first) out << "\n";
    first = false;
    const std::string name = t.prefix.empty() ? "material" : "material." + t.prefix;
    out << (t.prefix.empty() ? "## " : "### ") << "`[" << name << "]`" << (t.heading.empty() ? "" : " — " + t.heading) << "\n";
    out << "| key | default | unit | meaning |\n|---|---|---|---|\n";
    if (t.prefix.empty())
      out << "| `file` | none | path | material TOML to start from (same `[material]` tables), e.g. "
             "`configs/materials/coal.toml`; the case's own `[material...]` keys override it |\n";
    for (const MaterialParameter& p : material_parameters()) {
      const auto dot = p.key.rfind('.');
      if ((dot == std::string::npos ? std::string() : p.key.substr(0, dot)) != t.prefix) continue;
      out << "| `" << p.key.substr(dot == std::string::npos ? 0 : dot + 1) << "` | " << doc_default(p, defaults) << " | "
          << p.unit << " | " << p.description << " |\n";
    }
    if (t.prefix == "bond" || t.prefix == "contact") {
      const bool bond = t.prefix == "bond";
      out << "\nThe " << t.prefix << " laws of the catalogue (`model`; engine/kernel/include/agglo/" << t.prefix
          << "_laws.hpp):\n\n| `model` | law | page |\n|---|---|---|\n";
      for (const LawEntry& e : bond ? bond_law_entries() : contact_law_entries()) {
        const std::string page = e.doc.substr(e.doc.find('/') + 1);  // docs/models/x.md -> models/x.md
        out << "| `" << e.key << "` | " << e.summary << " | [" << page << "](" << page << ") |\n";
      }
    }
  }
}

}  // namespace agglo
