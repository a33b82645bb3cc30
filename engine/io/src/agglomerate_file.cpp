#include "agglo/agglomerate_file.hpp"

#include <hdf5.h>

#include <filesystem>
#include <sstream>

#include "agglo/json.hpp"
#include "agglo/particles_csv.hpp"

namespace agglo {

namespace {
bool is_h5(const std::string& path) {
  const auto ext = std::filesystem::path(path).extension().string();
  return ext == ".h5" || ext == ".hdf5";
}

void write_dataset(hid_t file, const char* name, const double* data, hsize_t rows, hsize_t cols) {
  const hsize_t dims[2] = {rows, cols};
  const hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
  const hid_t ds = H5Dcreate2(file, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (rows > 0) H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(ds);
  H5Sclose(space);
}

std::vector<double> read_dataset(hid_t file, const std::string& path, const char* name, hsize_t cols) {
  const hid_t ds = H5Dopen2(file, name, H5P_DEFAULT);
  if (ds < 0) throw InputError("agglomerate file " + path + ": no dataset " + name);
  const hid_t space = H5Dget_space(ds);
  hsize_t dims[2] = {0, 0};
  const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
  H5Sclose(space);
  if ((cols == 1 && rank != 1) || (cols > 1 && (rank != 2 || dims[1] != cols))) {
    H5Dclose(ds);
    throw InputError("agglomerate file " + path + ": dataset " + name + " has the wrong shape");
  }
  std::vector<double> out(dims[0] * cols);
  if (!out.empty()) H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
  H5Dclose(ds);
  return out;
}
}  // namespace

void save_agglomerate(const std::string& path, const Particles& p, const std::string& description) {
  if (!is_h5(path)) {
    write_particles_csv(path, p);
    return;
  }
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::string tmp = path + ".tmp";
  const hid_t file = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) throw InputError("cannot create " + tmp);
  H5Gclose(H5Gcreate2(file, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  const auto n = static_cast<hsize_t>(p.size());
  write_dataset(file, "/particles/position", p.position.empty() ? nullptr : p.position[0].data(), n, 3);
  write_dataset(file, "/particles/velocity", p.velocity.empty() ? nullptr : p.velocity[0].data(), n, 3);
  write_dataset(file, "/particles/angular_velocity",
                p.angular_velocity.empty() ? nullptr : p.angular_velocity[0].data(), n, 3);
  write_dataset(file, "/particles/radius", p.radius.data(), n, 1);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, description.size() + 1);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(file, "description", type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, type, description.c_str());
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  H5Fclose(file);
  std::filesystem::rename(tmp, path);
}

namespace {
Particles load_agglomerate_h5(const std::string& path, double density) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) throw InputError("agglomerate file " + path + ": cannot be opened as HDF5");
  std::vector<double> x, v, w, r;
  try {
    x = read_dataset(file, path, "/particles/position", 3);
    v = read_dataset(file, path, "/particles/velocity", 3);
    w = read_dataset(file, path, "/particles/angular_velocity", 3);
    r = read_dataset(file, path, "/particles/radius", 1);
  } catch (...) {
    H5Fclose(file);
    throw;
  }
  H5Fclose(file);
  const std::size_t n = r.size();
  if (x.size() != 3 * n || v.size() != 3 * n || w.size() != 3 * n)
    throw InputError("agglomerate file " + path + ": datasets of different lengths");
  Particles p;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(r[i] > 0.0) || !std::isfinite(r[i])) {
      std::ostringstream s;
      s << "agglomerate file " << path << ": particle " << i << " has radius " << r[i];
      throw InputError(s.str());
    }
    p.add({x[3 * i], x[3 * i + 1], x[3 * i + 2]}, r[i], density, {v[3 * i], v[3 * i + 1], v[3 * i + 2]},
          {w[3 * i], w[3 * i + 1], w[3 * i + 2]});
  }
  return p;
}
}  // namespace

Particles load_agglomerate(const std::string& path, double density) {
  Particles p = is_h5(path) ? load_agglomerate_h5(path, density) : read_particles_csv(path, density);
  check_particles_in_bounds(p, "agglomerate file " + path);
  return p;
}

void check_particles_in_bounds(const Particles& p, const std::string& source) {
  if (p.size() == 0) throw InputError(source + ": no particles");
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!(p.radius[i] >= min_particle_radius && p.radius[i] <= max_particle_radius) || !(p.velocity[i].stableNorm() <= max_speed) ||
        !(p.angular_velocity[i].stableNorm() <= max_spin)) {
      std::ostringstream s;
      s.precision(6);
      s << source << ": particle " << i + 1 << " has radius " << p.radius[i] << " m, speed " << p.velocity[i].stableNorm()
        << " m/s and spin " << p.angular_velocity[i].stableNorm() << " rad/s (the engine takes radii from " << min_particle_radius
        << " to " << max_particle_radius << " m, speeds to " << max_speed << " m/s, spins to " << max_spin << " rad/s)";
      throw InputError(s.str());
    }
    const bool finite = p.position[i].allFinite() && p.velocity[i].allFinite() && p.angular_velocity[i].allFinite();
    if (!finite || p.position[i].cwiseAbs().maxCoeff() > max_coordinate) {
      std::ostringstream s;
      s.precision(17);
      s << source << ": particle " << i + 1 << " at (" << p.position[i].x() << ", " << p.position[i].y() << ", "
        << p.position[i].z() << ") m"
        << (finite ? " lies farther than " + format_double(max_coordinate) + " m from the origin"
                   : " has a non-finite position or velocity");
      throw InputError(s.str());
    }
  }
}

std::string agglomerate_description(const std::string& path) {
  if (!is_h5(path) || !std::filesystem::exists(path)) return "";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return "";
  std::string out;
  const hid_t attr = H5Aopen(file, "description", H5P_DEFAULT);
  if (attr >= 0) {
    const hid_t type = H5Aget_type(attr);
    const std::size_t size = H5Tget_size(type);
    std::string buf(size, '\0');
    const hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, size);
    H5Aread(attr, mem, buf.data());
    H5Tclose(mem);
    H5Tclose(type);
    H5Aclose(attr);
    out = buf.c_str();
  }
  H5Fclose(file);
  return out;
}

}  // namespace agglo
