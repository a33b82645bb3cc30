#include "agglo/checkpoint_h5.hpp"

#include <hdf5.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>

#include "agglo/output_error.hpp"

namespace agglo {

namespace {

hid_t native_type(StateArray::Type t) {
  switch (t) {
    case StateArray::Type::f64: return H5T_NATIVE_DOUBLE;
    case StateArray::Type::i64: return H5T_NATIVE_INT64;
    case StateArray::Type::u64: return H5T_NATIVE_UINT64;
    case StateArray::Type::u32: return H5T_NATIVE_UINT32;
    case StateArray::Type::i32: return H5T_NATIVE_INT32;
    case StateArray::Type::u8: return H5T_NATIVE_UINT8;
  }
  return H5T_NATIVE_UINT8;
}

// Every handle of one file, closed on every path (HDF5 must not be left to close them at exit).
struct File {
  hid_t id = -1;
  ~File() {
    if (id >= 0) H5Fclose(id);
  }
};

bool write_string_attribute(hid_t file, const std::string& key, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(file, key.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t err = attr < 0 ? -1 : H5Awrite(attr, type, value.c_str());
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  return err >= 0;
}

bool write_array(hid_t file, const std::string& name, const StateArray& a) {
  const int rank = a.cols == 1 ? 1 : 2;
  const hsize_t dims[2] = {a.rows, a.cols};
  const hid_t space = H5Screate_simple(rank, dims, nullptr);
  const hid_t link = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(link, 1);
  const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
  // deflate what is worth it: the loads and histories of intact bonds compress well, positions less
  if (a.bytes.size() >= 4096) {
    const hsize_t chunk[2] = {std::min<hsize_t>(a.rows, std::max<hsize_t>(1, 65536 / (a.cols * element_size(a.type)))),
                              a.cols};
    H5Pset_chunk(create, rank, chunk);
    H5Pset_shuffle(create);
    H5Pset_deflate(create, 4);
  }
  const hid_t ds = H5Dcreate2(file, name.c_str(), native_type(a.type), space, link, create, H5P_DEFAULT);
  herr_t err = ds < 0 ? -1 : 0;
  if (ds >= 0 && !a.bytes.empty()) err = H5Dwrite(ds, native_type(a.type), H5S_ALL, H5S_ALL, H5P_DEFAULT, a.bytes.data());
  if (ds >= 0) H5Dclose(ds);
  H5Pclose(create);
  H5Pclose(link);
  H5Sclose(space);
  return err >= 0;
}

struct ReadContext {
  Checkpoint* out;
  std::string error;
};

bool type_of(hid_t type, StateArray::Type* t) {
  const H5T_class_t cls = H5Tget_class(type);
  const std::size_t size = H5Tget_size(type);
  if (cls == H5T_FLOAT && size == 8) {
    *t = StateArray::Type::f64;
    return true;
  }
  if (cls != H5T_INTEGER) return false;
  const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
  if (size == 8) *t = is_signed ? StateArray::Type::i64 : StateArray::Type::u64;
  else if (size == 4) *t = is_signed ? StateArray::Type::i32 : StateArray::Type::u32;
  else if (size == 1 && !is_signed) *t = StateArray::Type::u8;
  else return false;
  return true;
}

herr_t read_object(hid_t file, const char* name, const H5O_info_t* info, void* data) {
  auto* ctx = static_cast<ReadContext*>(data);
  if (info->type != H5O_TYPE_DATASET) return 0;
  const hid_t ds = H5Dopen2(file, name, H5P_DEFAULT);
  if (ds < 0) {
    ctx->error = std::string("cannot open /") + name;
    return -1;
  }
  const hid_t type = H5Dget_type(ds);
  const hid_t space = H5Dget_space(ds);
  StateArray a;
  hsize_t dims[2] = {0, 1};
  const int rank = H5Sget_simple_extent_ndims(space);
  bool ok = type_of(type, &a.type) && (rank == 1 || rank == 2) && H5Sget_simple_extent_dims(space, dims, nullptr) >= 0;
  if (ok) {
    a.rows = dims[0];
    a.cols = rank == 2 ? dims[1] : 1;
    a.bytes.resize(a.rows * a.cols * element_size(a.type));
    if (!a.bytes.empty())
      ok = H5Dread(ds, native_type(a.type), H5S_ALL, H5S_ALL, H5P_DEFAULT, a.bytes.data()) >= 0;
  }
  H5Sclose(space);
  H5Tclose(type);
  H5Dclose(ds);
  if (!ok) {
    ctx->error = std::string("/") + name + " is not an array of numbers this build reads";
    return -1;
  }
  ctx->out->archive.set(name, std::move(a));
  return 0;
}

herr_t read_attribute(hid_t location, const char* name, const H5A_info_t*, void* data) {
  auto* ctx = static_cast<ReadContext*>(data);
  const hid_t attr = H5Aopen(location, name, H5P_DEFAULT);
  if (attr < 0) return 0;
  const hid_t type = H5Aget_type(attr);
  if (H5Tget_class(type) == H5T_STRING && !H5Tis_variable_str(type)) {
    std::string value(H5Tget_size(type), '\0');
    if (H5Aread(attr, type, value.data()) >= 0) {
      value.resize(value.find('\0') == std::string::npos ? value.size() : value.find('\0'));
      ctx->out->attributes[name] = value;
    }
  }
  H5Tclose(type);
  H5Aclose(attr);
  return 0;
}

}  // namespace

void write_checkpoint(const std::string& path, const StateArchive& archive,
                      const std::vector<std::pair<std::string, std::string>>& attributes) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::string tmp = path + ".tmp";
  auto fail = [&](const std::string& what) {
    const int code = errno;
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    errno = code;
    throw_io_error(what + " in the checkpoint", tmp);
  };
  {
    File f;
    errno = 0;
    f.id = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (f.id < 0) fail("cannot create the file");
    for (const auto& [key, value] : attributes)
      if (!write_string_attribute(f.id, key, value)) fail("cannot write the attribute " + key);
    for (const auto& [name, array] : archive.arrays())
      if (!write_array(f.id, name, array)) fail("cannot write /" + name);
    errno = 0;
    if (H5Fflush(f.id, H5F_SCOPE_GLOBAL) < 0) fail("cannot flush");
    const hid_t id = f.id;
    f.id = -1;
    if (H5Fclose(id) < 0) fail("cannot close");
  }
  errno = 0;
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("cannot rename to " + path + " the file");
}

namespace {
// The checkpoint's root attributes into `c`, and with `arrays` every dataset too.
void read_into(const std::string& path, Checkpoint& c, bool arrays) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  ReadContext ctx{&c, {}};
  if (!std::filesystem::is_regular_file(path)) throw InputError("checkpoint " + path + ": no such file");
  File f;
  f.id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f.id < 0) throw InputError("checkpoint " + path + ": not an HDF5 file");
  hsize_t index = 0;
  H5Aiterate2(f.id, H5_INDEX_NAME, H5_ITER_INC, &index, read_attribute, &ctx);
  if (arrays && H5Ovisit2(f.id, H5_INDEX_NAME, H5_ITER_INC, read_object, &ctx, H5O_INFO_BASIC) < 0)
    throw InputError("checkpoint " + path + ": " + (ctx.error.empty() ? "cannot read its arrays" : ctx.error));
}
}  // namespace

std::map<std::string, std::string> read_checkpoint_attributes(const std::string& path) {
  Checkpoint c;
  read_into(path, c, false);
  return c.attributes;
}

Checkpoint read_checkpoint(const std::string& path) {
  Checkpoint c;
  read_into(path, c, true);
  return c;
}

}  // namespace agglo
