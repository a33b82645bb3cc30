#include "agglo/vtu_reader.hpp"

#include <cctype>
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

int base64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}

// Decodes one padded base64 block of `bytes` decoded bytes starting at text[pos]; returns the
// position after the block (its length rounded up to whole four-character groups).
std::size_t decode_base64(const std::string& text, std::size_t pos, std::size_t bytes, char* out,
                          const std::string& path) {
  const std::size_t chars = 4 * ((bytes + 2) / 3);
  if (pos + chars > text.size()) throw InputError("frame " + path + ": truncated");
  std::size_t o = 0;
  for (std::size_t g = 0; g < chars; g += 4) {
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = text[pos + g + k];
      const int d = c == '=' ? 0 : base64_value(c);
      if (d < 0) throw InputError("frame " + path + ": bad base64 character at byte " + std::to_string(pos + g + k));
      v = (v << 6) | static_cast<std::uint32_t>(d);
    }
    for (int k = 0; k < 3 && o < bytes; ++k) out[o++] = static_cast<char>((v >> (16 - 8 * k)) & 0xff);
  }
  return pos + chars;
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
  // inline base64 arrays since frames had to open in Debian's ParaView; appended raw bytes in
  // frames of earlier versions
  const auto marker = text.find("<AppendedData encoding=\"raw\">");
  const bool raw = marker != std::string::npos;
  if (text.find("header_type=\"UInt64\"") == std::string::npos || text.find("<UnstructuredGrid>") == std::string::npos)
    throw InputError("frame " + path + ": not an agglo frame (a VTK unstructured grid with UInt64 headers)");
  const std::size_t data = raw ? text.find('_', marker) + 1 : 0;
  VtuFrame f;
  const std::string head = raw ? text.substr(0, marker) : text;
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
    std::uint64_t bytes = 0;
    if (!raw) {
      if (attribute(tag, "format") != "binary")
        throw InputError("frame " + path + ": array " + attribute(tag, "Name") + " is not base64 binary");
      // the byte count and the bytes are encoded as two blocks, as VTK's writer does
      std::size_t start = end + 1;
      while (start < text.size() && std::isspace(static_cast<unsigned char>(text[start]))) ++start;
      const std::size_t after = decode_base64(text, start, 8, reinterpret_cast<char*>(&bytes), path);
      if (bytes > text.size()) throw InputError("frame " + path + ": truncated");
      a.bytes.resize(bytes);
      decode_base64(text, after, bytes, a.bytes.data(), path);
    } else {
      const std::size_t offset = data + std::stoull(attribute(tag, "offset"));
      if (offset + 8 > text.size()) throw InputError("frame " + path + ": truncated");
      std::memcpy(&bytes, text.data() + offset, 8);
      if (offset + 8 + bytes > text.size()) throw InputError("frame " + path + ": truncated");
      a.bytes.assign(text.begin() + static_cast<std::ptrdiff_t>(offset + 8),
                     text.begin() + static_cast<std::ptrdiff_t>(offset + 8 + bytes));
    }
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
