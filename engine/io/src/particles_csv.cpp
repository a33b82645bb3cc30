#include "agglo/particles_csv.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "agglo/cell_grid.hpp"
#include "agglo/csv.hpp"

namespace agglo {

namespace {

// A field as an error message shows it: at most 40 characters, control bytes (a NUL) as '?'.
std::string shown(const std::string& cell) {
  std::string out;
  for (char ch : cell.substr(0, 40)) out += static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f ? '?' : ch;
  return cell.size() > 40 ? out + "... (" + std::to_string(cell.size()) + " characters)" : out;
}

}  // namespace

Particles read_particles_csv(const std::string& path, double density) {
  CsvReader csv(path, "particle file " + path);
  CsvLine line;
  if (!csv.next(line)) throw InputError("particle file " + path + ": empty, expected a header x,y,z,radius");
  const std::vector<std::string> header = line.cells;
  std::size_t line_no = line.number;
  static constexpr std::array<const char*, 10> names = {"x", "y", "z", "radius", "vx", "vy", "vz", "wx", "wy", "wz"};
  std::array<int, 10> column;
  column.fill(-1);
  for (std::size_t c = 0; c < header.size(); ++c) {
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (header[c] == names[k]) {
        if (column[k] >= 0)
          throw InputError("particle file " + path + ":" + std::to_string(line_no) + ": column '" + header[c] + "' appears twice");
        column[k] = static_cast<int>(c);
      }
    }
  }
  for (std::size_t k = 0; k < 4; ++k)
    if (column[k] < 0)
      throw InputError("particle file " + path + ":" + std::to_string(line_no) + ": header lacks column '" + names[k] +
                       "' (need x,y,z,radius; optional vx,vy,vz,wx,wy,wz)");

  Particles p;
  while (csv.next(line)) {
    line_no = line.number;
    const std::vector<std::string>& cells = line.cells;
    if (cells.size() != header.size()) {
      std::ostringstream s;
      s << "particle file " << path << ":" << line_no << ": " << cells.size() << " columns, header has " << header.size();
      throw InputError(s.str());
    }
    std::array<double, 10> value{};
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (column[k] < 0) continue;
      const std::string& cell = cells[static_cast<std::size_t>(column[k])];
      double v = 0.0;
      const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (ec != std::errc() || ptr != cell.data() + cell.size() || !std::isfinite(v)) {
        std::ostringstream s;
        s << "particle file " << path << ":" << line_no << ", column " << column[k] + 1 << " (" << names[k]
          << "): '" << shown(cell) << "' is not a finite number";
        throw InputError(s.str());
      }
      value[k] = v;
    }
    if (!(value[3] > 0.0)) {
      std::ostringstream s;
      s.precision(17);
      s << "particle file " << path << ":" << line_no << ", column " << column[3] + 1 << " (radius): " << value[3]
        << " is not a positive radius";
      throw InputError(s.str());
    }
    p.add({value[0], value[1], value[2]}, value[3], density, {value[4], value[5], value[6]},
          {value[7], value[8], value[9]});
  }
  if (p.size() == 0) throw InputError("particle file " + path + ": no particles after the header");
  return p;
}

void check_overlaps(const Particles& p, double tolerance, const std::string& source) {
  double max_radius = 0.0;
  for (double r : p.radius) max_radius = std::max(max_radius, r);
  detail::CellGrid grid;
  grid.build(p.position, 2.0 * max_radius);
  for (std::size_t ii = 0; ii < p.size(); ++ii) {
    const auto i = static_cast<Index>(ii);
    grid.for_each_candidate(i, [&](Index j) {
      const double overlap = p.radius[i] + p.radius[j] - (p.position[j] - p.position[i]).norm();
      const double rmin = std::min(p.radius[i], p.radius[j]);
      if (overlap > tolerance * rmin) {
        std::ostringstream s;
        s.precision(4);
        s << source << ": particles " << i + 1 << " and " << j + 1 << " (data rows) overlap by " << overlap
          << " m = " << overlap / rmin << " of the smaller radius, above the tolerance " << tolerance;
        throw InputError(s.str());
      }
    });
  }
}

void write_particles_csv(const std::string& path, const Particles& p) {
  const std::string tmp = path + ".tmp";
  {
    std::FILE* f = std::fopen(tmp.c_str(), "w");
    if (!f) throw InputError("cannot write " + tmp);
    std::fputs("x,y,z,radius,vx,vy,vz,wx,wy,wz\n", f);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec3& x = p.position[i];
      const Vec3& v = p.velocity[i];
      const Vec3& w = p.angular_velocity[i];
      std::fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", x.x(), x.y(), x.z(),
                   p.radius[i], v.x(), v.y(), v.z(), w.x(), w.y(), w.z());
    }
    if (std::fclose(f) != 0) throw InputError("cannot write " + tmp);
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace agglo
