#include "agglo/case_config.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <algorithm>
#include <optional>
#include <set>
#include <fstream>
#include <iterator>
#include <sstream>

#include <toml++/toml.h>

#include "agglo/agglomerate_file.hpp"
#include "agglo/bond_laws.hpp"
#include "agglo/json.hpp"
#include "agglo/material.hpp"
#include "agglo/specimen.hpp"
#include "agglo/types.hpp"

namespace agglo {

namespace fs = std::filesystem;

namespace {

std::string where(const std::string& file, const toml::node& n, const std::string& key) {
  const auto& src = n.source();
  std::ostringstream s;
  if (src.begin.line == 0)
    s << "--set " << key;
  else
    s << file << ":" << src.begin.line << ":" << src.begin.column << ": key '" << key << "'";
  return s.str();
}

using Range = ParameterRange;  // the ranges of material.hpp, for every key

// A TOML integer or float as a double: toml++'s value<double>() is empty for an integer that a
// double cannot hold exactly (2^53 + 1, 2^63 - 1), which threw "bad optional access".
double as_number(const toml::node& n) {
  if (n.is_integer()) return static_cast<double>(*n.value<std::int64_t>());
  return *n.value<double>();
}

class Reader {
 public:
  Reader(const toml::table& root, std::string file) : root_(root), file_(std::move(file)) {}

  const toml::node* find(const std::string& dotted) const { return root_.at_path(dotted).node(); }

  void number(const std::string& key, double& out, Range range = Range::any) {
    known_.insert(key);
    const toml::node* n = find(key);
    if (!n) return;
    if (!(n->is_integer() || n->is_floating_point()))
      throw InputError(where(file_, *n, key) + " must be a number, got " + type_name(*n));
    const double v = as_number(*n);
    check_range(*n, key, v, range);
    out = v;
  }

  void integer(const std::string& key, std::int64_t& out, std::int64_t lo = INT64_MIN, std::int64_t hi = INT64_MAX) {
    known_.insert(key);
    const toml::node* n = find(key);
    if (!n) return;
    if (!n->is_integer()) throw InputError(where(file_, *n, key) + " must be an integer, got " + type_name(*n));
    const std::int64_t v = n->value<std::int64_t>().value();
    if (v < lo || v > hi)
      throw InputError(where(file_, *n, key) + " = " + std::to_string(v) + " out of range (expected " +
                       std::to_string(lo) + " to " + std::to_string(hi) + ")");
    out = v;
  }

  void boolean(const std::string& key, bool& out) {
    known_.insert(key);
    const toml::node* n = find(key);
    if (!n) return;
    if (!n->is_boolean()) throw InputError(where(file_, *n, key) + " must be true or false, got " + type_name(*n));
    out = n->value<bool>().value();
  }

  // A string, or one of `choices` when given.
  bool string(const std::string& key, std::string& out, const std::vector<std::string>& choices = {}) {
    known_.insert(key);
    const toml::node* n = find(key);
    if (!n) return false;
    if (!n->is_string()) throw InputError(where(file_, *n, key) + " must be a string, got " + type_name(*n));
    const std::string v = n->value<std::string>().value();
    if (!choices.empty() && std::find(choices.begin(), choices.end(), v) == choices.end()) {
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : "|") + c;
      throw InputError(where(file_, *n, key) + " = \"" + v + "\" is not one of " + list);
    }
    out = v;
    return true;
  }

  // "auto" or a positive number of seconds; auto is stored as 0.
  void auto_or_number(const std::string& key, double& out) {
    known_.insert(key);
    const toml::node* n = find(key);
    if (!n) return;
    if (n->is_string()) {
      if (n->value<std::string>().value() != "auto")
        throw InputError(where(file_, *n, key) + " must be \"auto\" or a positive number");
      out = 0.0;
      return;
    }
    number(key, out, Range::positive);
  }

  void vector3(const std::string& key, std::array<double, 3>& out) {
    known_.insert(key);
    const toml::node* n = find(key);
    if (!n) return;
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3)
      throw InputError(where(file_, *n, key) + " must be an array of three numbers, got " + type_name(*n));
    std::array<double, 3> v{};
    for (std::size_t k = 0; k < 3; ++k) {
      const toml::node& e = *a->get(k);
      if (!(e.is_integer() || e.is_floating_point()))
        throw InputError(where(file_, *n, key) + " must be an array of three numbers");
      v[k] = as_number(e);
      check_range(*n, key, v[k], Range::any);
    }
    out = v;
  }

  void mark_known(const std::string& key) { known_.insert(key); }
  [[nodiscard]] const std::set<std::string>& known() const { return known_; }
  [[nodiscard]] const toml::node* node(const std::string& key) const { return find(key); }
  [[nodiscard]] std::string location(const toml::node& n, const std::string& key) const { return where(file_, n, key); }

  // Throws for the first key in the file that no reader asked for.
  void reject_unknown() const { walk(root_, ""); }

 private:
  static std::string type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::string: return "a string";
      case toml::node_type::integer: return "an integer";
      case toml::node_type::floating_point: return "a float";
      case toml::node_type::boolean: return "a boolean";
      case toml::node_type::table: return "a table";
      case toml::node_type::array: return "an array";
      default: return "a date or time";
    }
  }

  void check_range(const toml::node& n, const std::string& key, double v, Range range) const {
    std::string expected;
    if (!in_range(v, range, &expected)) {
      std::ostringstream s;
      s.precision(17);
      s << where(file_, n, key) << " = " << v << " is out of range (must be " << expected << ")";
      throw InputError(s.str());
    }
  }

  void walk(const toml::table& t, const std::string& prefix) const {
    for (const auto& [k, v] : t) {
      const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (known_.count(key)) continue;
      if (const auto* sub = v.as_table()) {
        // a table no reader knows is unknown too, empty or not ([bogus] alone is a typo)
        if (sub->empty() && !known_prefix(key))
          throw InputError(where(file_, v, key) + " is not a known table (see docs/config.md)");
        walk(*sub, key);
        continue;
      }
      throw InputError(where(file_, v, key) + " is not a known key (see docs/config.md)");
    }
  }

  // Whether some known key lies in table `prefix`.
  [[nodiscard]] bool known_prefix(const std::string& prefix) const {
    const std::string p = prefix + ".";
    const auto it = known_.lower_bound(p);
    return it != known_.end() && it->compare(0, p.size(), p) == 0;
  }

  const toml::table& root_;
  std::string file_;
  std::set<std::string> known_;
};

