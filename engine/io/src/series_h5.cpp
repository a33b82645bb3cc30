#include "agglo/series_h5.hpp"

#include <hdf5.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>

#include "agglo/output_error.hpp"
#include "agglo/types.hpp"

namespace agglo {

namespace {
// Seconds of wall time between flushes while stepping: a killed run loses at most this much.
constexpr double flush_period_seconds = 1.0;

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

// Owns every HDF5 handle of the file and closes them on every path (a constructor that throws
// half-way included): a handle left open is closed by HDF5 at exit, where a full disk made its
// flush crash.
struct SeriesWriter::Impl {
  std::string path;
  hid_t file = -1, group = -1;
  std::vector<hid_t> datasets;
  double last_flush = 0.0;
  bool failed = false;  // a write failed: nothing more is written, the first error stands
  ~Impl() { close(); }
  void close() {
    for (hid_t ds : datasets) H5Dclose(ds);
    datasets.clear();
    if (group >= 0) H5Gclose(group);
    group = -1;
    if (file >= 0) H5Fclose(file);
    file = -1;
  }
  [[noreturn]] void fail(const std::string& what) {
    failed = true;
    throw_io_error(what + " in", path);
  }
};

void keep_hdf5_out_of_exit() { H5dont_atexit(); }

SeriesWriter::SeriesWriter(const std::string& path, std::vector<std::string> names, std::size_t chunk,
                           const std::vector<std::vector<double>>& initial)
    : impl_(std::make_unique<Impl>()), names_(std::move(names)), chunk_(chunk), buffer_(names_.size() * chunk) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  // made under a temporary name and renamed once flushed: series.h5 never exists unreadable
  const std::string tmp = path + ".tmp";
  impl_->path = tmp;
  errno = 0;
  impl_->file = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (impl_->file < 0) impl_->fail("cannot create the HDF5 file");
  impl_->group = H5Gcreate2(impl_->file, "series", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (impl_->group < 0) impl_->fail("cannot create /series");
  const hsize_t zero = 0, unlimited = H5S_UNLIMITED, chunk_dims = chunk_;
  for (const auto& name : names_) {
    const hid_t space = H5Screate_simple(1, &zero, &unlimited);
    const hid_t props = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(props, 1, &chunk_dims);
    const hid_t ds = H5Dcreate2(impl_->group, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, props, H5P_DEFAULT);
    H5Pclose(props);
    H5Sclose(space);
    if (ds < 0) impl_->fail("cannot create dataset /series/" + name);
    impl_->datasets.push_back(ds);
  }
  if (!initial.empty()) {
    if (initial.size() != names_.size()) throw std::invalid_argument("SeriesWriter: one initial column per name");
    std::vector<double> row(names_.size());
    for (std::size_t r = 0; r < initial.front().size(); ++r) {
      for (std::size_t k = 0; k < names_.size(); ++k) row[k] = initial[k].at(r);
      append(row.data());
    }
  }
  // on disk at once: a run killed before its first rows still leaves a readable (empty) series
  flush();
  if (std::rename(tmp.c_str(), path.c_str()) != 0) impl_->fail("cannot rename to " + path + " the file");
  impl_->path = path;
}

SeriesWriter::~SeriesWriter() {
  try {
    if (!impl_->failed) flush();
  } catch (...) {
  }
  impl_->close();
}

void SeriesWriter::append(const double* values) {
  if (impl_->failed) return;
  for (std::size_t k = 0; k < names_.size(); ++k) buffer_[k * chunk_ + buffered_] = values[k];
  ++buffered_;
  if (buffered_ == chunk_ || now_seconds() - impl_->last_flush >= flush_period_seconds) flush();
}

void SeriesWriter::flush() {
  if (impl_->failed) return;
  if (buffered_ > 0) {
    // the rows since the last flush: the rest of a partly written chunk, then whole ones
    const hsize_t offset = written_, count = buffered_, total = written_ + buffered_;
    for (std::size_t k = 0; k < names_.size(); ++k) {
      const hid_t ds = impl_->datasets[k];
      errno = 0;
      if (H5Dset_extent(ds, &total) < 0) impl_->fail("cannot extend /series/" + names_[k]);
      const hid_t file_space = H5Dget_space(ds);
      H5Sselect_hyperslab(file_space, H5S_SELECT_SET, &offset, nullptr, &count, nullptr);
      const hid_t mem_space = H5Screate_simple(1, &count, nullptr);
      const herr_t err = H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem_space, file_space, H5P_DEFAULT, &buffer_[k * chunk_]);
      H5Sclose(mem_space);
      H5Sclose(file_space);
      if (err < 0) impl_->fail("cannot write /series/" + names_[k]);
    }
    written_ += buffered_;
    buffered_ = 0;
  }
  errno = 0;
  if (H5Fflush(impl_->file, H5F_SCOPE_GLOBAL) < 0) impl_->fail("cannot flush");
  impl_->last_flush = now_seconds();
}

namespace {
// A string attribute `key` on the object `name` below `location`; false when HDF5 failed.
bool write_string_attribute(hid_t location, const char* name, const std::string& key, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate_by_name(location, name, key.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t err = attr < 0 ? -1 : H5Awrite(attr, type, value.c_str());
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  return err >= 0;
}
}  // namespace

void SeriesWriter::set_attribute(const std::string& dataset, const std::string& key, const std::string& value) {
  if (impl_->failed) return;
  if (!write_string_attribute(impl_->group, dataset.c_str(), key, value))
    impl_->fail("cannot write the attribute " + key + " of /series/" + dataset);
}

void SeriesWriter::set_root_attribute(const std::string& key, const std::string& value) {
  if (impl_->failed) return;
  if (!write_string_attribute(impl_->file, ".", key, value)) impl_->fail("cannot write the root attribute " + key);
}

void SeriesWriter::set_group_attribute(const std::string& key, std::int64_t value) {
  if (impl_->failed) return;
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(impl_->group, key.c_str(), H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT);
  herr_t err = attr < 0 ? -1 : H5Awrite(attr, H5T_NATIVE_INT64, &value);
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  if (err < 0) impl_->fail("cannot write the attribute " + key + " of /series");
}


void write_h5_table(const std::string& path, const std::string& group, const std::string& description,
                    const std::vector<H5TableColumn>& columns) {
  errno = 0;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) throw_io_error("cannot open the HDF5 file", path);
  // closes the file on every way out; the error names the file and what failed
  struct Closer {
    hid_t file;
    ~Closer() { H5Fclose(file); }
  } closer{file};
  auto fail = [&](const std::string& what) { throw_io_error(what + " in", path); };
  const std::string name = "/" + group;
  if (H5Lexists(file, name.c_str(), H5P_DEFAULT) > 0 && H5Ldelete(file, name.c_str(), H5P_DEFAULT) < 0)
    fail("cannot replace " + name);
  const hid_t g = H5Gcreate2(file, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) fail("cannot create " + name);
  bool ok = write_string_attribute(g, ".", "description", description);
  for (const auto& c : columns) {
    const hsize_t n = c.is_integer ? c.integer.size() : c.real.size();
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t type = c.is_integer ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
    const hid_t ds = H5Dcreate2(g, c.name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ok = ok && ds >= 0 &&
         (n == 0 || H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                             c.is_integer ? static_cast<const void*>(c.integer.data())
                                          : static_cast<const void*>(c.real.data())) >= 0);
    if (ds >= 0) H5Dclose(ds);
    H5Sclose(space);
    ok = ok && write_string_attribute(g, c.name.c_str(), "units", c.units);
    if (!ok) {
      H5Gclose(g);
      fail("cannot write " + name + "/" + c.name);
    }
  }
  H5Gclose(g);
  errno = 0;
  if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) fail("cannot flush");
}

}  // namespace agglo
