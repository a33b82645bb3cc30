#pragma once
// A run's summary.json read back by the CLI (the campaign's table and figures, the campaign's
// rerun test, agglo validate's child runs), with a JSON parser (nlohmann-json): keys at any
// depth, escapes and key order are the parser's business, not a text search's.
#include <filesystem>
#include <map>
#include <string>

namespace agglo {

struct SummaryFile {
  bool found = false;     // the file exists
  bool parsed = false;    // it is a JSON object (a run killed while writing leaves none: it writes atomically)
  std::string status;     // "running", "completed", "failed"; "" when absent
  std::string error;      // a failed run's error
  std::string config_hash;
  // The top-level scalars as summary.json writes them (numbers in shortest round-trip form, as
  // the engine's writer gives them), for tables.
  std::map<std::string, std::string> fields;
  // Every number, by key: the top-level ones, then those of nested objects under their own key
  // where the top level has none (a lab test's values, the specimen report's).
  std::map<std::string, double> numbers;

  [[nodiscard]] bool completed() const { return status == "completed"; }
  // The field's text, "" when absent.
  [[nodiscard]] std::string field(const std::string& key) const;
  // The number, NaN when absent or not a number.
  [[nodiscard]] double number(const std::string& key) const;
};

SummaryFile read_summary_file(const std::filesystem::path& path);

}  // namespace agglo