void require_regular_file(const std::string& path, const std::string& where_it_is_named) {
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (!fs::exists(status)) throw InputError(where_it_is_named + ": file " + path + " does not exist");
  if (!fs::is_regular_file(status))
    throw InputError(where_it_is_named + ": " + path + " is not a regular file (a folder or a device)");
}

// toml++ parses dotted keys and nested arrays recursively: tens of thousands of parts overflow
// the stack. Keys and nesting are capped before parsing (nothing in agglo nests past 4).
constexpr std::size_t max_key_parts = 32, max_nesting = 32, max_key_length = 1024;

void check_depth(const std::string& text, const std::string& path) {
  std::size_t line = 1, column = 0, dots = 0, depth = 0, key_chars = 0;
  bool in_value = false, in_string = false, in_comment = false, escaped = false;
  char quote = 0;
  auto fail = [&](const std::string& what) {
    throw InputError(path + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + what);
  };
  for (char ch : text) {
    ++column;
    if (ch == '\n') {
      ++line;
      column = 0;
      in_comment = false;
      if (!in_string && depth == 0) in_value = false, dots = 0, key_chars = 0;
      continue;
    }
    if (in_comment) continue;
    if (in_string) {
      if (escaped) escaped = false;
      else if (ch == '\\' && quote == '"') escaped = true;
      else if (ch == quote) in_string = false;
      continue;
    }
    if (ch == '"' || ch == '\'') {
      in_string = true;
      quote = ch;
      continue;
    }
    if (ch == '#') {
      in_comment = true;
      continue;
    }
    if (!in_value) {
      if (ch == '=') {
        in_value = true;
        continue;
      }
      if (ch == '.' && ++dots >= max_key_parts)  // n dots: n + 1 parts
        fail("a key with more than " + std::to_string(max_key_parts) + " dotted parts");
      if (++key_chars > max_key_length) fail("a key longer than " + std::to_string(max_key_length) + " characters");
      continue;
    }
    if (ch == '[' || ch == '{') {
      if (++depth > max_nesting) fail("arrays or tables nested deeper than " + std::to_string(max_nesting));
    } else if ((ch == ']' || ch == '}') && depth > 0) {
      --depth;
    }
  }
}

toml::table parse_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot be opened");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Excel and Notepad write a UTF-8 byte-order mark; TOML allows it, the key reader need not see it
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
  check_depth(text, path);
  try {
    return toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << path << ":" << e.source().begin.line << ":" << e.source().begin.column << ": " << e.description();
    throw InputError(s.str());
  }
}

// The material's keys, as material_parameters() declares them, and the checks that hold for
// configs only (a density typed in g/cm^3, an installation gap that bonds far neighbours).
void read_material(Reader& r, Material& m) {
  for (const MaterialParameter& p : material_parameters()) {
    const std::string key = "material." + p.key;
    switch (p.kind) {
      case ParameterKind::number: {
        double v = p.get_number(m);
        r.number(key, v, p.range);
        p.set_number(m, v);
        break;
      }
      case ParameterKind::integer: {
        auto v = static_cast<std::int64_t>(p.get_number(m));
        r.integer(key, v, p.min, p.max);
        p.set_number(m, static_cast<double>(v));
        break;
      }
      case ParameterKind::boolean: {
        bool v = p.get_number(m) != 0.0;
        r.boolean(key, v);
        p.set_number(m, v ? 1.0 : 0.0);
        break;
      }
      case ParameterKind::choice: {
        std::string v;
        if (r.string(key, v, p.choices)) p.set_choice(m, v);
        break;
      }
    }
  }
  if (const toml::node* n = r.node("material.density");
      n && !(m.density >= min_solid_density && m.density <= max_solid_density)) {
    std::ostringstream s;
    s.precision(17);
    s << r.location(*n, "material.density") << " = " << m.density << " kg/m^3 is outside the range of real solids ("
      << min_solid_density << " to " << max_solid_density
      << " kg/m^3): the density is in kg/m^3, 1000 times the value in g/cm^3";
    throw InputError(s.str());
  }
  if (const toml::node* n = r.node("material.bond.installation_gap"); n && m.bond.installation_gap > max_installation_gap)
    throw InputError(r.location(*n, "material.bond.installation_gap") + " = " + format_double(m.bond.installation_gap) +
                     " m is beyond " + format_double(max_installation_gap) +
                     " m: a gap that wide bonds particles that are far apart (it is a gap between surfaces, not a distance between centres)");
  if (const toml::node* n = r.node("material.bond.installation_gap_ratio"); n && m.bond.installation_gap_ratio > 1.0)
    throw InputError(r.location(*n, "material.bond.installation_gap_ratio") + " = " +
                     format_double(m.bond.installation_gap_ratio) +
                     " is beyond 1: a gap wider than the smaller radius bonds particles that are far apart");
}

// Inserts `key = value` (value in TOML syntax, or a bare string) into the tree.
void apply_override(toml::table& root, const std::string& key, const std::string& value) {
  check_depth(key + " = " + value, "--set " + key.substr(0, 64));
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error&) {
    parsed = toml::table{{"v", value}};
  }
  toml::table* t = &root;
  std::size_t pos = 0;
  for (;;) {
    const auto dot = key.find('.', pos);
    const std::string part = key.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos);
    if (part.empty()) throw InputError("--set " + key + ": empty key part");
    if (dot == std::string::npos) {
      // re-create the value without a source region, so errors about it say "--set"
      const toml::node& v = *parsed.get("v");
      if (v.is_integer())
        t->insert_or_assign(part, *v.value<std::int64_t>());
      else if (v.is_floating_point())
        t->insert_or_assign(part, *v.value<double>());
      else if (v.is_boolean())
        t->insert_or_assign(part, *v.value<bool>());
      else if (v.is_string())
        t->insert_or_assign(part, *v.value<std::string>());
      else
        throw InputError("--set " + key + "=" + value + ": only numbers, booleans and strings can be set");
      return;
    }
    auto [it, inserted] = t->insert(part, toml::table{});
    (void)inserted;
    t = it->second.as_table();
    if (!t) throw InputError("--set " + key + ": '" + part + "' is not a table");
    pos = dot + 1;
  }
}

