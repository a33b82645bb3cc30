#pragma once
#include <cmath>
#include <limits>

#include "agglo/types.hpp"

namespace agglo {

// A rigid wall translating at a prescribed velocity. By default an infinite plane; particles
// live on the side the normal points to. With jaw_radius > 0 it is a curved loading jaw of the
// ISRM suggested method for the Brazilian test (ISRM 1978, Int. J. Rock Mech. Min. Sci. 15,
// 99-103): a concave circular-cylinder surface of radius jaw_radius, axis along jaw_axis, whose
// deepest point is `point` and whose centre of curvature lies at point + normal * jaw_radius;
// it spans jaw_half_angle on either side of the deepest point. A disc of radius R in a jaw of
// 1.5 R is loaded over an arc that widens as it is pressed, instead of over the one or two
// grains that touch a flat platen.
struct Wall {
  Vec3 point = Vec3::Zero();         // m, a point on the plane (the jaw's deepest point) at t = 0
  Vec3 normal = Vec3::UnitZ();       // unit outward normal (at the jaw's deepest point)
  Vec3 velocity = Vec3::Zero();      // m/s, prescribed translation
  double jaw_radius = 0.0;           // m; 0: a plane
  Vec3 jaw_axis = Vec3::UnitY();     // unit, perpendicular to normal
  double jaw_half_angle = 0.5;       // rad, half the jaw's arc seen from its axis

  [[nodiscard]] Vec3 point_at(double t) const { return point + velocity * t; }

  // Where a particle centre x stands against the surface at time t: `distance` from the centre
  // to the surface along `normal`, the unit surface normal at the nearest point (towards the
  // particle side). Beyond a jaw's arc the distance is infinite (no contact).
  struct Gap {
    double distance;
    Vec3 normal;
  };
  [[nodiscard]] Gap gap(const Vec3& x, double t) const {
    if (jaw_radius <= 0.0) return {(x - point_at(t)).dot(normal), normal};
    const Vec3 d = x - (point_at(t) + jaw_radius * normal);
    const Vec3 radial = d - d.dot(jaw_axis) * jaw_axis;
    const double r = radial.norm();
    if (r == 0.0) return {jaw_radius, normal};
    const Vec3 inward = -radial / r;
    if (inward.dot(normal) < std::cos(jaw_half_angle)) return {std::numeric_limits<double>::infinity(), normal};
    return {jaw_radius - r, inward};
  }

  // The surface normal (towards the particle side) facing a centre x at time t, the jaw's arc
  // not checked: for the mid-step normal of a contact already made.
  [[nodiscard]] Vec3 normal_at(const Vec3& x, double t) const {
    if (jaw_radius <= 0.0) return normal;
    const Vec3 d = x - (point_at(t) + jaw_radius * normal);
    const Vec3 radial = d - d.dot(jaw_axis) * jaw_axis;
    const double r = radial.norm();
    return r == 0.0 ? normal : Vec3(-radial / r);
  }
};

}  // namespace agglo
