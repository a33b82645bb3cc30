#include "agglo/csv_units.hpp"
#include "agglo/fragments.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/convex_hull_3.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include "agglo/json.hpp"

namespace agglo {

namespace {

Index find(std::vector<Index>& parent, Index x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];  // path halving
    x = parent[x];
  }
  return x;
}

// Hull of a fragment's particle centres (CGAL); volume 0 for fewer than 4 or coplanar points.
void hull_measures(const std::vector<Vec3>& points, double& volume, double& area) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Point = Kernel::Point_3;
  volume = area = 0.0;
  if (points.size() < 4) return;
  std::vector<Point> pts;
  pts.reserve(points.size());
  for (const auto& x : points) pts.emplace_back(x.x(), x.y(), x.z());
  if (CGAL::coplanar(pts[0], pts[1], pts[2], pts[3])) {
    bool all = true;
    for (std::size_t i = 4; i < pts.size() && all; ++i) all = CGAL::coplanar(pts[0], pts[1], pts[2], pts[i]);
    if (all) return;
  }
  CGAL::Surface_mesh<Point> hull;
  CGAL::convex_hull_3(pts.begin(), pts.end(), hull);
  if (CGAL::num_faces(hull) == 0) return;
  // The hull's face order follows heap addresses (one process differs from another), and a sum in
  // another order differs in its last bits: each face's share is computed from its vertices in a
  // canonical rotation, and the shares are summed in sorted order, so that a restarted run's
  // fragment table is the uninterrupted run's, bit for bit. Volume: the tetrahedra from the first
  // input point to each face (divergence theorem); area: the triangles' own.
  const Vec3 origin = points.front();
  std::vector<double> volumes, areas;
  volumes.reserve(hull.number_of_faces());
  areas.reserve(hull.number_of_faces());
  for (const auto f : hull.faces()) {
    std::array<Vec3, 3> v;
    std::size_t k = 0;
    for (const auto h : CGAL::halfedges_around_face(hull.halfedge(f), hull)) {
      if (k == 3) break;
      const Point& q = hull.point(hull.target(h));
      v[k++] = Vec3(q.x(), q.y(), q.z());
    }
    if (k != 3) continue;
    auto less = [](const Vec3& a, const Vec3& b) {
      return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
    };
    const std::size_t first = less(v[1], v[0]) ? (less(v[2], v[1]) ? 2 : 1) : (less(v[2], v[0]) ? 2 : 0);
    std::rotate(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(first), v.end());
    volumes.push_back((v[0] - origin).dot((v[1] - origin).cross(v[2] - origin)) / 6.0);
    areas.push_back(0.5 * (v[1] - v[0]).cross(v[2] - v[0]).norm());
  }
  std::sort(volumes.begin(), volumes.end());
  std::sort(areas.begin(), areas.end());
  for (double x : volumes) volume += x;
  for (double x : areas) area += x;
  volume = std::abs(volume);
}

}  // namespace

std::vector<Index> connected_components(std::size_t particles, const Bonds& bonds) {
  std::vector<Index> parent(particles);
  std::iota(parent.begin(), parent.end(), Index{0});
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    if (bonds.status[k] != BondStatus::intact) continue;
    Index a = find(parent, bonds.a[k]), b = find(parent, bonds.b[k]);
    if (a == b) continue;
    if (a > b) std::swap(a, b);
    parent[b] = a;  // the root is the smallest index: deterministic
  }
  for (std::size_t i = 0; i < particles; ++i) parent[i] = find(parent, static_cast<Index>(i));
  return parent;
}

std::size_t count_fragments(std::size_t particles, const Bonds& bonds) {
  const std::vector<Index> root = connected_components(particles, bonds);
  std::vector<std::uint32_t> size(particles, 0);
  for (Index r : root) ++size[r];
  return static_cast<std::size_t>(std::count_if(size.begin(), size.end(), [](std::uint32_t s) { return s >= 2; }));
}

const std::vector<std::int64_t>& FragmentLabeller::label(const Particles& p, const Bonds& bonds) {
  const std::size_t n = p.size();
  const std::vector<Index> root = connected_components(n, bonds);
  if (labels_.size() != n) {
    // first frame: components numbered in the order of their smallest particle
    labels_.assign(n, -1);
    std::vector<std::int64_t> id_of_root(n, -1);
    for (std::size_t i = 0; i < n; ++i) {
      if (id_of_root[root[i]] < 0) id_of_root[root[i]] = next_id_++;
      labels_[i] = id_of_root[root[i]];
    }
    return labels_;
  }
  // Bonds only break, so every component lies inside one previous fragment. Of the pieces of
  // a previous fragment, the heaviest keeps its id (ties: the one with the smallest particle);
  // the others get new ids in the order of their smallest particle.
  std::vector<double> mass(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) mass[root[i]] += p.mass[i];
  std::map<std::int64_t, Index> heir;  // previous id -> root of the heaviest piece
  for (std::size_t i = 0; i < n; ++i) {
    if (root[i] != i) continue;  // one visit per component, at its smallest particle
    const std::int64_t old = labels_[i];
    auto it = heir.find(old);
    if (it == heir.end() || mass[i] > mass[it->second]) heir[old] = static_cast<Index>(i);
  }
  std::vector<std::int64_t> id_of_root(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (root[i] != i) continue;
    const std::int64_t old = labels_[i];
    id_of_root[i] = heir[old] == i ? old : next_id_++;
  }
  for (std::size_t i = 0; i < n; ++i) labels_[i] = id_of_root[root[i]];
  return labels_;
}

