#include "agglo/vtk_frames.hpp"

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "agglo/frame_files.hpp"
#include "agglo/json.hpp"
#include "agglo/output_error.hpp"

namespace agglo {

namespace fs = std::filesystem;

namespace {

// Standard base64 (RFC 4648) of `bytes`, padded, appended to `out`. Three bytes are two 12-bit
// halves, each looked up as two characters at once: the encoding is most of a frame's cost.
void append_base64(std::string& out, const unsigned char* bytes, std::size_t n) {
  static constexpr char alphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  static const std::array<std::array<char, 2>, 4096> pairs = [] {
    std::array<std::array<char, 2>, 4096> t{};
    for (int v = 0; v < 4096; ++v) t[static_cast<std::size_t>(v)] = {alphabet[v >> 6], alphabet[v & 63]};
    return t;
  }();
  const std::size_t start = out.size();
  out.resize(start + 4 * ((n + 2) / 3));
  char* o = out.data() + start;
  std::size_t i = 0;
  for (; i + 3 <= n; i += 3, o += 4) {
    const std::uint32_t v = (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8) | bytes[i + 2];
    std::memcpy(o, pairs[v >> 12].data(), 2);
    std::memcpy(o + 2, pairs[v & 4095].data(), 2);
  }
  if (i < n) {
    const std::uint32_t v = (std::uint32_t{bytes[i]} << 16) | (i + 1 < n ? std::uint32_t{bytes[i + 1]} << 8 : 0u);
    o[0] = alphabet[v >> 18];
    o[1] = alphabet[(v >> 12) & 63];
    o[2] = i + 1 < n ? alphabet[(v >> 6) & 63] : '=';
    o[3] = '=';
  }
}

// One VTK XML file with its arrays inline, base64-encoded (format="binary"). Why not an appended
// block of raw bytes (smaller, faster): ParaView 5.11 as Debian 12 ships it (VTK with Debian's
// patched expat) refuses any appended block, raw or base64, as "not well-formed (invalid
// token)"; inline arrays are plain XML character data that every reader parses. Each array is
// stored as VTK's own writer stores uncompressed base64 data: the UInt64 byte count encoded on
// its own (padded), then the bytes encoded on their own, so VTK, ParaView and meshio read it.
class VtuFile {
 public:
  void add_point_array(const std::string& name, const char* type, int components, const void* data, std::size_t count,
                       std::size_t element_size) {
    add(point_arrays_, name, type, components, data, count * static_cast<std::size_t>(components) * element_size);
  }
  void add_cell_array(const std::string& name, const char* type, int components, const void* data, std::size_t count,
                      std::size_t element_size) {
    add(cell_arrays_, name, type, components, data, count * static_cast<std::size_t>(components) * element_size);
  }
  // Points, then cells: connectivity, offsets, types.
  void set_geometry(const std::vector<Vec3>& points, const std::vector<std::int64_t>& connectivity,
                    const std::vector<std::int64_t>& offsets, const std::vector<std::uint8_t>& types) {
    add(points_, "Points", "Float64", 3, points.empty() ? nullptr : points[0].data(), points.size() * 3 * sizeof(double));
    add(cells_, "connectivity", "Int64", 1, connectivity.data(), connectivity.size() * sizeof(std::int64_t));
    add(cells_, "offsets", "Int64", 1, offsets.data(), offsets.size() * sizeof(std::int64_t));
    add(cells_, "types", "UInt8", 1, types.data(), types.size());
    n_points_ = points.size();
    n_cells_ = types.size();
  }
  void write(const std::string& path) const {
    std::ostringstream head;
    head << "<?xml version=\"1.0\"?>\n"
         << "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
         << "<UnstructuredGrid>\n<Piece NumberOfPoints=\"" << n_points_ << "\" NumberOfCells=\"" << n_cells_ << "\">\n";
    const std::string tmp = path + ".tmp";
    {
      errno = 0;
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw_io_error("cannot create", tmp);
      out << head.str() << "<PointData>\n" << point_arrays_ << "</PointData>\n<CellData>\n" << cell_arrays_
          << "</CellData>\n<Points>\n" << points_ << "</Points>\n<Cells>\n" << cells_ << "</Cells>\n"
          << "</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
      out.flush();
      if (!out) throw_io_error("cannot write", tmp);
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) throw OutputError("cannot rename " + tmp + " to " + path + ": " + ec.message());
  }

