#include "agglo/packing.hpp"

#include <cmath>
#include <sstream>

#include "agglo/simulation.hpp"
#include "agglo/strength.hpp"

namespace agglo {

namespace {

// Mean and largest overlap of touching pairs, relative to the smaller radius.
std::pair<double, double> overlap_stats(const Particles& p) {
  NeighbourList near(0.0);
  near.build(p);
  double sum = 0.0, largest = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (Index q = near.start[i]; q < near.start[i + 1]; ++q) {
      const Index j = near.partner[q];
      const double overlap = p.radius[i] + p.radius[j] - (p.position[j] - p.position[i]).norm();
      if (overlap <= 0.0) continue;
      const double rel = overlap / std::min(p.radius[i], p.radius[j]);
      sum += rel;
      largest = std::max(largest, rel);
      ++count;
    }
  return {count ? sum / static_cast<double>(count) : 0.0, largest};
}

void set_radii(Particles& p, const std::vector<double>& radii, double factor, double density) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = radii[i] * factor;
    p.radius[i] = r;
    p.mass[i] = 4.0 / 3.0 * pi * density * r * r * r;
    p.inertia[i] = 0.4 * p.mass[i] * r * r;
    p.velocity[i].setZero();
    p.angular_velocity[i].setZero();
  }
}

}  // namespace

PackingResult pack_box(const Vec3& lo, const Vec3& hi, const PackingOptions& o) {
  PackingContainer c;
  for (int k = 0; k < 3; ++k) {
    Vec3 n = Vec3::Zero();
    n[k] = 1.0;
    c.walls.push_back(Wall{lo, n, Vec3::Zero()});
    c.walls.push_back(Wall{hi, -n, Vec3::Zero()});
  }
  c.lo = lo;
  c.hi = hi;
  const Vec3 size = hi - lo;
  c.volume = size.prod();
  c.interior_volume = [size](double depth) {
    const Vec3 inner = size - Vec3::Constant(2.0 * depth);
    return (inner.array() > 0.0).all() ? inner.prod() : 0.0;
  };
  return pack_container(c, o);
}

namespace {
bool inside(const PackingContainer& c, const Vec3& x, double depth) {
  for (const auto& w : c.walls)
    if ((x - w.point).dot(w.normal) < depth) return false;
  return true;
}
}  // namespace

PackingResult pack_container(const PackingContainer& c, const PackingOptions& o) {
  if (!(o.radius_min > 0.0) || !(o.radius_max >= o.radius_min)) {
    std::ostringstream s;
    s << "packing: radius_min = " << o.radius_min << ", radius_max = " << o.radius_max
      << " (need 0 < radius_min <= radius_max)";
    throw InputError(s.str());
  }
  if (!(o.porosity > 0.3 && o.porosity < 0.9)) {
    std::ostringstream s;
    s << "packing: porosity = " << o.porosity << " is out of reach (need 0.3 < porosity < 0.9)";
    throw InputError(s.str());
  }
  const Vec3 size = c.hi - c.lo;
  if ((size.array() < 4.0 * o.radius_max).any() || c.interior_volume(2.0 * o.radius_max) <= 0.0)
    throw InputError("packing: container smaller than four particle radii");

  // radii uniform in [radius_min, radius_max] until the solid volume is reached
  std::vector<double> radii;
  double solid = 0.0;
  const double target = (1.0 - o.porosity) * c.volume;
  for (std::uint64_t i = 0; solid < target; ++i) {
    const double r = o.radius_min + (o.radius_max - o.radius_min) * uniform_open01(mix64(o.seed) + 4 * i);
    radii.push_back(r);
    solid += 4.0 / 3.0 * pi * r * r * r;
  }
  Particles p;
  const double f0 = 0.3;  // start at 2 % solid: random centres seldom overlap
  for (std::size_t i = 0; i < radii.size(); ++i) {
    const double inset = f0 * radii[i];
    Vec3 x;
    // uniform in the container: draws in the bounding box, keyed by (seed, particle, attempt)
    for (std::uint64_t attempt = 0;; ++attempt) {
      const std::uint64_t key = mix64(mix64(o.seed) + 4 * i + 1) + 3 * attempt;
      for (int k = 0; k < 3; ++k) x[k] = c.lo[k] + size[k] * uniform_open01(key + static_cast<std::uint64_t>(k));
      if (inside(c, x, inset)) break;
    }
    p.add(x, radii[i] * f0, o.density);
  }

  const std::vector<Wall>& walls = c.walls;
  Material m;
  m.density = o.density;
  m.contact.model = ContactModel::linear;
  m.contact.effective_modulus = o.modulus;
  m.contact.stiffness_ratio = 1.0;
  m.contact.friction = 0.0;  // frictionless growth packs densely and isotropically
  m.damping.local = 0.7;
  SimulationOptions so;
  so.safety = 0.4;
  so.runaway_speed = 1e4;  // the few random initial overlaps fling particles apart: not a blow-up

  PackingResult result;
  auto relax = [&](double factor, std::uint64_t steps) {
    set_radii(p, radii, factor, o.density);
    Simulation sim(std::move(p), Bonds{}, walls, m, so);
    sim.run(steps);
    result.steps += steps;
    p = sim.particles();
  };
  // grow in stages, each relaxed, then settle at full size
  const int stages = 10;
  for (int s = 1; s <= stages; ++s) relax(f0 + (1.0 - f0) * s / stages, 120);
  relax(1.0, 600);
  // Then shrink slightly while the overlaps are not small (locked-in stress), as P&C shrink
  // radii to reach a low isotropic stress.
  double factor = 1.0;
  for (int iteration = 0; iteration < 4; ++iteration) {
    const auto [mean, largest] = overlap_stats(p);
    if (mean < 2e-3) break;
    factor *= 1.0 - 0.5 * mean;
    relax(factor, 300);
  }
  set_radii(p, radii, factor, o.density);
  const auto [mean, largest] = overlap_stats(p);
  result.mean_overlap = mean;
  result.max_overlap = largest;
  double volume = 0.0;
  for (double r : p.radius) volume += 4.0 / 3.0 * pi * r * r * r;
  result.porosity = 1.0 - volume / c.volume;
  result.radius_factor = factor;
  const double depth = 4.0 * o.radius_max;
  double inner_solid = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (inside(c, p.position[i], depth)) inner_solid += 4.0 / 3.0 * pi * p.radius[i] * p.radius[i] * p.radius[i];
  const double inner_volume = c.interior_volume(depth);
  if (inner_volume > 0.0) result.interior_porosity = 1.0 - inner_solid / inner_volume;
  result.particles = std::move(p);
  return result;
}

}  // namespace agglo
