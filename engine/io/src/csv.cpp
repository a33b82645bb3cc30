#include "agglo/csv.hpp"

#include <fstream>

#include "agglo/types.hpp"

namespace agglo {

namespace {

// Splits one line; `columns` gets the 1-based column where each field starts.
void split_line(const std::string& line, CsvLine& out, const std::string& where) {
  std::string cur;
  bool quoted = false;
  int start = 1;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    const char ch = i < line.size() ? line[i] : ',';
    if (quoted) {
      if (i == line.size()) throw InputError(where + ":" + std::to_string(out.number) + ":" + std::to_string(start) + ": unterminated quote");
      if (ch == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        cur += ch;
      }
    } else if (ch == '"' && cur.find_first_not_of(" \t") == std::string::npos) {
      quoted = true;
      cur.clear();
    } else if (ch == ',') {
      const auto b = cur.find_first_not_of(" \t");
      const auto e = cur.find_last_not_of(" \t");
      out.cells.push_back(b == std::string::npos ? "" : cur.substr(b, e - b + 1));
      out.columns.push_back(start);
      cur.clear();
      start = static_cast<int>(i) + 2;
    } else {
      cur += ch;
    }
  }
}

}  // namespace

CsvReader::CsvReader(std::istream& in, std::string where) : in_(in), where_(std::move(where)) {}

CsvReader::CsvReader(const std::string& path, std::string where) : file_(path), in_(file_), where_(std::move(where)) {
  if (!file_) throw InputError(where_ + ": cannot be opened");
}

bool CsvReader::next(CsvLine& out) {
  while (std::getline(in_, line_)) {
    ++number_;
    // every CSV Excel writes starts with a UTF-8 byte-order mark
    if (number_ == 1 && line_.rfind("\xEF\xBB\xBF", 0) == 0) line_.erase(0, 3);
    if (!line_.empty() && line_.back() == '\r') line_.pop_back();
    const auto first = line_.find_first_not_of(" \t");
    if (first == std::string::npos || line_[first] == '#') continue;  // blank or comment
    out.number = number_;
    out.cells.clear();
    out.columns.clear();
    split_line(line_, out, where_);
    return true;
  }
  return false;
}

}  // namespace agglo
