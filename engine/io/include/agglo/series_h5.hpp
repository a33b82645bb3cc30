#pragma once
// HDF5 time series: /series/<name> one extendible 1-D dataset per quantity, all the same
// length. Samples are buffered and appended in chunks; the file is flushed after every chunk
// and closed cleanly on destruction, so it stays readable if the run stops with an error.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace agglo {

// Call first in main(), before any HDF5 call: HDF5 otherwise closes its open files at exit, and a
// file whose close failed (a full disk) crashes it there (SIGSEGV in H5F__close_cb). Every file
// agglo opens is closed explicitly, so nothing is left for that cleanup to do.
void keep_hdf5_out_of_exit();

class SeriesWriter {
 public:
  // `initial`, when given, holds the first rows of a run continued from a checkpoint, a column per
  // name: they are in the file before it takes its name, so series.h5 never lacks them.
  SeriesWriter(const std::string& path, std::vector<std::string> names, std::size_t chunk = 4096,
               const std::vector<std::vector<double>>& initial = {});
  ~SeriesWriter();
  SeriesWriter(const SeriesWriter&) = delete;
  SeriesWriter& operator=(const SeriesWriter&) = delete;

  // One value per name, in the order given to the constructor.
  void append(const double* values);
  void flush();
  // Attribute on /series (units, descriptions).
  void set_attribute(const std::string& dataset, const std::string& key, const std::string& value);
  // String attribute on the file's root group (provenance).
  void set_root_attribute(const std::string& key, const std::string& value);
  // Integer attribute on the /series group itself (counts).
  void set_group_attribute(const std::string& key, std::int64_t value);
  [[nodiscard]] std::size_t rows() const { return written_ + buffered_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<std::string> names_;
  std::size_t chunk_;
  std::vector<double> buffer_;  // names x chunk, column-major per name
  std::size_t buffered_ = 0, written_ = 0;
};

// One column of a table written as a group of an HDF5 file: doubles, or 64-bit integers (counts
// and ids stay integers).
struct H5TableColumn {
  std::string name, units;
  std::vector<double> real;             // the values, unless `integer` holds them
  std::vector<std::int64_t> integer;
  bool is_integer = false;
};

// Writes `columns` (all the same length) as 1-D datasets of the group `group` of the existing
// HDF5 file `path`, each with a "units" attribute, and `description` on the group; a group of
// that name already there is replaced. Throws OutputError naming the file on failure.
void write_h5_table(const std::string& path, const std::string& group, const std::string& description,
                    const std::vector<H5TableColumn>& columns);

}  // namespace agglo