std::string fmt(double v) {
  std::string s = format_double(v);
  // keep TOML floats floats
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

}  // namespace

std::string to_string(TestKind k) {
  switch (k) {
    case TestKind::uniaxial: return "uniaxial";
    case TestKind::brazilian: return "brazilian";
    case TestKind::tension: return "tension";
    default: return "impact";
  }
}

namespace {
std::string resolved_rest(const CaseConfig& c, const std::string& head);
}  // namespace

std::string config_hash(const CaseConfig& c) {
  // the parameters only: comment lines (the source path, provenance) and the output folder do
  // not change the run
  std::uint64_t h = 14695981039346656037ull;
  std::istringstream text(resolved_toml(c));
  std::string line;
  while (std::getline(text, line)) {
    if (!line.empty() && line[0] == '#') continue;
    if (line.rfind("dir = ", 0) == 0) continue;  // where the outputs go does not change them
    if (line.rfind("checkpoint_", 0) == 0 || line.rfind("final_checkpoint", 0) == 0) continue;  // nor do checkpoints
    for (const char ch : line + "\n") {
      h ^= static_cast<unsigned char>(ch);
      h *= 1099511628211ull;
    }
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string restart_hash(const CaseConfig& c) {
  CaseConfig d = c;
  d.impact.duration = 0.0;
  d.limits = LimitsConfig{};
  return config_hash(d);
}

namespace {

// The case in `root` (read from `path`); `keys`, when given, receives every key the reader knows.
CaseConfig read_case_root(const toml::table& root, const std::string& path, std::set<std::string>* keys) {
  CaseConfig c;
  c.source = path;
  const fs::path base = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base / p).lexically_normal().string(); };

  Reader r(root, path);
  std::string material_file;
  if (r.string("material.file", material_file)) {
    c.material_file = resolve(material_file);
    require_regular_file(c.material_file, r.location(*r.node("material.file"), "material.file"));
    toml::table mroot = parse_file(c.material_file);
    Reader mr(mroot, c.material_file);
    read_material(mr, c.material);
    mr.reject_unknown();
  }
  read_material(r, c.material);

  auto& s = c.specimen;
  if (!r.string("specimen.shape", s.shape,
                {"particles", "sphere", "tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron", "cylinder",
                 "disc"}))
    throw InputError(path + ": [specimen] shape is required (particles|sphere|tetrahedron|cube|octahedron|dodecahedron|icosahedron|cylinder|disc)");
  {
    const bool round = s.shape == "cylinder" || s.shape == "disc";
    const std::string shape_at = r.location(*r.node("specimen.shape"), "specimen.shape");
    r.number("specimen.diameter", s.diameter, Range::positive);
    r.number("specimen.height", s.height, Range::positive);
    r.number("specimen.thickness", s.thickness, Range::positive);
    for (const char* key : {"specimen.diameter", "specimen.height", "specimen.thickness"}) {
      const toml::node* n = r.node(key);
      if (!n) continue;
      const bool applies = round && (std::string(key) == "specimen.diameter" ||
                                     (s.shape == "cylinder") == (std::string(key) == "specimen.height"));
      if (!applies)
        throw InputError(r.location(*n, key) + " does not apply to shape = \"" + s.shape + "\" (" +
                         (std::string(key) == "specimen.height" ? "cylinder" : std::string(key) == "specimen.thickness" ? "disc" : "cylinder and disc") +
                         " only)");
    }
    if (round && s.diameter <= 0.0)
      throw InputError(shape_at + " = \"" + s.shape + "\" needs [specimen] diameter (m); key 'specimen.diameter' is missing");
    if (s.shape == "cylinder" && s.height <= 0.0) s.height = 2.0 * s.diameter;
    if (s.shape == "disc" && s.thickness <= 0.0) s.thickness = 0.5 * s.diameter;
  }
  std::string file;
  if (r.string("specimen.file", file)) {
    s.file = resolve(file);
    require_regular_file(s.file, r.location(*r.node("specimen.file"), "specimen.file"));
  }
  if (s.shape == "particles" && s.file.empty())
    throw InputError(path + ": [specimen] shape = \"particles\" needs file = \"PATH.csv\"");
  r.number("specimen.equivalent_diameter", s.equivalent_diameter, Range::positive);
  r.number("specimen.radius_min", s.radius_min, Range::positive);
  r.number("specimen.radius_max", s.radius_max, Range::positive);
  r.integer("specimen.seed", s.seed);
  r.number("specimen.overlap_tolerance", s.overlap_tolerance, Range::non_negative);
  r.number("specimen.porosity", s.porosity, Range::unit_interval);
  if (const toml::node* n = r.node("specimen.porosity"); n && !(s.porosity > 0.3 && s.porosity < 0.9))
    throw InputError(r.location(*n, "specimen.porosity") + " = " + std::to_string(s.porosity) +
                     " is out of range (a random packing reaches 0.3 < porosity < 0.9)");
  // a sphere among equal spheres touches at most 12; polydisperse ones a few more
  r.integer("specimen.min_neighbours", s.min_neighbours, 0, 20);
  r.number("specimen.locked_in_overlap", s.locked_in_overlap, Range::non_negative);
  if (const toml::node* n = r.node("specimen.locked_in_overlap"); n && s.locked_in_overlap >= 0.01)
    throw InputError(r.location(*n, "specimen.locked_in_overlap") + " = " + format_double(s.locked_in_overlap) +
                     " is above the packing's own overlaps (about 2e-3): use a value below 0.01, or 0 for the packing as it is");
  if (s.min_neighbours < 0) throw InputError(path + ": [specimen] min_neighbours must be >= 0");
  if (r.string("specimen.genesis", s.genesis) && s.genesis != "relaxed" && s.genesis != "isotropic_stress")
    throw InputError(r.location(*r.node("specimen.genesis"), "specimen.genesis") + " = \"" + s.genesis +
                     "\" is not one of relaxed|isotropic_stress");
  r.number("specimen.isotropic_stress", s.isotropic_stress, Range::positive);
  r.number("specimen.min_solid_fraction", s.min_solid_fraction, Range::unit_interval);
  r.number("specimen.min_coordination", s.min_coordination, Range::non_negative);
  std::string cache;
  if (r.string("specimen.cache", cache)) s.cache = cache.empty() ? std::string() : resolve(cache);  // "" = no cache
  if (s.radius_max < s.radius_min) {
    std::ostringstream m;
    m << path << ": [specimen] radius_max = " << s.radius_max << " is below radius_min = " << s.radius_min;
    throw InputError(m.str());
  }

  auto& im = c.impact;
  r.string("impact.mode", im.mode, {"face", "edge", "vertex"});
  r.number("impact.velocity", im.velocity, Range::non_negative);
  if (const toml::node* n = r.node("impact.velocity"); n && im.velocity > max_speed)
    throw InputError(r.location(*n, "impact.velocity") + " = " + format_double(im.velocity) + " m/s is beyond " +
                     format_double(max_speed) + " m/s");
  r.number("impact.angle", im.angle, Range::angle_0_90);
  r.number("impact.gap", im.gap, Range::non_negative);
  if (const toml::node* n = r.node("impact.gap"); n && im.gap > max_coordinate)
    throw InputError(r.location(*n, "impact.gap") + " = " + format_double(im.gap) + " m is beyond " +
                     format_double(max_coordinate) + " m (positions that far lose the precision of the contacts)");
  r.boolean("impact.wall", im.wall);
  r.number("impact.duration", im.duration, Range::positive);
  r.vector3("impact.rotation_axis", im.rotation_axis);
  if (std::hypot(im.rotation_axis[0], im.rotation_axis[1], im.rotation_axis[2]) == 0.0)
    throw InputError(path + ": [impact] rotation_axis must not be zero");
  r.number("impact.rotation_angle", im.rotation_angle);
  if (const toml::node* n = r.node("impact.rotation_angle"); n && !(std::abs(im.rotation_angle) <= 360.0))
    throw InputError(r.location(*n, "impact.rotation_angle") + " = " + format_double(im.rotation_angle) +
                     " degrees is out of range (must be in [-360, 360])");
  r.boolean("impact.random_orientation", im.random_orientation);
  r.boolean("impact.settle", im.settle);
  r.number("impact.settle_ratio", im.settle_ratio, Range::positive);
  r.integer("impact.settle_steps", im.settle_steps, 1, 100000000);
  r.integer("impact.impacts", im.impacts, 1, 1000);
  r.string("impact.relaunch_orientation", im.relaunch_orientation, {"random", "kept"});

  auto& t = c.test;
  std::string kind;
  if (r.string("test.kind", kind, {"impact", "uniaxial", "brazilian", "tension"}))
    t.kind = kind == "uniaxial"    ? TestKind::uniaxial
             : kind == "brazilian" ? TestKind::brazilian
             : kind == "tension"   ? TestKind::tension
                                   : TestKind::impact;
  r.number("test.strain_rate", t.strain_rate, Range::positive);
  r.number("test.stop_fraction", t.stop_fraction, Range::unit_interval);
  r.number("test.stop_window", t.stop_window, Range::non_negative);
  if (t.stop_window < 0.0) t.stop_window = t.kind == TestKind::brazilian ? 0.5 : 0.0;
  r.number("test.max_strain", t.max_strain, Range::positive);
  if (t.max_strain >= 0.5) throw InputError(r.location(*r.node("test.max_strain"), "test.max_strain") + " must be below 0.5");
  r.number("test.local_damping", t.local_damping);
  if (const toml::node* n = r.node("test.local_damping"); n && !(t.local_damping < 1.0))
    throw InputError(r.location(*n, "test.local_damping") + " must be below 1 (a negative value keeps the material's)");
  r.number("test.strain_interval", t.strain_interval, Range::positive);
  r.number("test.fit_low", t.fit_low, Range::unit_interval);
  r.number("test.fit_high", t.fit_high, Range::unit_open_closed);
  if (!(t.fit_low < t.fit_high)) throw InputError(path + ": [test] fit_low must be below fit_high");
  r.string("test.platen", t.platen, {"flat", "curved"});
  r.number("test.jaw_radius_ratio", t.jaw_radius_ratio, Range::positive);
  if (const toml::node* n = r.node("test.jaw_radius_ratio"); n && !(t.jaw_radius_ratio > 1.0))
    throw InputError(r.location(*n, "test.jaw_radius_ratio") + " must be above 1 (the disc must fit the jaw)");
  r.number("test.grip_fraction", t.grip_fraction, Range::positive);
  if (const toml::node* n = r.node("test.grip_fraction"); n && !(t.grip_fraction < 0.4))
    throw InputError(r.location(*n, "test.grip_fraction") + " must be below 0.4 (the grips must leave a free length)");
  if (t.platen == "curved" && t.kind != TestKind::brazilian)
    throw InputError(r.location(*r.node("test.platen"), "test.platen") +
                     " = \"curved\" (ISRM jaws) needs [test] kind = \"brazilian\"");
  if (t.kind != TestKind::impact) {
    const std::string need = t.kind == TestKind::brazilian ? "disc" : "cylinder";
    if (s.shape != need)
      throw InputError(r.location(*r.node("test.kind"), "test.kind") + " = \"" + kind + "\" needs [specimen] shape = \"" +
                       need + "\" (got \"" + s.shape + "\")");
  }

  r.auto_or_number("time.step", c.time.step);
  r.number("time.safety", c.time.safety, Range::positive);
  r.auto_or_number("time.runaway_speed", c.time.runaway_speed);
  if (c.time.safety > 1.0) {
    std::ostringstream m;
    m << path << ": [time] safety = " << c.time.safety << " is above 1 (the critical step itself)";
    throw InputError(m.str());
  }

  auto& o = c.output;
  o.dir = "outputs/" + fs::path(path).stem().string();  // default: under the working directory
  std::string dir;
  if (r.string("output.dir", dir)) o.dir = resolve(dir);
  r.number("output.frame_interval", o.frame_interval, Range::positive);
  r.number("output.series_interval", o.series_interval, Range::non_negative);
  r.boolean("output.render", o.render);
  r.number("output.image_interval", o.image_interval, Range::non_negative);
  r.string("output.colouring", o.colouring, {"fragment", "speed", "broken_bonds", "cutaway"});
  r.string("output.camera", o.camera, {"oblique", "side"});
  r.string("output.background", o.background, {"dark", "light"});
  r.boolean("output.scale_bar", o.scale_bar);
  r.integer("output.image_width", o.image_width, 16, 16384);
  r.integer("output.image_height", o.image_height, 16, 16384);
  r.boolean("output.movie", o.movie);
  r.number("output.checkpoint_interval", o.checkpoint_interval, Range::non_negative);
  r.integer("output.checkpoint_keep", o.checkpoint_keep, 1, 1000);
  r.boolean("output.final_checkpoint", o.final_checkpoint);
  r.number("limits.particles", c.limits.particles, Range::positive);
  r.number("limits.steps", c.limits.steps, Range::positive);
  if (const toml::node* n = r.node("limits.steps"); n && c.limits.steps > 9007199254740992.0)
    throw InputError(r.location(*n, "limits.steps") + " = " + format_double(c.limits.steps) +
                     " is above 2^53, where a step count stops being exact");
  r.number("limits.frames", c.limits.frames, Range::positive);
  r.reject_unknown();
  validate(c.material);
  if (keys) *keys = r.known();
  return c;
}

}  // namespace

