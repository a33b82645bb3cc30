#include "agglo/series_reader.hpp"

#include <hdf5.h>

#include "agglo/types.hpp"

namespace agglo {

std::vector<double> read_series(const std::string& path, const std::string& name) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) throw InputError(path + ": cannot open as HDF5");
  const std::string where = path + ": /series/" + name;
  const hid_t ds = H5Dopen2(file, ("/series/" + name).c_str(), H5P_DEFAULT);
  if (ds < 0) {
    H5Fclose(file);
    throw InputError(where + ": no such dataset");
  }
  const hid_t space = H5Dget_space(ds);
  std::vector<double> values;
  const bool one_d = H5Sget_simple_extent_ndims(space) == 1;
  if (one_d) {
    hsize_t n = 0;
    H5Sget_simple_extent_dims(space, &n, nullptr);
    values.resize(n);
    if (n > 0 && H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) values.clear();
  }
  H5Sclose(space);
  H5Dclose(ds);
  H5Fclose(file);
  if (!one_d) throw InputError(where + ": not a 1-D dataset");
  return values;
}

}  // namespace agglo
