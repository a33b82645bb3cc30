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
// the motion of the contact plane"). First order in the angles per step, exact in length.
inline void rotate_with_contact_plane(Vec3& v, const Vec3& n, double spin_angle) {
  const double length2 = v.squaredNorm();
  if (length2 == 0.0) return;
  const double along = v.dot(n);
  Vec3 in_plane = v - along * n;
  in_plane += spin_angle * n.cross(in_plane);
  // |in_plane|^2 = (length2 - along^2) (1 + spin^2) exactly, so the factor that restores the
  // length is ((1 - x)(1 + y))^{-1/2} with x = along^2/length2, y = spin^2. Per step both are
  // tiny (the plane turns by micro-radians): a second-order series is exact to round-off and
  // avoids a square root; large turns take the exact form.
  const double x = along * along / length2;
  const double y = spin_angle * spin_angle;
  double scale;
  if (x < 1e-5 && y < 1e-5) {
    scale = (1.0 + x * (0.5 + 0.375 * x)) * (1.0 - y * (0.5 - 0.375 * y));
  } else {
    const double new_length2 = (length2 - along * along) * (1.0 + y);
    if (!(new_length2 > 0.0)) {
      v.setZero();
      return;
    }
    scale = std::sqrt(length2 / new_length2);
  }
  v = in_plane * scale;
}

// The same turn for the kernels on plain or two-lane numbers (T = double or double2),
// in the exact form; a zero vector stays zero.
template <class T>
inline void rotate_with_contact_plane(V3<T>& v, const V3<T>& n, T spin_angle) {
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

}  // namespace agglo
