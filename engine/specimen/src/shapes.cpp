#include "agglo/shapes.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/convex_hull_3.h>

#include <cmath>
#include <map>

namespace agglo {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

// Vertex sets of the Platonic solids (any scale; the hull is scaled afterwards).
std::vector<Vec3> platonic_vertices(const std::string& name) {
  const double phi = 0.5 * (1.0 + std::sqrt(5.0));
  std::vector<Vec3> v;
  auto signs = [&](double x, double y, double z) {
    for (double sx : {-1.0, 1.0})
      for (double sy : {-1.0, 1.0})
        for (double sz : {-1.0, 1.0}) {
          const Vec3 p(sx * x, sy * y, sz * z);
          bool seen = false;
          for (const auto& q : v) seen = seen || (q - p).norm() < 1e-12;
          if (!seen) v.push_back(p);
        }
  };
  if (name == "tetrahedron") {
    v = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  } else if (name == "cube") {
    signs(1, 1, 1);
  } else if (name == "octahedron") {
    signs(1, 0, 0);
    signs(0, 1, 0);
    signs(0, 0, 1);
  } else if (name == "dodecahedron") {
    signs(1, 1, 1);
    signs(0, 1 / phi, phi);
    signs(1 / phi, phi, 0);
    signs(phi, 0, 1 / phi);
  } else if (name == "icosahedron") {
    signs(0, 1, phi);
    signs(1, phi, 0);
    signs(phi, 0, 1);
  }
  return v;
}

Vec3 to_vec(const Point& p) { return {CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z())}; }

}  // namespace

const std::vector<std::string>& shape_names() {
  static const std::vector<std::string> names = {"sphere", "tetrahedron", "cube", "octahedron", "dodecahedron",
                                                 "icosahedron"};
  return names;
}

bool Shape::contains(const Vec3& x) const {
  if (sphere) return x.norm() <= 0.5 * equivalent_diameter;
  if (cylinder) {
    Vec3 radial = x;
    radial[axis] = 0.0;
    return std::abs(x[axis]) <= 0.5 * length && radial.norm() <= 0.5 * diameter;
  }
  for (const auto& f : faces)
    if (f.normal.dot(x) > f.offset) return false;
  return true;
}

Vec3 Shape::centroid() const {
  if (sphere || cylinder || vertices.empty()) return Vec3::Zero();
  // a Platonic solid's centroid is its vertex centroid
  Vec3 c = Vec3::Zero();
  for (const auto& v : vertices) c += v;
  return c / static_cast<double>(vertices.size());
}

Vec3 Shape::half_extent() const {
  if (sphere) return Vec3::Constant(0.5 * equivalent_diameter);
  if (cylinder) {
    Vec3 h = Vec3::Constant(0.5 * diameter);
    h[axis] = 0.5 * length;
    return h;
  }
  Vec3 h = Vec3::Zero();
  for (const auto& v : vertices) h = h.cwiseMax(v.cwiseAbs());
  return h;
}

Shape make_shape(const std::string& name, double equivalent_diameter) {
  if (!(equivalent_diameter > 0.0) || !std::isfinite(equivalent_diameter))
    throw InputError("shape: equivalent_diameter = " + std::to_string(equivalent_diameter) + " must be > 0");
  Shape s;
  s.name = name;
  s.equivalent_diameter = equivalent_diameter;
  const double target_volume = pi / 6.0 * std::pow(equivalent_diameter, 3);
  if (name == "sphere") {
    s.sphere = true;
    s.volume = target_volume;
    s.area = pi * equivalent_diameter * equivalent_diameter;
    s.sphericity = 1.0;
    return s;
  }
  const std::vector<Vec3> raw = platonic_vertices(name);
  if (raw.empty()) {
    std::string list;
    for (const auto& n : shape_names()) list += (list.empty() ? "" : "|") + n;
    throw InputError("shape: '" + name + "' is not one of " + list);
  }
  std::vector<Point> points;
  for (const auto& p : raw) points.emplace_back(p.x(), p.y(), p.z());
  Mesh hull;
  CGAL::convex_hull_3(points.begin(), points.end(), hull);
  const double raw_volume = CGAL::to_double(PMP::volume(hull));
  const double raw_area = CGAL::to_double(PMP::area(hull));
  const double scale = std::cbrt(target_volume / raw_volume);
  s.volume = raw_volume * scale * scale * scale;
  s.area = raw_area * scale * scale;
  // Wadell: pi^{1/3} (6 V)^{2/3} / A
  s.sphericity = std::cbrt(pi) * std::pow(6.0 * s.volume, 2.0 / 3.0) / s.area;

  // The hull is triangulated: a planar face is the set of triangles sharing an outward normal.
  std::map<Mesh::Vertex_index, Index> vertex_id;
  for (auto v : hull.vertices()) {
    vertex_id[v] = static_cast<Index>(s.vertices.size());
    s.vertices.push_back(scale * to_vec(hull.point(v)));
  }
  std::map<Mesh::Face_index, int> face_of_triangle;
  for (auto f : hull.faces()) {
    std::vector<Vec3> corner;
    for (auto v : hull.vertices_around_face(hull.halfedge(f))) corner.push_back(s.vertices[vertex_id[v]]);
    Vec3 n = (corner[1] - corner[0]).cross(corner[2] - corner[0]).normalized();
    int found = -1;
    for (std::size_t k = 0; k < s.faces.size(); ++k)
      if (s.faces[k].normal.dot(n) > 1.0 - 1e-9) found = static_cast<int>(k);
    if (found < 0) {
      found = static_cast<int>(s.faces.size());
      s.faces.push_back({n, n.dot(corner[0])});
    }
    face_of_triangle[f] = found;
  }
  for (auto e : hull.edges()) {
    const auto h = hull.halfedge(e);
    const int f0 = face_of_triangle[hull.face(h)], f1 = face_of_triangle[hull.face(hull.opposite(h))];
    if (f0 != f1) s.edges.push_back({vertex_id[hull.source(h)], vertex_id[hull.target(h)]});
  }
  return s;
}

Shape make_cylinder(const std::string& name, double diameter, double length, int axis) {
  if (!(diameter > 0.0) || !std::isfinite(diameter) || !(length > 0.0) || !std::isfinite(length))
    throw InputError("shape: " + name + " needs diameter > 0 and length > 0 (got " + std::to_string(diameter) + ", " +
                     std::to_string(length) + ")");
  if (axis < 0 || axis > 2) throw InputError("shape: cylinder axis must be 0, 1 or 2");
  Shape s;
  s.name = name;
  s.cylinder = true;
  s.diameter = diameter;
  s.length = length;
  s.axis = axis;
  const double r = 0.5 * diameter;
  s.volume = pi * r * r * length;
  s.area = 2.0 * pi * r * r + 2.0 * pi * r * length;
  s.equivalent_diameter = std::cbrt(6.0 * s.volume / pi);
  s.sphericity = std::cbrt(pi) * std::pow(6.0 * s.volume, 2.0 / 3.0) / s.area;
  Vec3 n = Vec3::Zero();
  n[axis] = 1.0;
  s.faces.push_back({n, 0.5 * length});
  s.faces.push_back({-n, 0.5 * length});
  return s;
}

}  // namespace agglo
