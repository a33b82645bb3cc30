#pragma once
// One CSV reader for the tables agglo reads: particle files, measured data, its own
// fragments.csv. RFC 4180 fields (a field in double quotes may hold commas; "" inside is a
// quote) with what spreadsheets and hand-edited files bring: a UTF-8 byte-order mark, CRLF line
// ends, blank lines, '#' comment lines and spaces around fields. Records are read one at a time
// (a particle file of millions of rows is never held as text).
#include <fstream>
#include <istream>
#include <string>
#include <vector>

namespace agglo {

struct CsvLine {
  std::size_t number = 0;          // 1-based line in the file
  std::vector<std::string> cells;  // trimmed of spaces and tabs, quotes removed
  std::vector<int> columns;        // 1-based character column where each cell starts
};

class CsvReader {
 public:
  // Reads `in`; `where` names the source in errors.
  CsvReader(std::istream& in, std::string where);
  // Reads the file at `path`; InputError "WHERE: cannot be opened" when it cannot be read.
  CsvReader(const std::string& path, std::string where);
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  // The next record (blank and comment lines skipped) into `out`; false at the end. Throws
  // InputError "WHERE:LINE:COLUMN: unterminated quote" for a quote left open at a line's end.
  bool next(CsvLine& out);

 private:
  std::ifstream file_;
  std::istream& in_;
  std::string where_;
  std::size_t number_ = 0;
  std::string line_;
};

}  // namespace agglo
