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

// The same turn applied to two vectors of one contact (a bond's shear force and bending
// moment), sharing one division between them: this runs for every bond every step, so it is
// written on plain scalars (S3).
inline void rotate_with_contact_plane(S3& u, S3& v, const S3& n, double spin_angle) {
  const double lu = norm2(u), lv = norm2(v);
  if (lu == 0.0 || lv == 0.0) {
    Vec3 eu(u.x, u.y, u.z), ev(v.x, v.y, v.z);
    const Vec3 en(n.x, n.y, n.z);
    rotate_with_contact_plane(eu, en, spin_angle);
    rotate_with_contact_plane(ev, en, spin_angle);
    u = load(eu);
    v = load(ev);
    return;
  }
  const double au = dot(u, n), av = dot(v, n);
  // n x (u - au n) = n x u
  const S3 pu = (u - au * n) + spin_angle * cross(n, u);
  const S3 pv = (v - av * n) + spin_angle * cross(n, v);
  const double inverse = 1.0 / (lu * lv);
  const double xu = au * au * lv * inverse, xv = av * av * lu * inverse;
  const double y = spin_angle * spin_angle;
  if (xu < 1e-5 && xv < 1e-5 && y < 1e-5) {
    const double spin_factor = 1.0 - y * (0.5 - 0.375 * y);
    u = ((1.0 + xu * (0.5 + 0.375 * xu)) * spin_factor) * pu;
    v = ((1.0 + xv * (0.5 + 0.375 * xv)) * spin_factor) * pv;
    return;
  }
  const double nu = (lu - au * au) * (1.0 + y), nv = (lv - av * av) * (1.0 + y);
  u = nu > 0.0 ? std::sqrt(lu / nu) * pu : S3{0, 0, 0};
  v = nv > 0.0 ? std::sqrt(lv / nv) * pv : S3{0, 0, 0};
}

}  // namespace agglo
