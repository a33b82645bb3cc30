#include "agglo/specimen.hpp"


#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "agglo/cell_grid.hpp"
#include "agglo/json.hpp"
#include "agglo/packing.hpp"
#include "agglo/strength.hpp"

namespace agglo {

namespace {

// The pairs that overlap, and the mean of their overlaps / smaller radius after scaling every
// radius by f about its centre (a pair that separates counts as 0).
struct TouchingPairs {
  std::vector<double> sum_radii, distance, min_radius;
  [[nodiscard]] double mean_overlap(double f) const {
    if (distance.empty()) return 0.0;
    double s = 0.0;
    for (std::size_t k = 0; k < distance.size(); ++k) s += std::max(0.0, f * sum_radii[k] - distance[k]) / (f * min_radius[k]);
    return s / static_cast<double>(distance.size());
  }
};

TouchingPairs touching_pairs(const Particles& p) {
  double max_radius = 0.0;
  for (double r : p.radius) max_radius = std::max(max_radius, r);
  detail::CellGrid grid;
  grid.build(p.position, 2.0 * max_radius);
  TouchingPairs t;
  for (std::size_t ii = 0; ii < p.size(); ++ii) {
    const auto i = static_cast<Index>(ii);
    grid.for_each_candidate(i, [&](Index j) {
      const double d = (p.position[j] - p.position[i]).norm();
      if (d < p.radius[i] + p.radius[j]) {
        t.sum_radii.push_back(p.radius[i] + p.radius[j]);
        t.distance.push_back(d);
        t.min_radius.push_back(std::min(p.radius[i], p.radius[j]));
      }
    });
  }
  return t;
}

}  // namespace

const char* to_string(Genesis genesis) {
  return genesis == Genesis::isotropic_stress ? "isotropic_stress" : "relaxed";
}

std::vector<int> neighbour_counts(const Particles& p, double gap, double gap_ratio) {
  double max_radius = 0.0;
  for (double r : p.radius) max_radius = std::max(max_radius, r);
  detail::CellGrid grid;
  grid.build(p.position, 2.0 * max_radius + std::max(0.0, gap + gap_ratio * max_radius));
  std::vector<int> count(p.size(), 0);
  for (std::size_t ii = 0; ii < p.size(); ++ii) {
    const auto i = static_cast<Index>(ii);
    grid.for_each_candidate(i, [&](Index j) {
      if ((p.position[j] - p.position[i]).norm() - p.radius[i] - p.radius[j] <
          gap + gap_ratio * std::min(p.radius[i], p.radius[j])) {
        ++count[i];
        ++count[j];
      }
    });
  }
  return count;
}

double mean_coordination(const Bonds& b, std::size_t particles) {
  return particles ? 2.0 * static_cast<double>(b.size()) / static_cast<double>(particles) : 0.0;
}

namespace {
Particles subset(const Particles& p, const std::vector<char>& keep) {
  Particles out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!keep[i]) continue;
    out.position.push_back(p.position[i]);
    out.velocity.push_back(p.velocity[i]);
    out.angular_velocity.push_back(p.angular_velocity[i]);
    out.force.push_back(Vec3::Zero());
    out.torque.push_back(Vec3::Zero());
    out.radius.push_back(p.radius[i]);
    out.mass.push_back(p.mass[i]);
    out.inertia.push_back(p.inertia[i]);
  }
  return out;
}
}  // namespace

void measure_specimen(SpecimenReport& r, const Particles& p, const Shape& shape, const SpecimenOptions& o) {
  double volume = 0.0;
  for (double radius : p.radius) volume += 4.0 / 3.0 * pi * radius * radius * radius;
  r.particles = p.size();
  r.porosity = 1.0 - volume / shape.volume;
  r.solid_fraction = volume / shape.volume;
  auto mean = [](const std::vector<int>& v) {
    double sum = 0.0;
    for (int x : v) sum += x;
    return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
  };
  r.contact_coordination = mean(neighbour_counts(p, 0.0));
  r.bonded_coordination = mean(neighbour_counts(p, o.installation_gap, o.installation_gap_ratio));
}

