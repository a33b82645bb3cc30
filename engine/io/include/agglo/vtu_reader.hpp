#pragma once
// Reads back the frames agglo writes (VTK XML unstructured grids with UInt64 headers, arrays
// inline in base64, or appended raw bytes in frames of earlier versions; see vtk_frames.hpp): the
// array names, types and bytes. Not a general VTK reader: other programs' files go through VTK.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "agglo/types.hpp"

namespace agglo {

struct VtuArray {
  std::string type;  // Float64, Int64, UInt8
  int components = 1;
  std::vector<char> bytes;
  [[nodiscard]] std::vector<double> as_double() const;
  [[nodiscard]] std::vector<std::int64_t> as_int() const;
};

struct VtuFrame {
  std::size_t points = 0, cells = 0;
  std::map<std::string, VtuArray> point_data, cell_data;
  VtuArray points_array, connectivity, offsets, types;
};

// Throws InputError when the file is missing or not one of agglo's frames.
VtuFrame read_vtu(const std::string& path);

// The (time, file) entries of a .pvd collection.
std::vector<std::pair<double, std::string>> read_pvd(const std::string& path);

}  // namespace agglo