CaseConfig read_case_config(const std::string& path,
                            const std::vector<std::pair<std::string, std::string>>& overrides) {
  toml::table root = parse_file(path);
  for (const auto& [k, v] : overrides) apply_override(root, k, v);
  return read_case_root(root, path, nullptr);
}

std::vector<std::string> accepted_case_keys() {
  // every reader call names its key whether the key is given or not, so the smallest case
  // (a shape) lists them all
  const toml::table root{{"specimen", toml::table{{"shape", "sphere"}}}};
  std::set<std::string> keys;
  read_case_root(root, "(accepted keys)", &keys);
  return {keys.begin(), keys.end()};
}

namespace {

// The [set] table of a campaign or a calibration: dotted keys and TOML values, as --set takes.
std::vector<std::pair<std::string, std::string>> read_set_table(const toml::table& root, const std::string& path) {
  std::vector<std::pair<std::string, std::string>> out;
  if (const toml::table* set = root.get_as<toml::table>("set")) {
    for (const auto& [k, v] : *set) {
      std::ostringstream value;
      if (v.is_string()) value << *v.value<std::string>();
      else if (v.is_boolean()) value << (*v.value<bool>() ? "true" : "false");
      else if (v.is_integer()) value << *v.value<std::int64_t>();
      else if (v.is_floating_point()) value << format_double(as_number(v));
      else throw InputError(where(path, v, "set." + std::string(k.str())) + " must be a number, boolean or string");
      out.emplace_back(std::string(k.str()), value.str());
    }
  }
  return out;
}

}  // namespace

