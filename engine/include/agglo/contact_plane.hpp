#pragma once
// Keeps a shear vector (shear force or bending moment history) in the current contact plane.
#include <cmath>

#include "agglo/types.hpp"

namespace agglo {

// Rotates `v` with the contact plane: removes the component along the new normal `n` (the tilt
// of the plane) and turns it about `n` by `spin_angle` (the mean spin of the two particles
// about n times the step), then restores the original length, so the rotation stores or
// creates no energy. Potyondy & Cundall 2004, sec. 2.2 (shear force "rotated ... to account for
// the motion of the contact plane"). First order in the angles per step, exact in length.
inline void rotate_with_contact_plane(Vec3& v, const Vec3& n, double spin_angle) {
  const double length2 = v.squaredNorm();
  if (length2 == 0.0) return;
  Vec3 in_plane = v - v.dot(n) * n;
  in_plane += spin_angle * n.cross(in_plane);
  const double new_length2 = in_plane.squaredNorm();
  if (new_length2 == 0.0) {
    v.setZero();
    return;
  }
  v = in_plane * std::sqrt(length2 / new_length2);
}

}  // namespace agglo
