#pragma once
// The units of the CSV tables agglo writes, outside the tables (so any CSV reader still reads
// them): beside each X.csv a sidecar X.units.json, {"table": "X.csv", "units": {column: unit}} in
// the columns' order. Units are SI as in summary.json's `units` ("1" for counts and ratios);
// "" for a column of text or true/false; "row" where the row's own `unit` column gives it (a
// difference of whichever quantity the row compares).
#include <optional>
#include <string>

namespace agglo {

// The unit of `column` in the table named `table` (a file name such as "conditions.csv"); none for
// a column it does not know (the tests check that every table agglo writes is known).
std::optional<std::string> csv_column_unit(const std::string& table, const std::string& column);

// The sidecar's path for a table: X.csv -> X.units.json.
std::string csv_units_path(const std::string& csv_path);

// Writes the table at `path` atomically, then its sidecar (a column without a known unit is null).
void write_csv_with_units(const std::string& path, const std::string& text);

}  // namespace agglo
