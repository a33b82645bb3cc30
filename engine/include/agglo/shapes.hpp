#pragma once
// The six specimen shapes at equal volume: the sphere and the five Platonic solids, built as
// exact convex polyhedra (CGAL) and scaled to an equal-volume diameter. Volume, area and
// Wadell sphericity are computed from the geometry. CGAL stays inside shapes.cpp.
#include <array>
#include <string>
#include <vector>

#include "agglo/types.hpp"

namespace agglo {

struct ShapeFace {
  Vec3 normal;    // unit, outward
  double offset;  // m: points x with normal . x <= offset are inside
};

struct Shape {
  std::string name;
  bool sphere = false;
  double equivalent_diameter = 0.0;  // m, diameter of the sphere of the same volume
  double volume = 0.0;               // m^3
  double area = 0.0;                 // m^2
  double sphericity = 1.0;           // Wadell: area of the equal-volume sphere / area
  std::vector<Vec3> vertices;        // m, centroid at the origin
  std::vector<std::array<Index, 2>> edges;
  std::vector<ShapeFace> faces;      // one per planar face (not per triangle)

  [[nodiscard]] bool contains(const Vec3& x) const;
  [[nodiscard]] Vec3 centroid() const;  // of the solid (the origin, computed)
  // half-width of the axis-aligned bounding box, m
  [[nodiscard]] Vec3 half_extent() const;
};

// "sphere", "tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron".
const std::vector<std::string>& shape_names();
// Throws InputError for an unknown name or a non-positive diameter.
Shape make_shape(const std::string& name, double equivalent_diameter);

}  // namespace agglo
