#include "agglo/csv_units.hpp"

#include <filesystem>
#include <limits>
#include <sstream>
#include <string_view>
#include <utility>

#include "agglo/json.hpp"

namespace agglo {

namespace {

bool ends_with(std::string_view s, std::string_view tail) {
  return s.size() >= tail.size() && s.substr(s.size() - tail.size()) == tail;
}

// Columns of the tables beyond summary.json's keys (fragments, size distributions, lab curves,
// calibration iterations, campaign reports).
constexpr std::pair<std::string_view, std::string_view> column_units[] = {
    {"fragment_id", "1"}, {"parent_fragment", "1"}, {"mass", "kg"}, {"equivalent_diameter", "m"},
    {"centroid_x", "m"}, {"centroid_y", "m"}, {"centroid_z", "m"}, {"velocity_x", "m/s"}, {"velocity_y", "m/s"},
    {"velocity_z", "m/s"}, {"hull_volume", "m^3"}, {"hull_area", "m^2"}, {"hull_sphericity", "1"},
    {"aspect_intermediate", "1"}, {"aspect_short", "1"}, {"time", "s"}, {"frame", "1"}, {"sieve_m", "m"},
    {"retained", "1"}, {"passing", "1"}, {"resolved", ""}, {"strain", "1"}, {"stress", "Pa"},
    {"lateral_strain", "1"}, {"force_bottom", "N"}, {"force_top", "N"}, {"cracks_tensile", "1"},
    {"cracks_shear", "1"}, {"evaluation", "1"}, {"bond_effective_modulus", "Pa"}, {"stiffness_ratio", "1"},
    {"bond_tensile_strength", "Pa"}, {"bond_friction_angle", "degree"}, {"direct_tensile_strength", "Pa"},
    {"seconds", "s"}, {"seed", "1"}, {"replicates", "1"}, {"n", "1"}, {"n_a", "1"}, {"n_b", "1"},
    {"n_coarse", "1"}, {"n_fine", "1"}, {"dof", "1"}, {"replicates_needed", "1"}, {"shapes", "1"},
    {"spearman_rho", "1"}, {"resolution", "1"}, {"resolution_coarse", "1"}, {"resolution_fine", "1"}, {"fragments", "1"},
    {"size", "m"},
};

constexpr std::string_view text_columns[] = {"case", "status", "shape", "mode", "kind", "quantity",
                                                           "comparison", "shape_a", "mode_a", "shape_b", "mode_b",
                                                           "paired", "converged", "unit", "fragments_file"};

std::optional<std::string> known(std::string_view column) {
  for (const auto& [name, unit] : column_units)
    if (column == name) return std::string(unit);
  for (const auto& name : text_columns)
    if (column == name) return std::string();
  if (const char* unit = summary_unit(std::string(column))) return std::string(unit);
  return std::nullopt;
}

}  // namespace

std::optional<std::string> csv_column_unit(const std::string& table, const std::string& column) {
  const std::string file = std::filesystem::path(table).filename().string();
  // a difference, an interval or a value of the row's quantity: its unit is the row's `unit`
  if (file == "comparisons.csv" || file == "resolution.csv")
    for (const char* c : {"difference", "ci95_low", "ci95_high", "change", "value_coarse", "value_fine"})
      if (column == c) return std::string("row");
  if (file == "correlations.csv" && (column == "ci95_low" || column == "ci95_high")) return std::string("1");
  // a condition's statistics carry their quantity's unit; Q_n counts replicates
  if (ends_with(column, "_n")) return std::string("1");
  for (const char* stat : {"_mean", "_std", "_sem", "_ci95_low", "_ci95_high"})
    if (ends_with(column, stat)) return known(column.substr(0, column.size() - std::string_view(stat).size()));
  // stress_strain.csv: the curve's time and forces; fragment_sizes.csv: passing_0.5D fractions
  if (column.rfind("passing_", 0) == 0) return std::string("1");
  return known(column);
}

std::string csv_units_path(const std::string& csv_path) {
  std::filesystem::path p(csv_path);
  p.replace_extension(".units.json");
  return p.string();
}

void write_csv_with_units(const std::string& path, const std::string& text) {
  write_file_atomically(path, text);
  std::istringstream in(text);
  std::string header;
  while (std::getline(in, header) && !header.empty() && header[0] == '#') {
  }
  JsonObject units;
  std::stringstream cells(header);
  std::string column;
  while (std::getline(cells, column, ',')) {
    if (const auto unit = csv_column_unit(path, column)) units.set(column, *unit);
    else units.set(column, std::numeric_limits<double>::quiet_NaN());  // null: not known
  }
  write_file_atomically(csv_units_path(path),
                        JsonObject()
                                .set("table", std::filesystem::path(path).filename().string())
                                .set("units", units)
                                .str(2) +
                            "\n");
}

}  // namespace agglo
