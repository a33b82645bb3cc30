#pragma once
// Verlet half list of particle pairs (i < j) within R_i + R_j + skin, built over a linked-cell
// grid and rebuilt only when some particle has moved more than skin/2 since the last build.
// Each pair owns its contact history and an output slot for the j side, so contacts are
// computed once per pair and gathered per particle in a fixed order (no atomics,
// bit-identical for any thread count).
#include <vector>

#include "agglo/cell_grid.hpp"
#include "agglo/particles.hpp"
#include "agglo/state_archive.hpp"
#include "agglo/types.hpp"

namespace agglo {

inline constexpr std::uint8_t pair_in_contact = 1;
inline constexpr std::uint8_t pair_bonded = 2;

class NeighbourList {
 public:
  explicit NeighbourList(double skin = 0.0) : skin_(skin) {}

  void set_skin(double skin) { skin_ = skin; }
  [[nodiscard]] double skin() const { return skin_; }

  // Rebuilds the list, carrying the shear history of pairs that persist.
  void build(const Particles& p);
  // True when a particle moved more than skin/2 since the last build.
  [[nodiscard]] bool needs_rebuild(const Particles& p) const;
  [[nodiscard]] std::size_t pair_count() const { return partner.size(); }
  [[nodiscard]] std::size_t build_count() const { return builds_; }
  // Restart: the pairs, their histories and the positions of the last build under `prefix`, and
  // back (the grid and the scratch arrays are rebuilt by the next build, as they are by every one).
  void save_state(StateArchive& archive, const std::string& prefix) const;
  void restore_state(const StateArchive& archive, const std::string& prefix);

  // CSR by i: pairs of particle i (as the smaller index) are start[i]..start[i+1].
  std::vector<Index> start;
  std::vector<Index> partner;     // j of each pair
  std::vector<Vec3> shear;        // N, elastic shear force on i (contact history)
  std::vector<Vec3> rolling;      // N m, rolling-resistance moment on i (history; zero when off)
  // Per pair: pair_in_contact while an unbonded pair overlaps (its j slot is valid);
  // pair_bonded while an intact bond joins it (the bond kernel computes its contact).
  std::vector<std::uint8_t> state;
  std::vector<Vec3> slot_force_j, slot_torque_j;  // output for the j side
  // CSR by j: j_list[j_start[p]..j_start[p+1]] are the pairs where p is j.
  std::vector<Index> j_start, j_list;

 private:
  // the fields a checkpoint holds (save_state, restore_state)
  template <class Io, class Self> static void state_fields(const Io& io, Self& self, const std::string& prefix) {
    io(prefix + "start", self.start);
    io(prefix + "partner", self.partner);
    io(prefix + "shear", self.shear);
    io(prefix + "rolling", self.rolling);
    io(prefix + "state", self.state);
    io(prefix + "slot_force_j", self.slot_force_j);
    io(prefix + "slot_torque_j", self.slot_torque_j);
    io(prefix + "j_start", self.j_start);
    io(prefix + "j_list", self.j_list);
    io(prefix + "position_at_build", self.position_at_build_);
    io(prefix + "skin", self.skin_);
    io(prefix + "builds", self.builds_);
  }
  double skin_;
  std::size_t builds_ = 0;
  std::vector<Vec3> position_at_build_;
  // grid and scratch, kept between builds so rebuilding does not allocate in steady state
  detail::CellGrid grid_;
  std::vector<Index> count_;
  std::vector<Index> old_start_, old_partner_;
  std::vector<Vec3> old_shear_, old_rolling_;
  std::vector<std::uint8_t> old_state_;

 public:
  [[nodiscard]] const std::vector<Vec3>& positions_at_build() const { return position_at_build_; }
};

}  // namespace agglo
