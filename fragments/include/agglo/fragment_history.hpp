#pragma once
// The fragments of every saved frame, as one long table (fragments_history.csv): comminution
// follows how fragments form and fly, not only the final sizes. Ids are the labeller's, stable
// across frames; a fragment's parent is the id its particles had in the frame before (its own
// id when it persisted, the id of the fragment it broke off from when it is new), so the table
// is also the breakage tree.
#include <cstdint>
#include <string>
#include <vector>

#include "agglo/particles.hpp"
#include "agglo/state_archive.hpp"

namespace agglo {

struct FragmentHistoryRow {
  double time = 0.0;                 // s
  std::int64_t id = 0;
  std::size_t particles = 0;
  double mass = 0.0;                 // kg
  double equivalent_diameter = 0.0;  // m, of the sphere of the particles' volume
  Vec3 velocity = Vec3::Zero();      // m/s, of the centre of mass
  std::int64_t parent = -1;          // id in the frame before; -1 at the first frame
};

class FragmentHistory {
 public:
  // The rows of one labelled frame (debris included), by id; O(N).
  void add_frame(double time, const Particles& p, const std::vector<std::int64_t>& labels);
  [[nodiscard]] const std::vector<FragmentHistoryRow>& rows() const { return rows_; }
  // Restart: the rows so far and the labels of the frame before, under `prefix`
  void save_state(StateArchive& archive, const std::string& prefix) const;
  void restore_state(const StateArchive& archive, const std::string& prefix);

 private:
  std::vector<std::int64_t> previous_;
  std::vector<FragmentHistoryRow> rows_;
};

// time,fragment_id,particles,mass,equivalent_diameter,velocity_x,velocity_y,velocity_z,
// parent_fragment (empty at the first frame); round-trip precision.
void write_fragment_history_csv(const std::string& path, const std::vector<FragmentHistoryRow>& rows);
// The same table as the group /fragment_history of the HDF5 file `path` (series.h5), a dataset per
// column with its units, ids and counts as 64-bit integers, parent_fragment -1 at the first frame.
void write_fragment_history_h5(const std::string& path, const std::vector<FragmentHistoryRow>& rows);

}  // namespace agglo
