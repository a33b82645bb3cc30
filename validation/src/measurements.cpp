#include "agglo/measurements.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "agglo/csv.hpp"
#include "agglo/json.hpp"
#include "agglo/shapes.hpp"
#include "agglo/types.hpp"

namespace agglo {

const std::vector<QuantityInfo>& measured_quantities() {
  static const std::vector<QuantityInfo> q = {
      {"ucs", "ucs", "Pa", "uniaxial"},
      {"youngs_modulus", "youngs_modulus", "Pa", "uniaxial"},
      {"poisson_ratio", "poisson_ratio", "1", "uniaxial", false, 0.5},
      {"tensile_strength", "tensile_strength", "Pa", "brazilian|tension"},
      {"damage_ratio", "damage_ratio", "1", "impact", true, 1.0},
      {"mass_fraction_broken", "mass_fraction_broken", "1", "impact", true, 1.0},
      {"fragment_count", "fragment_count", "1", "impact"},
      {"largest_fragment_fraction", "largest_fragment_mass_fraction", "1", "impact", false, 1.0},
      {"max_wall_force", "max_wall_force", "N", "impact"},
      {"broken", "broken", "1", "impact", true, 1.0},
  };
  return q;
}

bool measured_by(const QuantityInfo& q, const std::string& test) {
  std::size_t from = 0;
  while (from <= q.test.size()) {
    const std::size_t bar = q.test.find('|', from);
    const std::size_t end = bar == std::string::npos ? q.test.size() : bar;
    if (q.test.compare(from, end - from, test) == 0 && end - from == test.size()) return true;
    from = end + 1;
  }
  return false;
}

const QuantityInfo* find_quantity(const std::string& column) {
  for (const auto& q : measured_quantities())
    if (q.column == column) return &q;
  return nullptr;
}

std::string Conditions::key() const {
  std::ostringstream s;
  s << test;
  if (!shape.empty()) s << "_" << shape;
  if (!mode.empty()) s << "_" << mode;
  if (size > 0) s << "_d" << format_double(size);
  if (strain_rate > 0) s << "_r" << format_double(strain_rate);
  if (velocity > 0) s << "_v" << format_double(velocity);
  return s.str();
}

namespace {

bool parse_number(const std::string& s, double& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, v);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(v);
}

const std::set<std::string> condition_columns = {"test", "shape", "mode", "velocity", "size", "strain_rate", "repeat"};
const std::set<std::string> free_columns = {"source", "note", "label", "sample"};
// the engine's six shapes and the laboratory specimens
const std::vector<std::string>& known_shapes() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = shape_names();
    n.insert(n.end(), {"cylinder", "disc"});
    return n;
  }();
  return names;
}

}  // namespace

