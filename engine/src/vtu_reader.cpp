#include "agglo/vtu_reader.hpp"

#include <cstring>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>

namespace agglo {

namespace {
std::string attribute(const std::string& tag, const std::string& name) {
  const std::string key = " " + name + "=\"";
  const auto b = tag.find(key);
  if (b == std::string::npos) return "";
  const auto e = tag.find('"', b + key.size());
  return tag.substr(b + key.size(), e - b - key.size());
}
}  // namespace

std::vector<double> VtuArray::as_double() const {
  std::vector<double> out;
  if (type == "Float64") {
    out.resize(bytes.size() / 8);
    std::memcpy(out.data(), bytes.data(), out.size() * 8);
  } else {
    for (auto v : as_int()) out.push_back(static_cast<double>(v));
  }
  return out;
}

std::vector<std::int64_t> VtuArray::as_int() const {
  std::vector<std::int64_t> out;
  if (type == "Int64") {
    out.resize(bytes.size() / 8);
    std::memcpy(out.data(), bytes.data(), out.size() * 8);
  } else if (type == "UInt8") {
    for (char c : bytes) out.push_back(static_cast<unsigned char>(c));
  } else {
    throw InputError("VTU array of type " + type + " is not an integer array");
  }
  return out;
}

VtuFrame read_vtu(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("frame " + path + ": cannot be opened");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto marker = text.find("<AppendedData encoding=\"raw\">");
  if (marker == std::string::npos || text.find("header_type=\"UInt64\"") == std::string::npos)
    throw InputError("frame " + path + ": not an agglo frame (appended raw data with UInt64 headers)");
  const std::size_t data = text.find('_', marker) + 1;
  VtuFrame f;
  const std::string head = text.substr(0, marker);
  const auto piece = head.find("<Piece");
  f.points = std::stoull(attribute(head.substr(piece, head.find('>', piece) - piece), "NumberOfPoints"));
  f.cells = std::stoull(attribute(head.substr(piece, head.find('>', piece) - piece), "NumberOfCells"));
  std::string section;
  std::size_t pos = 0;
  while ((pos = head.find('<', pos)) != std::string::npos) {
    const std::size_t end = head.find('>', pos);
    const std::string tag = head.substr(pos, end - pos + 1);
    pos = end;
    for (const char* s : {"PointData", "CellData", "Points", "Cells"})
      if (tag.rfind(std::string("<") + s, 0) == 0) section = s;
    if (tag.rfind("<DataArray", 0) != 0) continue;
    VtuArray a;
    a.type = attribute(tag, "type");
    a.components = std::stoi(attribute(tag, "NumberOfComponents"));
    const std::size_t offset = data + std::stoull(attribute(tag, "offset"));
    std::uint64_t bytes = 0;
    if (offset + 8 > text.size()) throw InputError("frame " + path + ": truncated");
    std::memcpy(&bytes, text.data() + offset, 8);
    if (offset + 8 + bytes > text.size()) throw InputError("frame " + path + ": truncated");
    a.bytes.assign(text.begin() + static_cast<std::ptrdiff_t>(offset + 8),
                   text.begin() + static_cast<std::ptrdiff_t>(offset + 8 + bytes));
    const std::string name = attribute(tag, "Name");
    if (section == "PointData") f.point_data[name] = std::move(a);
    else if (section == "CellData") f.cell_data[name] = std::move(a);
    else if (section == "Points") f.points_array = std::move(a);
    else if (name == "connectivity") f.connectivity = std::move(a);
    else if (name == "offsets") f.offsets = std::move(a);
    else if (name == "types") f.types = std::move(a);
  }
  return f;
}

std::vector<std::pair<double, std::string>> read_pvd(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("collection " + path + ": cannot be opened");
  std::vector<std::pair<double, std::string>> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("<DataSet") == std::string::npos) continue;
    out.emplace_back(std::stod(attribute(line, "timestep")), attribute(line, "file"));
  }
  return out;
}

}  // namespace agglo