// A non-empty array of integers at `key` (seeds), or nothing when the key is absent.
std::optional<std::vector<std::int64_t>> integer_array(Reader& r, const std::string& key) {
  r.mark_known(key);
  const toml::node* n = r.node(key);
  if (!n) return std::nullopt;
  if (!n->as_array() || n->as_array()->empty()) throw InputError(r.location(*n, key) + " must be a non-empty array of integers");
  std::vector<std::int64_t> out;
  for (const auto& e : *n->as_array()) {
    if (!e.is_integer()) throw InputError(r.location(*n, key) + " must hold integers");
    out.push_back(*e.value<std::int64_t>());
  }
  return out;
}

CampaignConfig read_campaign_config(const std::string& path) {
  CampaignConfig c;
  c.source = path;
  const toml::table root = parse_file(path);
  const fs::path base_dir = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base_dir / p).lexically_normal().string(); };
  Reader r(root, path);
  std::string base;
  if (!r.string("campaign.base", base)) throw InputError(path + ": [campaign] base (the case to sweep) is required");
  c.base = resolve(base);
  require_regular_file(c.base, r.location(*r.node("campaign.base"), "campaign.base"));
  c.out = "outputs/" + fs::path(path).stem().string();
  std::string out;
  if (r.string("campaign.out", out)) c.out = resolve(out);
  auto strings = [&](const std::string& key, std::vector<std::string>& v, const std::vector<std::string>& allowed) {
    r.mark_known(key);
    const toml::node* n = r.node(key);
    if (!n) throw InputError(path + ": [campaign] " + key.substr(9) + " is required");
    const toml::array* a = n->as_array();
    if (!a || a->empty()) throw InputError(r.location(*n, key) + " must be a non-empty array of strings");
    for (const auto& e : *a) {
      if (!e.is_string()) throw InputError(r.location(*n, key) + " must be an array of strings");
      const std::string s = *e.value<std::string>();
      if (std::find(allowed.begin(), allowed.end(), s) == allowed.end())
        throw InputError(r.location(*n, key) + ": \"" + s + "\" is not a known value");
      v.push_back(s);
    }
  };
  strings("campaign.shapes", c.shapes, {"sphere", "tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron"});
  strings("campaign.modes", c.modes, {"face", "edge", "vertex"});
  r.mark_known("campaign.velocities");
  const toml::node* vn = r.node("campaign.velocities");
  if (!vn || !vn->as_array() || vn->as_array()->empty())
    throw InputError(path + ": [campaign] velocities must be a non-empty array of numbers (m/s)");
  for (const auto& e : *vn->as_array()) {
    if (!(e.is_integer() || e.is_floating_point()) || !(as_number(e) >= 0.0))
      throw InputError(r.location(*vn, "campaign.velocities") + " must hold numbers >= 0 (m/s)");
    c.velocities.push_back(as_number(e));
  }
  // an optional axis of numbers, each checked, none twice
  auto numbers = [&](const std::string& key, std::vector<double>& v, double low, double high, bool low_open,
                     bool high_open, const char* range) {
    r.mark_known(key);
    const toml::node* n = r.node(key);
    if (!n) return;
    if (!n->as_array() || n->as_array()->empty()) throw InputError(r.location(*n, key) + " must be a non-empty array of numbers");
    v.clear();
    for (const auto& e : *n->as_array()) {
      const double x = (e.is_integer() || e.is_floating_point()) ? as_number(e) : std::nan("");
      if (!(low_open ? x > low : x >= low) || !(high_open ? x < high : x <= high))
        throw InputError(r.location(*n, key) + " must hold numbers in " + range);
      if (std::find(v.begin(), v.end(), x) != v.end())
        throw InputError(r.location(*n, key) + ": " + format_double(x) + " is given twice");
      v.push_back(x);
    }
  };
  numbers("campaign.angles", c.angles, 0.0, 90.0, false, true, "[0, 90) (degrees)");
  // finer particles cost the factor^3 in spheres and about the factor again in steps
  numbers("campaign.resolutions", c.resolutions, 0.0, 4.0, true, false, "(0, 4]");
  // the lumps' sizes (Vogel & Peukert's x): the same spheres, more of them in a larger lump
  numbers("campaign.sizes", c.sizes, 0.0, 1.0, true, false, "(0, 1] (m, equivalent diameters)");
  r.boolean("campaign.spin", c.spin);
  if (auto seeds = integer_array(r, "campaign.seeds")) c.seeds = *seeds;
  // replicates = N: shorthand for seeds = [1, ..., N], the replicate set of every condition
  std::int64_t replicates = 0;
  r.integer("campaign.replicates", replicates, 1, 1000);
  if (replicates > 0) {
    if (r.node("campaign.seeds"))
      throw InputError(r.location(*r.node("campaign.replicates"), "campaign.replicates") +
                       ": give the replicates as seeds = [...] or as replicates = N (seeds 1...N), not both");
    c.seeds.clear();
    for (std::int64_t s = 1; s <= replicates; ++s) c.seeds.push_back(s);
  }
  r.integer("campaign.parallel", c.parallel);
  if (c.parallel < 0) throw InputError(path + ": [campaign] parallel must be >= 0");
  r.mark_known("set");
  c.set = read_set_table(root, path);
  r.reject_unknown();
  return c;
}