MeasurementSet parse_measurements(const std::string& text, const std::string& name) {
  MeasurementSet set;
  set.file = name;
  std::istringstream in(text);
  CsvReader csv(in, name);
  CsvLine line;
  int line_no = 0;
  std::vector<std::string> header;
  std::vector<int> header_cols;
  auto at = [&](int col) { return name + ":" + std::to_string(line_no) + ":" + std::to_string(col); };
  while (csv.next(line)) {
    line_no = static_cast<int>(line.number);
    const std::vector<int>& cols = line.columns;
    const std::vector<std::string>& fields = line.cells;
    if (header.empty()) {
      header = fields;
      header_cols = cols;
      std::set<std::string> seen;
      bool has_test = false, has_quantity = false;
      for (std::size_t c = 0; c < header.size(); ++c) {
        const std::string& h = header[c];
        if (!seen.insert(h).second) throw InputError(at(cols[c]) + ": column '" + h + "' appears twice");
        if (h == "test") has_test = true;
        if (find_quantity(h)) {
          has_quantity = true;
          set.quantities.push_back(h);
        } else if (!condition_columns.count(h) && !free_columns.count(h)) {
          std::string known;
          for (const auto& q : measured_quantities()) known += " " + q.column;
          throw InputError(at(cols[c]) + ": unknown column '" + h +
                           "' (conditions: test shape mode velocity size strain_rate repeat; quantities:" + known +
                           "; free text: source note label sample)");
        }
      }
      if (!has_test) throw InputError(at(1) + ": the header has no 'test' column (uniaxial, brazilian, tension or impact)");
      if (!has_quantity) throw InputError(at(1) + ": the header names no measured quantity (e.g. ucs, tensile_strength)");
      continue;
    }
    if (fields.size() != header.size())
      throw InputError(at(cols.empty() ? 1 : cols.back()) + ": " + std::to_string(fields.size()) +
                       " fields, the header has " + std::to_string(header.size()));
    Measurement m;
    m.line = line_no;
    for (std::size_t c = 0; c < header.size(); ++c) {
      const std::string& h = header[c];
      const std::string& f = fields[c];
      if (free_columns.count(h)) continue;
      auto number = [&](double lo_exclusive) {
        double v = 0;
        if (!parse_number(f, v)) throw InputError(at(cols[c]) + ": column '" + h + "': '" + f + "' is not a number");
        if (!(v > lo_exclusive))
          throw InputError(at(cols[c]) + ": column '" + h + "' = " + f + " must be > " + format_double(lo_exclusive));
        return v;
      };
      if (h == "test") {
        if (f != "uniaxial" && f != "brazilian" && f != "tension" && f != "impact")
          throw InputError(at(cols[c]) + ": test '" + f + "' is not one of uniaxial, brazilian, tension, impact");
        m.conditions.test = f;
      } else if (h == "shape") {
        if (!f.empty() && std::find(known_shapes().begin(), known_shapes().end(), f) == known_shapes().end()) {
          std::string list;
          for (const auto& n : known_shapes()) list += (list.empty() ? "" : ", ") + n;
          throw InputError(at(cols[c]) + ": shape '" + f + "' is not one of " + list);
        }
        m.conditions.shape = f;
      } else if (h == "mode") {
        if (!f.empty() && f != "face" && f != "edge" && f != "vertex")
          throw InputError(at(cols[c]) + ": mode '" + f + "' is not one of face, edge, vertex");
        m.conditions.mode = f;
      } else if (f.empty()) {
        continue;  // a condition left to the base case, or a quantity not measured in this row
      } else if (h == "velocity") {
        m.conditions.velocity = number(0.0);
      } else if (h == "size") {
        m.conditions.size = number(0.0);
      } else if (h == "strain_rate") {
        m.conditions.strain_rate = number(0.0);
      } else if (h == "repeat") {
        double v = 0;
        if (!parse_number(f, v) || v != std::floor(v) || v < 0 || v > 1e9)
          throw InputError(at(cols[c]) + ": column 'repeat': '" + f + "' is not a whole number from 0 to 1e9");
        m.repeat = static_cast<long>(v);
      } else {
        const QuantityInfo* q = find_quantity(h);
        double v = 0;
        if (!parse_number(f, v)) throw InputError(at(cols[c]) + ": column '" + h + "': '" + f + "' is not a number");
        if (h == "broken" && v != 0.0 && v != 1.0)
          throw InputError(at(cols[c]) + ": column 'broken' must be 0 or 1, got " + f);
        if (v < 0) throw InputError(at(cols[c]) + ": column '" + h + "' = " + f + " must be >= 0");
        if (!q->absolute && !(v > 0))
          throw InputError(at(cols[c]) + ": column '" + h + "' = " + f +
                           " must be > 0: it is compared by ln(measured / simulated), which a 0 leaves undefined");
        if (v > q->max)
          throw InputError(at(cols[c]) + ": column '" + h + "' = " + f + " is above " + format_double(q->max) +
                           (q->unit == "1" && q->max == 1.0 ? " (a fraction)" : " (not physical)"));
        m.values[h] = v;
      }
    }
    // each quantity must come from the row's test
    for (const auto& [col, v] : m.values) {
      const QuantityInfo* q = find_quantity(col);
      if (!measured_by(*q, m.conditions.test)) {
        int c = 1;
        for (std::size_t k = 0; k < header.size(); ++k)
          if (header[k] == col) c = cols[k];
        throw InputError(at(c) + ": '" + col + "' is measured by a " + q->test + " test (| separates alternatives), this row's test is " +
                         m.conditions.test);
      }
    }
    if (m.values.empty()) throw InputError(at(1) + ": the row holds no measured value");
    if (m.conditions.test != "impact" && m.conditions.velocity > 0)
      throw InputError(at(1) + ": 'velocity' is a condition of impact tests only");
    if (m.conditions.test == "impact" && m.conditions.strain_rate > 0)
      throw InputError(at(1) + ": 'strain_rate' is a condition of laboratory tests only (an impact's is set by velocity)");
    set.rows.push_back(m);
  }
  if (header.empty()) throw InputError(name + ":1:1: empty file (expected a header line)");
  if (set.rows.empty()) throw InputError(name + ":" + std::to_string(line_no) + ":1: no measurement rows");
  return set;
}

MeasurementSet read_measurements(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the measurement file");
  std::stringstream s;
  s << in.rdbuf();
  return parse_measurements(s.str(), path);
}

std::vector<ConditionGroup> group_conditions(const MeasurementSet& m) {
  std::vector<ConditionGroup> groups;
  std::map<std::string, std::size_t> index;
  for (const auto& row : m.rows) {
    const std::string k = row.conditions.key();
    auto it = index.find(k);
    if (it == index.end()) {
      it = index.emplace(k, groups.size()).first;
      groups.push_back({row.conditions, {}, {}});
    }
    ConditionGroup& g = groups[it->second];
    g.rows.push_back(&row);
    for (const auto& [q, v] : row.values) g.values[q].push_back(v);
  }
  return groups;
}

}  // namespace agglo