 private:
  static void add(std::string& section, const std::string& name, const char* type, int components, const void* data,
                  std::size_t bytes) {
    section += "<DataArray type=\"";
    section += type;
    section += "\" Name=\"" + name + "\" NumberOfComponents=\"" + std::to_string(components) + "\" format=\"binary\">\n";
    const std::uint64_t n = bytes;
    append_base64(section, reinterpret_cast<const unsigned char*>(&n), sizeof n);
    if (bytes) append_base64(section, static_cast<const unsigned char*>(data), bytes);
    section += "\n</DataArray>\n";
  }

  std::string point_arrays_, cell_arrays_, points_, cells_;
  std::size_t n_points_ = 0, n_cells_ = 0;
};

std::string frame_name(const char* kind, std::size_t frame) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "frames/%s_%06zu.vtu", kind, frame);
  return buf;
}

}  // namespace

VtkFrameWriter::VtkFrameWriter(std::string out_dir) : dir_(std::move(out_dir)) {
  fs::create_directories(fs::path(dir_) / "frames");
}

void VtkFrameWriter::on_frame(const Simulation& sim, std::size_t frame) {
  const Particles& p = sim.particles();
  const Bonds& b = sim.bonds();
  const std::size_t n = p.size(), m = b.size();
  if (initial_position_.empty()) initial_position_ = p.position;

  {  // particles: one vertex cell each
    std::vector<std::int64_t> connectivity(n), offsets(n);
    for (std::size_t i = 0; i < n; ++i) {
      connectivity[i] = static_cast<std::int64_t>(i);
      offsets[i] = static_cast<std::int64_t>(i + 1);
    }
    std::vector<std::uint8_t> types(n, 1);  // VTK_VERTEX
    std::vector<std::int64_t> id(n);
    std::vector<Vec3> displacement(n);
    for (std::size_t i = 0; i < n; ++i) {
      id[i] = static_cast<std::int64_t>(i);
      displacement[i] = p.position[i] - initial_position_[i];
    }
    VtuFile f;
    f.set_geometry(p.position, connectivity, offsets, types);
    f.add_point_array("id", "Int64", 1, id.data(), n, sizeof(std::int64_t));
    f.add_point_array("radius", "Float64", 1, p.radius.data(), n, sizeof(double));
    f.add_point_array("mass", "Float64", 1, p.mass.data(), n, sizeof(double));
    f.add_point_array("velocity", "Float64", 3, n ? p.velocity[0].data() : nullptr, n, sizeof(double));
    f.add_point_array("angular_velocity", "Float64", 3, n ? p.angular_velocity[0].data() : nullptr, n, sizeof(double));
    f.add_point_array("displacement", "Float64", 3, n ? displacement[0].data() : nullptr, n, sizeof(double));
    for (const auto& [name, source] : fields_) {
      const std::vector<std::int64_t>& values = source();
      if (values.size() != n) throw SimulationError("frame field " + name + " has the wrong length");
      f.add_point_array(name, "Int64", 1, values.data(), n, sizeof(std::int64_t));
    }
    f.write((fs::path(dir_) / frame_name("particles", frame)).string());
  }
  {  // bonds: a line per bond installed at the start, broken ones included
    std::vector<std::int64_t> connectivity(2 * m), offsets(m);
    std::vector<std::uint8_t> types(m, 3);  // VTK_LINE
    std::vector<std::uint8_t> intact(m), mode(m);
    std::vector<double> shear(m), tensile_stress(m), shear_stress(m);
    const ParallelBondLaw law(sim.material().bond);
    for (std::size_t k = 0; k < m; ++k) {
      connectivity[2 * k] = b.a[k];
      connectivity[2 * k + 1] = b.b[k];
      offsets[k] = static_cast<std::int64_t>(2 * k + 2);
      intact[k] = b.status[k] == BondStatus::intact ? 1 : 0;
      mode[k] = static_cast<std::uint8_t>(b.status[k]);
      shear[k] = b.shear_force[k].norm();
      // sigma-bar and tau-bar of the failure criterion (P&C 2004 eq. 7)
      const BondSection s = law.section(p.radius[b.a[k]], p.radius[b.b[k]]);
      tensile_stress[k] = b.normal_force[k] * s.inverse_area +
                          law.moment_factor * b.bending_moment[k].norm() * s.radius_over_inertia;
      shear_stress[k] = shear[k] * s.inverse_area + law.moment_factor * std::abs(b.twist_moment[k]) * s.radius_over_polar;
    }
    VtuFile f;
    f.set_geometry(p.position, connectivity, offsets, types);
    f.add_cell_array("intact", "UInt8", 1, intact.data(), m, 1);
    f.add_cell_array("normal_force", "Float64", 1, b.normal_force.data(), m, sizeof(double));
    f.add_cell_array("shear_force", "Float64", 1, shear.data(), m, sizeof(double));
    f.add_cell_array("tensile_stress", "Float64", 1, tensile_stress.data(), m, sizeof(double));
    f.add_cell_array("shear_stress", "Float64", 1, shear_stress.data(), m, sizeof(double));
    f.add_cell_array("failure_mode", "UInt8", 1, mode.data(), m, 1);
    f.add_cell_array("break_time", "Float64", 1, b.break_time.data(), m, sizeof(double));
    f.write((fs::path(dir_) / frame_name("bonds", frame)).string());
  }
  frames_.emplace_back(sim.time(), frame);
  write_pvd("particles");
  write_pvd("bonds");
}

