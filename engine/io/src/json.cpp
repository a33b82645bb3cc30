#include "agglo/json.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "agglo/output_error.hpp"
#include "agglo/types.hpp"

namespace agglo {

namespace {
// Length of the valid UTF-8 sequence at s[i] (1 to 4), or 0 when the bytes there are not one
// (overlong forms, surrogates and code points past U+10FFFF included).
std::size_t utf8_sequence(const std::string& s, std::size_t i) {
  const auto at = [&](std::size_t k) { return k < s.size() ? static_cast<unsigned char>(s[k]) : 0u; };
  const unsigned c = at(i);
  if (c < 0x80) return 1;
  const auto cont = [&](std::size_t k) { return (at(k) & 0xC0u) == 0x80u; };
  if (c >= 0xC2 && c <= 0xDF) return cont(i + 1) ? 2 : 0;
  if (c >= 0xE0 && c <= 0xEF) {
    const unsigned c1 = at(i + 1);
    if ((c == 0xE0 && c1 < 0xA0) || (c == 0xED && c1 > 0x9F)) return 0;
    return cont(i + 1) && cont(i + 2) ? 3 : 0;
  }
  if (c >= 0xF0 && c <= 0xF4) {
    const unsigned c1 = at(i + 1);
    if ((c == 0xF0 && c1 < 0x90) || (c == 0xF4 && c1 > 0x8F)) return 0;
    return cont(i + 1) && cont(i + 2) && cont(i + 3) ? 4 : 0;
  }
  return 0;
}
}  // namespace

// Text from users' files reaches summaries (an error naming a CSV cell): bytes that are not
// UTF-8 become U+FFFD, so the JSON stays valid UTF-8 for every reader.
std::string json_escape(const std::string& s) {
  std::string out = "\"";
  for (std::size_t i = 0; i < s.size();) {
    const char ch = s[i];
    const std::size_t len = utf8_sequence(s, i);
    if (len == 0) {
      out += "\xEF\xBF\xBD";
      ++i;
      continue;
    }
    if (len > 1) {
      out.append(s, i, len);
      i += len;
      continue;
    }
    ++i;
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(ch)));
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

namespace {
const std::pair<const char*, const char*> summary_unit_table[] = {
      {"velocity", "m/s"}, {"angle", "degree"}, {"sphericity", "1"}, {"particles", "1"}, {"bonds_initial", "1"}, {"bonds_broken", "1"},
      {"bonds_broken_tensile", "1"}, {"bonds_broken_shear", "1"}, {"damage_ratio", "1"}, {"max_wall_force", "N"}, {"max_wall_force_tangential", "N"},
      {"time_of_max_wall_force", "s"}, {"steps", "1"}, {"time_step", "s"}, {"critical_time_step", "s"},
      {"simulated_time", "s"}, {"threads", "1"}, {"wall_clock_seconds", "s"}, {"loop_seconds", "s"},
      {"particle_steps_per_second", "1/s"}, {"phase_seconds", "s"}, {"fragment_count", "1"}, {"debris_count", "1"},
      {"largest_fragment_mass_fraction", "1"}, {"d10", "m"}, {"d50", "m"}, {"d90", "m"}, {"t10", "1"},
      {"original_diameter", "m"}, {"resolution_limit", "m"}, {"rosin_rammler_x63", "m"}, {"rosin_rammler_n", "1"}, {"gates_gaudin_schuhmann_k", "m"}, {"gates_gaudin_schuhmann_m", "1"},
      {"specific_impact_energy", "J/kg"}, {"mean_coordination", "1"}, {"images", "1"},
      {"render_seconds", "s"}, {"render_wait_seconds", "s"}, {"energy_balance_error", "1"}, {"ucs", "Pa"},
      {"youngs_modulus", "Pa"}, {"poisson_ratio", "1"}, {"tensile_strength", "Pa"}, {"peak_stress", "Pa"},
      {"peak_strain", "1"}, {"peak_force", "N"}, {"diameter", "m"}, {"thickness", "m"}, {"height", "m"},
      {"grip_fraction", "1"}, {"initial_platen_separation", "m"}, {"strain_rate", "1/s"}, {"platen_speed", "m/s"},
      {"local_damping", "1"}, {"peak_cracks", "1"}, {"peak_cracks_near_platens", "1"}, {"samples", "1"},
      {"packed_particles", "1"}, {"packing_porosity", "1"}, {"carved_particles", "1"}, {"floaters_removed", "1"},
      {"mean_overlap", "1"}, {"locked_in_radius_factor", "1"}, {"porosity", "1"}, {"isotropic_stress", "Pa"},
      {"floaters_grown", "1"}, {"particles_lost", "1"}, {"solid_fraction", "1"}, {"contact_coordination", "1"},
      {"bonded_coordination", "1"}, {"bond_effective_tensile_strength", "Pa"}, {"initial", "1"}, {"broken_tensile", "1"}, {"broken_shear", "1"}, {"unbalanced_force_ratio", "1"}, {"kinetic_energy", "J"}, {"launched_mass_fraction", "1"}, {"bonds_intact_at_launch", "1"}, {"cumulative_bonds_broken", "1"}, {"cumulative_damage_ratio", "1"}, {"breakage", "1"}, {"largest_fragment_of_original", "1"}, {"settle_steps", "1"}, {"settle_bonds_broken", "1"}, {"impact", "1"}, {"impacts_done", "1"}, {"final_largest_fragment_of_original", "1"}, {"peak_rss_bytes", "B"}};
}  // namespace

JsonObject summary_units() {
  JsonObject o;
  for (const auto& [key, unit] : summary_unit_table) o.set(key, unit);
  return o;
}

const char* summary_unit(const std::string& key) {
  for (const auto& [name, unit] : summary_unit_table)
    if (key == name) return unit;
  return nullptr;
}

std::string format_double(double v) {
  char buf[40];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

JsonObject& JsonObject::set(const std::string& key, double v) {
  if (!std::isfinite(v)) {
    items_.emplace_back(key, "null");
  } else {
    items_.emplace_back(key, format_double(v));
  }
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, std::int64_t v) {
  items_.emplace_back(key, std::to_string(v));
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, std::uint64_t v) {
  items_.emplace_back(key, std::to_string(v));
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const std::string& v) {
  items_.emplace_back(key, json_escape(v));
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, bool v) {
  items_.emplace_back(key, v ? "true" : "false");
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const JsonObject& v) {
  items_.emplace_back(key, v.str(1));
  return *this;
}

JsonObject& JsonObject::set(const std::string& key, const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + (std::isfinite(v[k]) ? format_double(v[k]) : "null");
  items_.emplace_back(key, out + "]");
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const std::vector<std::string>& v) {
  std::string out = "[";
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (k) out += ", ";
    out += json_escape(v[k]);
  }
  items_.emplace_back(key, out + "]");
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const std::vector<JsonObject>& v) {
  std::string out = "[";
  for (std::size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + v[k].str(1);
  items_.emplace_back(key, out + "]");
  return *this;
}

std::string JsonObject::str(int indent) const {
  const std::string pad(static_cast<std::size_t>(2 * (indent + 1)), ' ');
  const std::string close(static_cast<std::size_t>(2 * indent), ' ');
  std::string out = "{\n";
  for (std::size_t k = 0; k < items_.size(); ++k) {
    out += pad + json_escape(items_[k].first) + ": " + items_[k].second;
    out += k + 1 < items_.size() ? ",\n" : "\n";
  }
  return out + close + "}";
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw_io_error("cannot create", tmp);
    out << text;
    out.flush();
    if (!out) throw_io_error("cannot write", tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw OutputError("cannot rename " + tmp + " to " + path + ": " + ec.message());
}

}  // namespace agglo
