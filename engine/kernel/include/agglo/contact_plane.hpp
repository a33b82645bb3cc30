#pragma once
// Keeps a shear vector (shear force or bending moment history) in the current contact plane.
#include <cmath>

#include "agglo/scalar3.hpp"
#include "agglo/types.hpp"

namespace agglo {

// Rotates `v` with the contact plane: removes the component along the new normal `n` (the tilt
// of the plane) and turns it about `n` by `spin_angle` (the mean spin of the two particles
// about n times the step), then restores the original length, so the rotation stores or
// creates no energy. Potyondy & Cundall 2004, sec. 2.2 (shear force "rotated ... to account for
// the motion of the contact plane"). First order in the angles per step, exact in length; a
// zero vector stays zero. T = double, or double2 (two bonds at once in the bond kernel).
template <class T>
[[gnu::always_inline]] inline void rotate_with_contact_plane(V3<T>& v, const V3<T>& n, T spin_angle) {
  const T length2 = norm2(v);
  const T along = dot(v, n);
  // n x (v - along n) = n x v
  const V3<T> in_plane = (v - along * n) + spin_angle * cross(n, v);
  // |in_plane|^2 = (length2 - along^2)(1 + spin^2): n x v is normal to v and as long
  const T new_length2 = (length2 - along * along) * (1.0 + spin_angle * spin_angle);
  const T safe = new_length2 > 0.0 ? new_length2 : T(length2 * 0.0 + 1.0);
  const T scale = new_length2 > 0.0 ? vsqrt(length2 / safe) : T(length2 * 0.0);
  v = scale * in_plane;
}

// The same turn on Eigen vectors (contact and wall histories).
[[gnu::always_inline]] inline void rotate_with_contact_plane(Vec3& v, const Vec3& n, double spin_angle) {
  S3 u = load(v);
  rotate_with_contact_plane(u, load(n), spin_angle);
  store(v, u);
}

}  // namespace agglo
