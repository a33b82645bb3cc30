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

// The pair's normal in the middle of the step, from the end-of-step branch vector `d` (a to b)
// and the relative velocity of the centres `dv` (the leapfrog's mid-step velocity): the
// direction of d - dv dt / 2. The increments of a step (shear velocity, twist and bending turns,
// the spin of the plane) are taken about this normal, the midpoint rule of Hughes & Winget 1980
// (Int. J. Numer. Meth. Eng. 15, 1862-1867) that makes them objective to second order: a pair
// turning as a rigid body at w has v_b - v_a = w x d_mid, which the end-of-step normal misreads as
// a shear velocity (dt / 2) |d| (w . n) (w x n) (a bonded pair that tumbles and spins gained
// energy from it, and blew up).
template <class T>
[[gnu::always_inline]] inline V3<T> mid_step_normal(const V3<T>& d, const V3<T>& dv, double dt) {
  const V3<T> d_mid = d - (0.5 * dt) * dv;
  return (1.0 / vsqrt(norm2(d_mid))) * d_mid;
}

// `v` without its component along the unit vector `n`: an increment taken about the mid-step
// normal, moved into the end-of-step contact plane where the springs' histories live (the
// rotation above would otherwise fold its small normal part into the shear at the next step).
template <class T>
[[gnu::always_inline]] inline V3<T> in_plane(const V3<T>& v, const V3<T>& n) {
  return v - dot(v, n) * n;
}

// The same on Eigen vectors (contact and wall histories).
[[gnu::always_inline]] inline void rotate_with_contact_plane(Vec3& v, const Vec3& n, double spin_angle) {
  S3 u = load(v);
  rotate_with_contact_plane(u, load(n), spin_angle);
  store(v, u);
}
[[gnu::always_inline]] inline Vec3 mid_step_normal(const Vec3& d, const Vec3& dv, double dt) {
  return (d - (0.5 * dt) * dv).normalized();
}
[[gnu::always_inline]] inline Vec3 in_plane(const Vec3& v, const Vec3& n) { return v - v.dot(n) * n; }

}  // namespace agglo
