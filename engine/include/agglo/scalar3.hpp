#pragma once
// A plain three-double vector for the innermost kernels. Eigen's Vector3d packs two of the
// three lanes into an SSE register and pays in shuffles for every cross product; with plain
// scalars the bond kernel runs about a third fewer instructions. Same memory layout as Vec3,
// so loads and stores convert for free.
#include "agglo/types.hpp"

namespace agglo {

struct S3 {
  double x, y, z;
};

inline S3 load(const Vec3& v) { return {v[0], v[1], v[2]}; }
inline void store(Vec3& out, const S3& v) {
  out[0] = v.x;
  out[1] = v.y;
  out[2] = v.z;
}
inline S3 operator+(const S3& a, const S3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline S3 operator-(const S3& a, const S3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline S3 operator-(const S3& a) { return {-a.x, -a.y, -a.z}; }
inline S3 operator*(double s, const S3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline S3& operator+=(S3& a, const S3& b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline double dot(const S3& a, const S3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline double norm2(const S3& a) { return dot(a, a); }
inline S3 cross(const S3& a, const S3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

}  // namespace agglo
