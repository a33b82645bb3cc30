#pragma once
#include "agglo/types.hpp"

namespace agglo {

// A rigid infinite plane. Particles live on the side the normal points to.
struct Wall {
  Vec3 point = Vec3::Zero();         // m, a point on the plane at t = 0
  Vec3 normal = Vec3::UnitZ();       // unit outward normal
  Vec3 velocity = Vec3::Zero();      // m/s, prescribed translation

  [[nodiscard]] Vec3 point_at(double t) const { return point + velocity * t; }
};

}  // namespace agglo