// [[calibration.targets.impact]]: each a table of its own keys, read (and its unknown keys
// refused) by a reader of its own
void read_impact_targets(Reader& r, CalibrationConfig& c, const std::string& path) {
  const std::string key = "calibration.targets.impact";
  r.mark_known(key);
  const toml::node* n = r.node(key);
  if (!n) return;
  const toml::array* a = n->as_array();
  if (!a || a->empty() || !a->is_array_of_tables())
    throw InputError(r.location(*n, key) + " must be an array of tables ([[calibration.targets.impact]])");
  static const std::vector<std::string> quantities = {"damage_ratio", "mass_fraction_broken", "breakage_probability",
                                                      "t10", "restitution", "max_wall_force"};
  for (const auto& e : *a) {
    const toml::table& t = *e.as_table();
    Reader tr(t, path);
    ImpactTargetConfig target;
    target.where = r.location(e, key);
    if (!tr.string("quantity", target.quantity, quantities))
      throw InputError(target.where + ": quantity is required (" + "damage_ratio|mass_fraction_broken|"
                       "breakage_probability|t10|restitution|max_wall_force)");
    tr.number("value", target.value, Range::non_negative);
    if (!tr.node("value")) throw InputError(target.where + ": value (the measured " + target.quantity + ") is required");
    tr.number("uncertainty", target.uncertainty, Range::non_negative);
    tr.number("tolerance", target.tolerance, Range::non_negative);
    tr.string("shape", target.shape, shape_names());
    tr.string("mode", target.mode, {"face", "edge", "vertex"});
    tr.number("velocity", target.velocity, Range::positive);
    tr.number("equivalent_diameter", target.equivalent_diameter, Range::positive);
    const bool fraction = target.quantity != "max_wall_force" && target.quantity != "restitution";
    if (fraction && target.value > 1.0)
      throw InputError(tr.location(*tr.node("value"), "value") + " = " + format_double(target.value) + ": a " +
                       target.quantity + " lies in [0, 1]");
    if (target.quantity == "restitution" && target.value >= 1.0)
      throw InputError(tr.location(*tr.node("value"), "value") + " = " + format_double(target.value) +
                       ": a coefficient of restitution lies in [0, 1)");
    tr.reject_unknown();
    c.impact_targets.push_back(target);
  }
}