FragmentReport fragment_report(const Particles& p, const std::vector<std::int64_t>& labels, double original_diameter) {
  FragmentReport r;
  std::map<std::int64_t, std::vector<Index>> members;
  for (std::size_t i = 0; i < p.size(); ++i) members[labels[i]].push_back(static_cast<Index>(i));
  for (const auto& [id, list] : members) {
    Fragment f;
    f.id = id;
    f.particles = list.size();
    double volume = 0.0;
    Vec3 momentum = Vec3::Zero();
    std::vector<Vec3> points;
    for (Index i : list) {
      f.mass += p.mass[i];
      volume += 4.0 / 3.0 * pi * std::pow(p.radius[i], 3);
      f.centroid += p.mass[i] * p.position[i];
      momentum += p.mass[i] * p.velocity[i];
      points.push_back(p.position[i]);
    }
    f.centroid /= f.mass;
    f.velocity = momentum / f.mass;
    f.equivalent_diameter = std::cbrt(6.0 * volume / pi);
    if (list.size() > 1) {
      // principal axes of the mass distribution (particles as points plus their own inertia)
      Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
      for (Index i : list) {
        const Vec3 d = p.position[i] - f.centroid;
        inertia += p.mass[i] * d * d.transpose() + Eigen::Matrix3d::Identity() * (0.2 * p.mass[i] * p.radius[i] * p.radius[i]);
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(inertia);
      const Vec3 ev = eig.eigenvalues().cwiseMax(0.0);  // ascending second moments
      if (ev[2] > 0.0) {
        f.aspect_intermediate = std::sqrt(ev[1] / ev[2]);
        f.aspect_short = std::sqrt(ev[0] / ev[2]);
      }
      hull_measures(points, f.hull_volume, f.hull_area);
      if (f.hull_area > 0.0 && f.hull_volume > 0.0)
        f.hull_sphericity = std::cbrt(pi) * std::pow(6.0 * f.hull_volume, 2.0 / 3.0) / f.hull_area;
    } else {
      ++r.debris_count;
    }
    if (list.size() > 1) ++r.fragment_count;
    r.total_mass += f.mass;
    r.fragments.push_back(f);
  }
  std::stable_sort(r.fragments.begin(), r.fragments.end(), [](const Fragment& a, const Fragment& b) {
    return a.mass > b.mass || (a.mass == b.mass && a.id < b.id);
  });
  if (!r.fragments.empty()) r.largest_fragment_mass_fraction = r.fragments.front().mass / r.total_mass;
  // characteristic sizes from the cumulative mass passing, by equivalent diameter
  std::vector<const Fragment*> by_size;
  for (const auto& f : r.fragments) by_size.push_back(&f);
  std::stable_sort(by_size.begin(), by_size.end(),
                   [](const Fragment* a, const Fragment* b) { return a->equivalent_diameter < b->equivalent_diameter; });
  double passing = 0.0;
  bool s10 = false, s50 = false, s90 = false;
  for (const Fragment* f : by_size) {
    passing += f->mass / r.total_mass;
    if (!s10 && passing >= 0.1) { r.d10 = f->equivalent_diameter; s10 = true; }
    if (!s50 && passing >= 0.5) { r.d50 = f->equivalent_diameter; s50 = true; }
    if (!s90 && passing >= 0.9) { r.d90 = f->equivalent_diameter; s90 = true; }
  }
  r.t10 = mass_fraction_finer(r, 0.1 * original_diameter);
  return r;
}

double mass_fraction_finer(const FragmentReport& r, double size) {
  double m = 0.0;
  for (const auto& f : r.fragments)
    if (f.equivalent_diameter < size) m += f.mass;
  return r.total_mass > 0.0 ? m / r.total_mass : 0.0;
}

void write_fragments_csv(const std::string& path, const FragmentReport& r) {
  std::ostringstream text;
  text << "fragment_id,particles,mass,equivalent_diameter,centroid_x,centroid_y,centroid_z,velocity_x,velocity_y,"
          "velocity_z,hull_volume,hull_area,hull_sphericity,aspect_intermediate,aspect_short\n";
  for (const auto& f : r.fragments) {
    text << f.id << ',' << f.particles;
    // a hull's sphericity is undefined without a solid hull (debris, a flat fragment): an empty
    // field, not a 0 that reads as a measured value
    const double sphericity = f.hull_volume > 0.0 ? f.hull_sphericity : std::numeric_limits<double>::quiet_NaN();
    for (double v : {f.mass, f.equivalent_diameter, f.centroid.x(), f.centroid.y(), f.centroid.z(), f.velocity.x(),
                     f.velocity.y(), f.velocity.z(), f.hull_volume, f.hull_area, sphericity, f.aspect_intermediate,
                     f.aspect_short}) {
      text << ',';
      if (std::isfinite(v)) text << format_double(v);
    }
    text << '\n';
  }
  write_csv_with_units(path, text.str());
}

void FragmentLabeller::save_state(StateArchive& archive, const std::string& prefix) const {
  archive.put(prefix + "labels", labels_);
  archive.put_scalar(prefix + "next_id", next_id_);
}

void FragmentLabeller::restore_state(const StateArchive& archive, const std::string& prefix) {
  archive.get(prefix + "labels", labels_);
  next_id_ = archive.scalar<std::int64_t>(prefix + "next_id");
}

}  // namespace agglo
