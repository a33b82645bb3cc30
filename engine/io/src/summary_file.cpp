#include "agglo/summary_file.hpp"

#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "agglo/json.hpp"

namespace agglo {

namespace {

std::string scalar_text(const nlohmann::ordered_json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_integer()) return v.dump();
  if (v.is_number_float()) return format_double(v.get<double>());  // the writer's own form
  return "";
}

void collect_numbers(const nlohmann::ordered_json& object, std::map<std::string, double>& out, bool top) {
  for (const auto& [key, value] : object.items()) {
    if (value.is_number() && (top || !out.count(key))) out[key] = value.get<double>();
  }
  for (const auto& [key, value] : object.items())
    if (value.is_object()) collect_numbers(value, out, false);
}

}  // namespace

std::string SummaryFile::field(const std::string& key) const {
  const auto it = fields.find(key);
  return it == fields.end() ? std::string() : it->second;
}

double SummaryFile::number(const std::string& key) const {
  const auto it = numbers.find(key);
  return it == numbers.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

SummaryFile read_summary_file(const std::filesystem::path& path) {
  SummaryFile s;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return s;
  s.found = true;
  std::ifstream in(path);
  const nlohmann::ordered_json j = nlohmann::ordered_json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return s;
  s.parsed = true;
  for (const auto& [key, value] : j.items())
    if (value.is_primitive() && !value.is_null()) s.fields[key] = scalar_text(value);
  s.status = s.field("status");
  s.error = s.field("error");
  s.config_hash = s.field("config_hash");
  collect_numbers(j, s.numbers, true);
  return s;
}

}  // namespace agglo
