#pragma once
// The six specimen shapes at equal volume: the sphere and the five Platonic solids, built as
// exact convex polyhedra (CGAL) and scaled to an equal-volume diameter. Volume, area and
// Wadell sphericity are computed from the geometry. CGAL stays inside shapes.cpp.
// The laboratory specimens, a cylinder (uniaxial test) and a disc (Brazilian test, a short
// cylinder), are circular cylinders given by diameter and length along an axis.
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
  bool cylinder = false;             // "cylinder" or "disc": a circular cylinder
  double diameter = 0.0;             // m, cylinder diameter
  double length = 0.0;               // m, cylinder length (height, or disc thickness) along `axis`
  int axis = 2;                      // 0, 1, 2: x, y, z
  double equivalent_diameter = 0.0;  // m, diameter of the sphere of the same volume
  double volume = 0.0;               // m^3
  double area = 0.0;                 // m^2
  double sphericity = 1.0;           // Wadell: area of the equal-volume sphere / area
  std::vector<Vec3> vertices;        // m, centroid at the origin
  std::vector<std::array<Index, 2>> edges;
  std::vector<ShapeFace> faces;      // one per planar face (not per triangle); a cylinder's two ends

  [[nodiscard]] bool contains(const Vec3& x) const;
  [[nodiscard]] Vec3 centroid() const;  // of the solid (the origin, computed)
  // half-width of the axis-aligned bounding box, m
  [[nodiscard]] Vec3 half_extent() const;
};

// "sphere", "tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron".
const std::vector<std::string>& shape_names();
// Throws InputError for an unknown name or a non-positive diameter.
Shape make_shape(const std::string& name, double equivalent_diameter);
// A circular cylinder centred at the origin ("cylinder" or "disc"; the name is kept), its
// axis along x (0), y (1) or z (2). Throws InputError for a non-positive size.
Shape make_cylinder(const std::string& name, double diameter, double length, int axis);

}  // namespace agglo
