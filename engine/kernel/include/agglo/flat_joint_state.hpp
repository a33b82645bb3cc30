#pragma once
// The per-bond state of the flat-joint law (flat_joint.hpp) beyond the springs every bond has:
// kept in Bonds (Bonds::flat_joint) so that it travels with the bonds (tests, restarts).
#include <bit>
#include <cstdint>
#include <vector>

#include "agglo/types.hpp"

namespace agglo {

struct FlatJointState {
  std::vector<Vec3> axis;            // the joint's in-plane axis, turning with the contact plane
  std::vector<std::uint8_t> bonded;  // bit e set while element e is bonded
  std::vector<Vec3> shear;           // N per bond (bond k at k N): the broken elements' shear forces on a
  // Element-level damage: the elements bonded at the start (slits excluded), and those broken
  // since, by the mode each broke in (bit e of bond k).
  std::vector<std::uint8_t> initial, broken_tensile, broken_shear;
};

// Element-level damage of a set of flat joints (empty for other laws): counts of elements.
struct FlatJointDamage {
  std::size_t initial = 0, broken_tensile = 0, broken_shear = 0;
  [[nodiscard]] double ratio() const {
    return initial ? static_cast<double>(broken_tensile + broken_shear) / static_cast<double>(initial) : 0.0;
  }
};

inline FlatJointDamage flat_joint_damage(const FlatJointState& s) {
  FlatJointDamage d;
  auto bits = [](std::uint8_t x) { return static_cast<std::size_t>(std::popcount(x)); };
  for (std::size_t k = 0; k < s.initial.size(); ++k) d.initial += bits(s.initial[k]);
  for (std::size_t k = 0; k < s.broken_tensile.size(); ++k) d.broken_tensile += bits(s.broken_tensile[k]);
  for (std::size_t k = 0; k < s.broken_shear.size(); ++k) d.broken_shear += bits(s.broken_shear[k]);
  return d;
}

}  // namespace agglo