CalibrationConfig read_calibration_config(const std::string& path) {
  CalibrationConfig c;
  c.source = path;
  const toml::table root = parse_file(path);
  const fs::path base_dir = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base_dir / p).lexically_normal().string(); };
  Reader r(root, path);
  std::string file;
  if (!r.string("calibration.uniaxial", file))
    throw InputError(path + ": [calibration] uniaxial (the uniaxial case to fit) is required");
  c.uniaxial = resolve(file);
  require_regular_file(c.uniaxial, r.location(*r.node("calibration.uniaxial"), "calibration.uniaxial"));
  if (r.string("calibration.brazilian", file)) {
    c.brazilian = resolve(file);
    require_regular_file(c.brazilian, r.location(*r.node("calibration.brazilian"), "calibration.brazilian"));
  }
  if (r.string("calibration.tension", file)) {
    c.tension = resolve(file);
    require_regular_file(c.tension, r.location(*r.node("calibration.tension"), "calibration.tension"));
  }
  c.out = "outputs/" + fs::path(path).stem().string();
  std::string out;
  if (r.string("calibration.out", out)) c.out = resolve(out);
  if (auto seeds = integer_array(r, "calibration.seeds")) c.seeds = *seeds;
  r.integer("calibration.iterations", c.iterations);
  if (c.iterations < 0) throw InputError(path + ": [calibration] iterations must be >= 0");
  r.integer("calibration.parallel", c.parallel);
  if (c.parallel < 0) throw InputError(path + ": [calibration] parallel must be >= 0");
  auto required = [&](const std::string& key, double& v) {
    r.number(key, v, Range::positive);
    if (!r.node(key)) throw InputError(path + ": [calibration.targets] " + key.substr(20) + " is required");
  };
  required("calibration.targets.youngs_modulus", c.youngs_modulus);
  required("calibration.targets.poisson_ratio", c.poisson_ratio);
  required("calibration.targets.ucs", c.ucs);
  r.number("calibration.targets.tensile_strength", c.tensile_strength, Range::positive);
  r.number("calibration.targets.direct_tensile_strength", c.direct_tensile_strength, Range::positive);
  if (c.direct_tensile_strength > 0.0 && c.tension.empty())
    throw InputError(r.location(*r.node("calibration.targets.direct_tensile_strength"),
                                "calibration.targets.direct_tensile_strength") +
                     ": a direct tensile strength target needs [calibration] tension = \"CASE.toml\" (a direct tension case)");
  if (c.poisson_ratio >= 0.5)
    throw InputError(r.location(*r.node("calibration.targets.poisson_ratio"), "calibration.targets.poisson_ratio") +
                     " must be below 0.5");
  r.number("calibration.tolerance.youngs_modulus", c.tolerance_youngs_modulus, Range::positive);
  r.number("calibration.tolerance.poisson_ratio", c.tolerance_poisson_ratio, Range::positive);
  r.number("calibration.tolerance.ucs", c.tolerance_ucs, Range::positive);
  r.number("calibration.tolerance.direct_tensile_strength", c.tolerance_direct_tensile_strength, Range::positive);
  r.number("calibration.uncertainty.ucs", c.uncertainty_ucs, Range::non_negative);
  r.number("calibration.start.effective_modulus", c.start_modulus, Range::positive);
  r.number("calibration.start.stiffness_ratio", c.start_stiffness_ratio, Range::positive);
  r.number("calibration.start.tensile_strength", c.start_strength, Range::positive);
  r.number("calibration.bounds.stiffness_ratio_min", c.stiffness_ratio_min, Range::positive);
  r.number("calibration.bounds.stiffness_ratio_max", c.stiffness_ratio_max, Range::positive);
  if (!(c.stiffness_ratio_min < c.stiffness_ratio_max))
    throw InputError(path + ": [calibration.bounds] stiffness_ratio_min must be below stiffness_ratio_max");
  r.number("calibration.bounds.friction_angle_min", c.friction_angle_min, Range::positive);
  r.number("calibration.bounds.friction_angle_max", c.friction_angle_max, Range::positive);
  if (!(c.friction_angle_min < c.friction_angle_max && c.friction_angle_max < 90.0))
    throw InputError(path + ": [calibration.bounds] friction_angle_min (" + format_double(c.friction_angle_min) +
                     ") must be below friction_angle_max (" + format_double(c.friction_angle_max) + "), and that below 90 degrees");
  r.boolean("calibration.check_own_packings", c.check_own_packings);
  r.mark_known("calibration.poisson_sweep");
  if (const toml::node* n = r.node("calibration.poisson_sweep")) {
    c.poisson_sweep.clear();
    if (!n->as_array()) throw InputError(r.location(*n, "calibration.poisson_sweep") + " must be an array of numbers");
    for (const auto& e : *n->as_array()) {
      if (!(e.is_integer() || e.is_floating_point()) || !(as_number(e) > 0.0))
        throw InputError(r.location(*n, "calibration.poisson_sweep") + " must hold stiffness ratios > 0");
      c.poisson_sweep.push_back(as_number(e));
    }
  }
  // the second step: impact targets and the impact case they are measured on
  read_impact_targets(r, c, path);
  if (r.string("calibration.impact.case", file)) {
    c.impact_case = resolve(file);
    require_regular_file(c.impact_case, r.location(*r.node("calibration.impact.case"), "calibration.impact.case"));
  }
  if (auto seeds = integer_array(r, "calibration.impact.seeds")) c.impact_seeds = *seeds;
  if (c.impact_seeds.size() < 2)
    throw InputError(path + ": [calibration.impact] seeds must name two packings or more (an ensemble has a spread)");
  r.integer("calibration.impact.iterations", c.impact_iterations, 0, 100);
  r.mark_known("calibration.impact.unknowns");
  if (const toml::node* n = r.node("calibration.impact.unknowns")) {
    static const std::vector<std::string> names = {"strength_cv", "viscous_ratio", "bond_viscous_ratio"};
    const toml::array* a = n->as_array();
    if (!a || a->empty()) throw InputError(r.location(*n, "calibration.impact.unknowns") + " must be a non-empty array of names");
    for (const auto& e : *a) {
      const auto v = e.value<std::string>();
      if (!v || std::find(names.begin(), names.end(), *v) == names.end())
        throw InputError(r.location(e, "calibration.impact.unknowns") + " must hold strength_cv, viscous_ratio or bond_viscous_ratio");
      if (std::find(c.impact_unknowns.begin(), c.impact_unknowns.end(), *v) != c.impact_unknowns.end())
        throw InputError(r.location(e, "calibration.impact.unknowns") + ": " + *v + " is named twice");
      c.impact_unknowns.push_back(*v);
    }
  }
  if (!c.impact_targets.empty() && c.impact_case.empty())
    throw InputError(c.impact_targets.front().where + ": impact targets need [calibration.impact] case = \"CASE.toml\" (an impact case)");
  if (c.impact_targets.empty() && (!c.impact_case.empty() || r.node("calibration.impact.unknowns")))
    throw InputError(path + ": [calibration.impact] without [[calibration.targets.impact]]: nothing to fit");
  r.mark_known("set");
  c.set = read_set_table(root, path);
  r.reject_unknown();
  return c;
}

std::string resolved_toml(const CaseConfig& c) {
  std::ostringstream s;
  s << "# Resolved configuration: every parameter used, defaults included (SI units).\n"
    << "# source = " << quoted(c.source) << "\n";
  if (!c.material_file.empty()) s << "# material file = " << quoted(c.material_file) << "\n";
  s << "\n" << material_toml(c.material);
  const auto& sp = c.specimen;
  s << "\n[specimen]\n"
    << "shape = " << quoted(sp.shape) << "\n";
  if (sp.shape == "cylinder" || sp.shape == "disc") s << "diameter = " << fmt(sp.diameter) << "\n";
  if (sp.shape == "cylinder") s << "height = " << fmt(sp.height) << "\n";
  if (sp.shape == "disc") s << "thickness = " << fmt(sp.thickness) << "\n";
  return resolved_rest(c, s.str());
}