void check_dense(const SpecimenReport& r, const SpecimenOptions& o) {
  const bool solid = r.solid_fraction >= o.min_solid_fraction;
  const bool coordinated = r.bonded_coordination >= o.min_coordination;
  if (solid && coordinated) return;
  std::ostringstream m;
  m << "specimen: the " << r.shape << " is not dense: ";
  if (!solid) m << "solid fraction " << format_double(r.solid_fraction) << " < " << format_double(o.min_solid_fraction);
  if (!solid && !coordinated) m << " and ";
  if (!coordinated)
    m << "mean bonded coordination " << format_double(r.bonded_coordination) << " < "
      << format_double(o.min_coordination);
  m << " (" << r.particles << " particles kept of " << r.carved << " carved, " << r.particles_lost
    << " lost as floaters; contact coordination " << format_double(r.contact_coordination) << "; genesis \""
    << r.genesis << "\", material.bond.installation_gap = " << format_double(o.installation_gap) << " m";
  if (o.installation_gap_ratio > 0.0) m << " + " << format_double(o.installation_gap_ratio) << " R";
  m << "). ";
  if (o.genesis == Genesis::relaxed)
    m << "The relaxed packing is not jammed: its contacts are too few for a small installation gap. Use "
         "specimen.genesis = \"isotropic_stress\" (Potyondy & Cundall's genesis), or raise the installation gap";
  else
    m << "Too few particles for their size (the surface's share of them is large), or an installation gap "
         "that is too small: raise specimen.equivalent_diameter or the installation gap";
  throw InputError(m.str());
}

