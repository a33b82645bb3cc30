#pragma once
// The per-bond state of the flat-joint law (flat_joint.hpp) beyond the springs every bond has:
// kept in Bonds (Bonds::flat_joint) so that it travels with the bonds (tests, restarts).
#include <cstdint>
#include <vector>

#include "agglo/types.hpp"

namespace agglo {

struct FlatJointState {
  std::vector<Vec3> axis;            // the joint's in-plane axis, turning with the contact plane
  std::vector<std::uint8_t> bonded;  // bit e set while element e is bonded
  std::vector<Vec3> shear;           // N per bond (bond k at k N): the broken elements' shear forces on a
};

}  // namespace agglo
