#pragma once
// Plain three-component vectors for the innermost kernels, generic over the number type:
// `double` (S3), or `double2`, two lanes of an SSE2 register (GCC/Clang vector extension), so
// the bond kernel advances two bonds with one instruction stream. Eigen's Vector3d does not
// vectorise across bonds and pays in shuffles for cross products. Same memory layout as Vec3.
#include <algorithm>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "agglo/types.hpp"

namespace agglo {

using double2 = double __attribute__((vector_size(16)));

inline double vsqrt(double x) { return std::sqrt(x); }
inline double2 vsqrt(double2 x) {
#if defined(__SSE2__)
  return reinterpret_cast<double2>(_mm_sqrt_pd(reinterpret_cast<__m128d>(x)));
#else
  return double2{std::sqrt(x[0]), std::sqrt(x[1])};
#endif
}
inline double vmin(double a, double b) { return std::min(a, b); }
inline double2 vmin(double2 a, double2 b) { return a < b ? a : b; }
inline double vabs(double a) { return std::abs(a); }
inline double2 vabs(double2 a) { return a < 0.0 ? -a : a; }

template <class T>
struct V3 {
  T x, y, z;
};
using S3 = V3<double>;

inline S3 load(const Vec3& v) { return {v[0], v[1], v[2]}; }
inline void store(Vec3& out, const S3& v) {
  out[0] = v.x;
  out[1] = v.y;
  out[2] = v.z;
}
// Two vectors into the two lanes, and a lane back out.
inline V3<double2> load2(const Vec3& a, const Vec3& b) {
  return {double2{a[0], b[0]}, double2{a[1], b[1]}, double2{a[2], b[2]}};
}
inline S3 lane(const V3<double2>& v, int l) { return {v.x[l], v.y[l], v.z[l]}; }

template <class T, class S>
inline V3<T> operator*(S s, const V3<T>& a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class T>
inline V3<T> operator+(const V3<T>& a, const V3<T>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T>
inline V3<T> operator-(const V3<T>& a, const V3<T>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T>
inline V3<T> operator-(const V3<T>& a) {
  return {-a.x, -a.y, -a.z};
}
template <class T>
inline V3<T>& operator+=(V3<T>& a, const V3<T>& b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
template <class T>
inline T dot(const V3<T>& a, const V3<T>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
inline T norm2(const V3<T>& a) {
  return dot(a, a);
}
template <class T>
inline V3<T> cross(const V3<T>& a, const V3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

}  // namespace agglo
