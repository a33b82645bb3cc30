#pragma once
// A small ordered JSON object writer for summaries (numbers at round-trip precision).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace agglo {

class JsonObject {
 public:
  JsonObject& set(const std::string& key, double v);
  JsonObject& set(const std::string& key, std::int64_t v);
  JsonObject& set(const std::string& key, std::uint64_t v);
  JsonObject& set(const std::string& key, int v) { return set(key, static_cast<std::int64_t>(v)); }
  JsonObject& set(const std::string& key, const std::string& v);
  JsonObject& set(const std::string& key, const char* v) { return set(key, std::string(v)); }
  JsonObject& set(const std::string& key, bool v);
  JsonObject& set(const std::string& key, const JsonObject& v);
  JsonObject& set(const std::string& key, const std::vector<double>& v);      // an array of numbers
  JsonObject& set(const std::string& key, const std::vector<JsonObject>& v);  // an array of objects
  JsonObject& set(const std::string& key, const std::vector<std::string>& v);  // an array of strings
  [[nodiscard]] std::string str(int indent = 0) const;

 private:
  std::vector<std::pair<std::string, std::string>> items_;  // key, encoded value
};

std::string json_escape(const std::string& s);

// The units of summary.json's numeric keys (impact and laboratory runs), SI: "1" for counts and
// ratios. Written as the summary's "units" object, so a reader needs no documentation.
JsonObject summary_units();
// The unit of one of summary.json's numeric keys; null for a key it does not list.
const char* summary_unit(const std::string& key);

// Shortest decimal text that reads back as exactly `v` (std::to_chars).
std::string format_double(double v);

// Writes `text` to `path` through a temporary file and a rename, so a reader never sees a
// half-written file.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace agglo
