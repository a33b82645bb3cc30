#pragma once
// Spherical particles as a structure of arrays: one contiguous array per field.
#include <vector>

#include "agglo/types.hpp"

namespace agglo {

struct Particles {
  std::vector<Vec3> position;          // m
  std::vector<Vec3> velocity;          // m/s (half-step velocity inside the leapfrog loop)
  std::vector<Vec3> angular_velocity;  // rad/s
  std::vector<Vec3> force;             // N, rebuilt every step
  std::vector<Vec3> torque;            // N m, rebuilt every step
  std::vector<double> radius;          // m
  std::vector<double> mass;            // kg
  std::vector<double> inertia;         // kg m^2, 2/5 m R^2 for a solid sphere

  [[nodiscard]] std::size_t size() const { return radius.size(); }

  // Appends one particle; mass and inertia follow from density (m = 4/3 pi rho R^3).
  void add(const Vec3& x, double r, double density, const Vec3& v = Vec3::Zero(),
           const Vec3& w = Vec3::Zero());
};

}  // namespace agglo