void VtkFrameWriter::save_state(StateArchive& archive) {
  std::vector<double> times;
  std::vector<std::uint64_t> index;
  for (const auto& [t, k] : frames_) {
    times.push_back(t);
    index.push_back(k);
  }
  archive.put("frames/time", times);
  archive.put("frames/index", index);
  archive.put("frames/initial_position", initial_position_);
}

void VtkFrameWriter::restore_state(const StateArchive& archive, const std::string& from_dir, std::size_t frames) {
  std::vector<double> times;
  std::vector<std::uint64_t> index;
  archive.get("frames/time", times);
  archive.get("frames/index", index);
  archive.get("frames/initial_position", initial_position_);
  if (times.size() != index.size()) throw InputError("checkpoint: frames/time and frames/index disagree in length");
  frames_.clear();
  for (std::size_t k = 0; k < times.size(); ++k)
    if (index[k] < frames) frames_.emplace_back(times[k], static_cast<std::size_t>(index[k]));
  adopt_frame_files(from_dir, dir_, "frames", "particles_", ".vtu", frames);
  adopt_frame_files(from_dir, dir_, "frames", "bonds_", ".vtu", frames);
  write_pvd("particles");
  write_pvd("bonds");
}

void VtkFrameWriter::write_pvd(const std::string& name) const {
  std::ostringstream s;
  s << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
    << "<Collection>\n";
  for (const auto& [t, frame] : frames_)
    s << "<DataSet timestep=\"" << format_double(t) << "\" part=\"0\" file=\"" << frame_name(name.c_str(), frame)
      << "\"/>\n";
  s << "</Collection>\n</VTKFile>\n";
  write_file_atomically((fs::path(dir_) / (name + ".pvd")).string(), s.str());
}

}  // namespace agglo