Specimen build_specimen(const Shape& shape, const SpecimenOptions& o) {
  if (o.min_neighbours < 0)
    throw InputError("specimen: min_neighbours = " + std::to_string(o.min_neighbours) + " must be >= 0");
  Specimen s;
  s.shape = shape;
  s.report.shape = shape.name;
  // The container holds the shape with a margin of three largest diameters, so the layers
  // its walls order are carved away: the shape itself pushed out by the margin (its faces all
  // touch an insphere, so the container is the shape scaled about its centre), or a cube
  // around a sphere.
  const double margin = 6.0 * o.radius_max;
  PackingContainer container;
  const Vec3 centre = shape.centroid();
  if (shape.cylinder) {
    // A box around the cylinder: its ends are walls flush with the specimen's end faces (the
    // platens of a laboratory test meet a flat packed face, as in PFC's specimen genesis), its
    // sides pushed out by the margin and carved to the circle.
    Vec3 half = Vec3::Constant(0.5 * shape.diameter + margin);
    half[shape.axis] = 0.5 * shape.length;
    for (int k = 0; k < 3; ++k) {
      Vec3 n = Vec3::Zero();
      n[k] = 1.0;
      container.walls.push_back(Wall{centre - half[k] * n, n, Vec3::Zero()});
      container.walls.push_back(Wall{centre + half[k] * n, -n, Vec3::Zero()});
    }
    container.volume = (2.0 * half).prod();
    container.interior_volume = [half](double depth) {
      const Vec3 inner = 2.0 * (half - Vec3::Constant(depth));
      return (inner.array() > 0.0).all() ? inner.prod() : 0.0;
    };
    container.lo = centre - half;
    container.hi = centre + half;
  } else if (shape.sphere) {
    const double half = 0.5 * shape.equivalent_diameter + margin;
    for (int k = 0; k < 3; ++k) {
      Vec3 n = Vec3::Zero();
      n[k] = 1.0;
      container.walls.push_back(Wall{centre - half * n, n, Vec3::Zero()});
      container.walls.push_back(Wall{centre + half * n, -n, Vec3::Zero()});
    }
    container.volume = std::pow(2.0 * half, 3);
    container.interior_volume = [half](double depth) { return depth < half ? std::pow(2.0 * (half - depth), 3) : 0.0; };
  } else {
    const double inradius = shape.faces.front().offset;
    const double r = inradius + margin;
    for (const auto& f : shape.faces) container.walls.push_back(Wall{centre + r * f.normal, -f.normal, Vec3::Zero()});
    const double volume = shape.volume * std::pow(r / inradius, 3);
    container.volume = volume;
    container.interior_volume = [volume, r](double depth) { return depth < r ? volume * std::pow((r - depth) / r, 3) : 0.0; };
  }
  if (!shape.cylinder) {
    const double grow = shape.sphere ? 1.0 : (shape.faces.front().offset + margin) / shape.faces.front().offset;
    const Vec3 half_box = shape.sphere ? Vec3(Vec3::Constant(0.5 * shape.equivalent_diameter + margin))
                                       : Vec3(grow * shape.half_extent());
    container.lo = centre - half_box;
    container.hi = centre + half_box;
  }
  PackingOptions po;
  po.radius_min = o.radius_min;
  po.radius_max = o.radius_max;
  po.porosity = o.porosity;
  po.density = o.density;
  po.modulus = o.modulus;
  po.seed = o.seed;
  po.genesis = o.genesis;
  po.isotropic_stress = o.isotropic_stress;
  po.min_contacts = o.min_neighbours;
  po.progress = o.progress;
  s.report.genesis = to_string(o.genesis);
  PackingResult packed = pack_container(container, po);
  s.report.packed = packed.particles.size();
  s.report.packing_porosity = packed.interior_porosity;
  s.report.packing_mean_overlap = packed.mean_overlap;
  s.report.isotropic_stress = packed.isotropic_stress;
  s.report.floaters_grown = packed.floaters_grown;

  std::vector<char> keep(packed.particles.size());
  for (std::size_t i = 0; i < keep.size(); ++i) keep[i] = shape.contains(packed.particles.position[i]) ? 1 : 0;
  Particles carved = subset(packed.particles, keep);
  s.report.carved = carved.size();
  if (carved.size() == 0)
    throw InputError("specimen: no particle is left after carving " + shape.name +
                     "; the equivalent diameter is too small for the particle radii");

  // Floaters: removing one can leave a neighbour short, so repeat until none is left.
  for (;;) {
    const std::vector<int> count = neighbour_counts(carved, o.installation_gap, o.installation_gap_ratio);
    std::vector<char> stay(carved.size());
    std::size_t removed = 0;
    for (std::size_t i = 0; i < carved.size(); ++i) {
      stay[i] = count[i] >= o.min_neighbours ? 1 : 0;
      removed += stay[i] ? 0 : 1;
    }
    if (removed == 0) break;
    s.report.floaters_removed += removed;
    carved = subset(carved, stay);
  }
  if (o.progress) {
    std::ostringstream m;
    m << s.report.carved << " of " << s.report.packed << " carved to the " << shape.name << ", "
      << s.report.floaters_removed << " floaters removed";
    o.progress(m.str());
  }
  if (carved.size() == 0) {
    std::ostringstream m;
    m << "specimen: floater removal left no particle of the " << s.report.carved << " carved in the " << shape.name
      << ": every one had fewer than specimen.min_neighbours = " << o.min_neighbours
      << " neighbours within material.bond.installation_gap = " << format_double(o.installation_gap)
      << " m (the packing's porosity is " << format_double(packed.interior_porosity) << "): the specimen is not dense. "
      << (o.genesis == Genesis::relaxed
              ? "The relaxed packing is not jammed: use specimen.genesis = \"isotropic_stress\" (Potyondy & Cundall's "
                "genesis), lower min_neighbours, or raise the installation gap"
              : "Lower min_neighbours, or raise the installation gap");
    throw InputError(m.str());
  }
  // The packing's overlaps press the specimen apart once it is carved; the bonds then carry that
  // locked-in stress from the start. Potyondy & Cundall (2004, sec. 3.1) keep it small against the
  // strength by shrinking the radii before bonding; a weak material needs it smaller than the
  // packing leaves (~2e-3 of the radius: E_c x 1e-3 per contact). The shrink is uniform, about
  // each centre, so the bond network (pairs within the installation gap) keeps all but the pairs
  // whose gap was within the shrink (~2e-6 m) of the installation gap (under 1 %).
  const TouchingPairs touching = touching_pairs(carved);
  if (o.locked_in_overlap > 0.0 && touching.mean_overlap(1.0) > o.locked_in_overlap) {
    double lo = 0.9, hi = 1.0;  // mean_overlap rises with f; at 0.9 every packed overlap (< 10 %) is gone
    for (int k = 0; k < 60; ++k) {
      const double mid = 0.5 * (lo + hi);
      (touching.mean_overlap(mid) > o.locked_in_overlap ? hi : lo) = mid;
    }
    for (std::size_t i = 0; i < carved.size(); ++i) {
      const double r = carved.radius[i] * lo;
      carved.radius[i] = r;
      carved.mass[i] = 4.0 / 3.0 * pi * o.density * r * r * r;
      carved.inertia[i] = 0.4 * carved.mass[i] * r * r;
    }
    s.report.locked_in_radius_factor = lo;
    s.report.mean_overlap = touching.mean_overlap(lo);
  } else {
    s.report.mean_overlap = touching.mean_overlap(1.0);
  }
  s.report.particles_lost = s.report.carved - carved.size();
  measure_specimen(s.report, carved, shape, o);
  check_dense(s.report, o);
  s.particles = std::move(carved);
  return s;
}