std::string material_toml(const Material& m) {
  std::ostringstream out;
  for (const MaterialTable& t : material_tables()) {
    // unset optional keys are left out (and a table with nothing set), so the resolved case
    // reads back the same and the config hash of a case that sets none stays what it was
    std::ostringstream s;
    bool any = false;
    for (const MaterialParameter& p : material_parameters()) {
      const auto dot = p.key.rfind('.');
      if ((dot == std::string::npos ? std::string() : p.key.substr(0, dot)) != t.prefix) continue;
      if (p.kind == ParameterKind::number && p.optional && !is_set(p.get_number(m))) continue;
      any = true;
      s << p.key.substr(dot == std::string::npos ? 0 : dot + 1) << " = ";
      switch (p.kind) {
        case ParameterKind::number: s << fmt(p.get_number(m)); break;
        case ParameterKind::integer: s << static_cast<long long>(p.get_number(m)); break;
        case ParameterKind::boolean: s << (p.get_number(m) != 0.0 ? "true" : "false"); break;
        case ParameterKind::choice: s << quoted(p.get_choice(m)); break;
      }
      s << "\n";
    }
    if (any || t.prefix.empty()) out << (t.prefix.empty() ? "[material]\n" : "\n[material." + t.prefix + "]\n") << s.str();
  }
  return out.str();
}

namespace {

std::string resolved_rest(const CaseConfig& c, const std::string& head) {
  std::ostringstream s;
  s << head;
  const auto& sp = c.specimen;
  if (!sp.file.empty()) s << "file = " << quoted(fs::absolute(sp.file).lexically_normal().string()) << "\n";
  s << "equivalent_diameter = " << fmt(sp.equivalent_diameter) << "\n"
    << "radius_min = " << fmt(sp.radius_min) << "\n"
    << "radius_max = " << fmt(sp.radius_max) << "\n"
    << "seed = " << sp.seed << "\n"
    << "overlap_tolerance = " << fmt(sp.overlap_tolerance) << "\n"
    << "porosity = " << fmt(sp.porosity) << "\n"
    << "min_neighbours = " << sp.min_neighbours << "\n"
    << "locked_in_overlap = " << fmt(sp.locked_in_overlap) << "\n"
    << "genesis = " << quoted(sp.genesis) << "\n"
    << "isotropic_stress = " << fmt(sp.isotropic_stress) << "\n"
    << "min_solid_fraction = " << fmt(sp.min_solid_fraction) << "\n"
    << "min_coordination = " << fmt(sp.min_coordination) << "\n";
  if (!sp.cache.empty()) s << "cache = " << quoted(fs::absolute(sp.cache).lexically_normal().string()) << "\n";
  const auto& im = c.impact;
  s << "\n[impact]\n"
    << "mode = " << quoted(im.mode) << "\n"
    << "velocity = " << fmt(im.velocity) << "\n"
    << "angle = " << fmt(im.angle) << "\n"
    << "gap = " << fmt(im.gap) << "\n"
    << "wall = " << (im.wall ? "true" : "false") << "\n"
    << "duration = " << fmt(im.duration) << "\n"
    << "rotation_axis = [" << fmt(im.rotation_axis[0]) << ", " << fmt(im.rotation_axis[1]) << ", "
    << fmt(im.rotation_axis[2]) << "]\n"
    << "rotation_angle = " << fmt(im.rotation_angle) << "\n"
    << "random_orientation = " << (im.random_orientation ? "true" : "false") << "\n"
    << "settle = " << (im.settle ? "true" : "false") << "\n"
    << "settle_ratio = " << fmt(im.settle_ratio) << "\n"
    << "settle_steps = " << im.settle_steps << "\n"
    << "impacts = " << im.impacts << "\n"
    << "relaunch_orientation = " << quoted(im.relaunch_orientation) << "\n";
  const auto& t = c.test;
  s << "\n[test]\n"
    << "kind = " << quoted(to_string(t.kind)) << "\n"
    << "strain_rate = " << fmt(t.strain_rate) << "\n"
    << "stop_fraction = " << fmt(t.stop_fraction) << "\n"
    << "stop_window = " << fmt(t.stop_window) << "\n"
    << "max_strain = " << fmt(t.max_strain) << "\n"
    << "local_damping = " << fmt(t.local_damping) << "\n"
    << "strain_interval = " << fmt(t.strain_interval) << "\n"
    << "fit_low = " << fmt(t.fit_low) << "\n"
    << "fit_high = " << fmt(t.fit_high) << "\n"
    << "platen = " << quoted(t.platen) << "\n"
    << "jaw_radius_ratio = " << fmt(t.jaw_radius_ratio) << "\n"
    << "grip_fraction = " << fmt(t.grip_fraction) << "\n";
  s << "\n[time]\n";
  if (c.time.step > 0.0)
    s << "step = " << fmt(c.time.step) << "\n";
  else
    s << "step = \"auto\"\n";
  s << "safety = " << fmt(c.time.safety) << "\n";
  if (c.time.runaway_speed > 0.0)
    s << "runaway_speed = " << fmt(c.time.runaway_speed) << "\n";
  else
    s << "runaway_speed = \"auto\"\n";
  const auto& o = c.output;
  s << "\n[output]\n"
    << "dir = " << quoted(fs::absolute(o.dir).lexically_normal().string()) << "\n"
    << "frame_interval = " << fmt(o.frame_interval) << "\n"
    << "series_interval = " << fmt(o.series_interval) << "\n"
    << "render = " << (o.render ? "true" : "false") << "\n"
    << "image_interval = " << fmt(o.image_interval) << "\n"
    << "colouring = " << quoted(o.colouring) << "\n"
    << "camera = " << quoted(o.camera) << "\n"
    << "background = " << quoted(o.background) << "\n"
    << "scale_bar = " << (o.scale_bar ? "true" : "false") << "\n"
    << "image_width = " << o.image_width << "\n"
    << "image_height = " << o.image_height << "\n"
    << "movie = " << (o.movie ? "true" : "false") << "\n";
  // only when set: the resolved configs (and the hashes) of earlier runs stay as they were
  const OutputConfig defaults;
  if (o.checkpoint_interval != defaults.checkpoint_interval)
    s << "checkpoint_interval = " << fmt(o.checkpoint_interval) << "\n";
  if (o.checkpoint_keep != defaults.checkpoint_keep) s << "checkpoint_keep = " << o.checkpoint_keep << "\n";
  if (o.final_checkpoint != defaults.final_checkpoint)
    s << "final_checkpoint = " << (o.final_checkpoint ? "true" : "false") << "\n";
  s << "\n[limits]\n"
    << "particles = " << fmt(c.limits.particles) << "\n"
    << "steps = " << fmt(c.limits.steps) << "\n"
    << "frames = " << fmt(c.limits.frames) << "\n";
  return s.str();
}
}  // namespace

}  // namespace agglo