Eigen::Matrix3d impact_orientation(const Shape& shape, const std::string& mode) {
  if (shape.sphere) {
    if (mode != "face")
      throw InputError("impact: a sphere has one impact mode; mode = \"" + mode + "\" asks for an " + mode +
                       " it does not have (use \"face\")");
    return Eigen::Matrix3d::Identity();
  }
  Vec3 feature;
  if (shape.cylinder && mode == "edge") {
    // a point of the rim where an end face meets the side
    Vec3 radial = Vec3::Zero();
    radial[(shape.axis + 1) % 3] = 0.5 * shape.diameter;
    feature = radial + shape.faces.at(0).offset * shape.faces.at(0).normal;
  } else if (shape.cylinder && mode == "vertex") {
    throw InputError("impact: a " + shape.name + " has no vertex; mode = \"vertex\" does not apply (use face or edge)");
  } else if (mode == "face") {
    feature = shape.faces.at(0).normal;
  } else if (mode == "edge") {
    const auto& e = shape.edges.at(0);
    feature = 0.5 * (shape.vertices[e[0]] + shape.vertices[e[1]]) - shape.centroid();
  } else if (mode == "vertex") {
    feature = shape.vertices.at(0) - shape.centroid();
  } else {
    throw InputError("impact: mode = \"" + mode + "\" is not one of face|edge|vertex");
  }
  return Eigen::Quaterniond::FromTwoVectors(feature.normalized(), -Vec3::UnitZ()).toRotationMatrix();
}

Eigen::Matrix3d random_rotation(std::uint64_t seed) {
  // Shoemake 1992, "Uniform random rotations": three uniforms give a uniform unit quaternion.
  const double u1 = uniform_open01(mix64(seed) + 1), u2 = uniform_open01(mix64(seed) + 2),
               u3 = uniform_open01(mix64(seed) + 3);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(a * std::sin(2 * pi * u2), a * std::cos(2 * pi * u2), b * std::sin(2 * pi * u3),
                             b * std::cos(2 * pi * u3));
  return q.normalized().toRotationMatrix();
}

void rotate_particles(Particles& p, const Eigen::Matrix3d& rotation) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.position[i] = rotation * p.position[i];
    p.velocity[i] = rotation * p.velocity[i];
    p.angular_velocity[i] = rotation * p.angular_velocity[i];
  }
}

}  // namespace agglo
