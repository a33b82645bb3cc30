#include "agglo/packing.hpp"

#include <algorithm>
#include <iomanip>
#include <chrono>
#include <cmath>
#include <sstream>

#include "agglo/cell_grid.hpp"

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

// Surface gaps |x_j - x_i| - R_i - R_j below `reach` of every particle to its neighbours.
std::vector<std::vector<double>> neighbour_gaps(const Particles& p, double reach) {
  double max_radius = 0.0;
  for (double r : p.radius) max_radius = std::max(max_radius, r);
  detail::CellGrid grid;
  grid.build(p.position, 2.0 * max_radius + reach);
  std::vector<std::vector<double>> gaps(p.size());
  for (std::size_t ii = 0; ii < p.size(); ++ii) {
    const auto i = static_cast<Index>(ii);
    grid.for_each_candidate(i, [&](Index j) {
      const double gap = (p.position[j] - p.position[i]).norm() - p.radius[i] - p.radius[j];
      if (gap < reach) {
        gaps[i].push_back(gap);
        gaps[j].push_back(gap);
      }
    });
  }
  return gaps;
}

// Mean stress of the packing's linear, frictionless contacts (PFC linear model, k_n = pi
// min(R)^2 E_c / (R_a + R_b)) in the region `inner` of volume `volume`: -trace(sigma) / 3 with
// sigma = (1/V) sum f (x) l over the pairs whose both centres lie in it (Christoffersen et al.
// 1981; the measurement sphere of P&C 2004 sec. 3.1), compression positive.
template <class Inside>
double mean_stress(const Particles& p, double modulus, const Inside& inner, double volume) {
  if (!(volume > 0.0)) return 0.0;
  NeighbourList near(0.0);
  near.build(p);
  double sum = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!inner(p.position[i])) continue;
    for (Index q = near.start[i]; q < near.start[i + 1]; ++q) {
      const Index j = near.partner[q];
      if (!inner(p.position[j])) continue;
      const double d = (p.position[j] - p.position[i]).norm();
      const double overlap = p.radius[i] + p.radius[j] - d;
      if (overlap <= 0.0) continue;
      const double r = std::min(p.radius[i], p.radius[j]);
      sum += pi * r * r * modulus / (p.radius[i] + p.radius[j]) * overlap * d;
    }
  }
  return sum / (3.0 * volume);
}

int contacts(const std::vector<double>& gaps) {
  return static_cast<int>(std::count_if(gaps.begin(), gaps.end(), [](double g) { return g < 0.0; }));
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

// How deep below the walls the stress and the porosity are measured: 4 R_max, past the walls'
// ordered layers, where that leaves an interior at least 6 R_max across; less in a smaller
// container (a Brazilian disc's, a few particles thick), down to the whole container. Without it
// a small container measured nothing (stress 0 however far its radii grew).
double measure_depth(const PackingContainer& c, double radius_max) {
  const double smallest = (c.hi - c.lo).minCoeff();
  return std::clamp(0.5 * (smallest - 6.0 * radius_max), 0.0, 4.0 * radius_max);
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
  if (o.genesis == Genesis::isotropic_stress) {
    if (!(o.isotropic_stress > 0.0 && o.isotropic_stress < 0.01 * o.modulus)) {
      std::ostringstream s;
      s << "packing: isotropic_stress = " << o.isotropic_stress << " Pa (need 0 < isotropic_stress < 1 % of the "
        << "contact modulus, " << 0.01 * o.modulus << " Pa)";
      throw InputError(s.str());
    }
  }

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
  const auto started = std::chrono::steady_clock::now();
  auto last_report = started;
  const auto report = [&](const std::string& what) {
    if (!o.progress) return;
    last_report = std::chrono::steady_clock::now();
    std::ostringstream s;
    s << what << " (" << result.steps << " steps, " << std::fixed << std::setprecision(1)
      << std::chrono::duration<double>(last_report - started).count() << " s)";
    o.progress(s.str());
  };
  {
    std::ostringstream s;
    s << p.size() << " spheres placed in the container at 30 % of their radii";
    report(s.str());
  }
  // Relaxes at radii `factor` x radii for `steps` and returns the mean stress away from the
  // walls (their ordered layers), 4 R_max deep.
  const double stress_depth = measure_depth(c, o.radius_max);
  const auto interior = [&](const Vec3& x) { return inside(c, x, stress_depth); };
  const double interior_volume = c.interior_volume(stress_depth);
  // With `settle`, goes on in chunks of `steps` (at most 10) until the stress changes by less
  // than 5 % of the target over one (once it is below 3 x the target): near jamming the packing
  // relaxes slowly.
  auto relax = [&](double factor, std::uint64_t steps, bool settle = false) {
    set_radii(p, radii, factor, o.density);
    Simulation sim(std::move(p), Bonds{}, walls, m, so);
    sim.run(steps);
    result.steps += steps;
    double stress = mean_stress(sim.particles(), o.modulus, interior, interior_volume);
    for (int chunk = 1; settle && stress < 3.0 * o.isotropic_stress && chunk < 10; ++chunk) {
      sim.run(steps);
      result.steps += steps;
      const double next = mean_stress(sim.particles(), o.modulus, interior, interior_volume);
      const bool settled = std::abs(next - stress) < 0.05 * o.isotropic_stress;
      stress = next;
      if (settled) break;
    }
    p = sim.particles();
    // a line every five seconds while the packing relaxes toward its target
    if (o.progress && std::chrono::steady_clock::now() - last_report > std::chrono::seconds(5)) {
      std::ostringstream s;
      s << "relaxing at " << std::setprecision(4) << factor << " x the radii, mean stress " << std::setprecision(3)
        << stress << " Pa";
      report(s.str());
    }
    return stress;
  };
  // grow in stages, each relaxed, then settle at full size
  const int stages = 10;
  for (int s = 1; s <= stages; ++s) relax(f0 + (1.0 - f0) * s / stages, 120);
  double pressure = relax(1.0, 600);
  {
    std::ostringstream s;
    s << "grown to full size, mean stress " << std::setprecision(3) << pressure << " Pa";
    report(s.str());
  }
  double factor = 1.0;
  if (o.genesis == Genesis::relaxed) {
    // Shrink slightly while the overlaps are not small (locked-in stress), as P&C shrink
    // radii to reach a low isotropic stress.
    for (int iteration = 0; iteration < 4; ++iteration) {
      const auto [mean, largest] = overlap_stats(p);
      if (mean < 2e-3) break;
      factor *= 1.0 - 0.5 * mean;
      relax(factor, 300);
    }
  } else {
    const double stress_target = o.isotropic_stress;
    // P&C 2004 sec. 3.1 step 2: the radii change uniformly until the isotropic stress is the
    // target. The target is a strain of ~1e-5 above the jamming point, where the packing relaxes
    // ever more slowly; approached from below a relaxed, unjammed packing would carry nothing and
    // keep too few contacts, so it is approached from above, as the grown packing is: secant steps
    // on the stress's response to ln(factor), under-relaxed by half and at most 1 % of the radii
    // (0.2 % within 10 x the target), each relaxed until the stress is steady, until the stress is
    // within a factor 2 of the target. A packing that fell below a tenth of it (not jammed) grows
    // back in steps of 0.05 %, one that ends below half of it in steps of 0.02 %: it lands within
    // a factor 4 of the target, as near jamming the stress responds to the radii in jumps.
    double previous_factor = 0.0, previous_pressure = 0.0;
    auto approach = [&](double until) {
      for (int k = 0; k < 40 && pressure > until * stress_target; ++k) {
        if (pressure < 0.1 * stress_target) {
          pressure = relax(factor *= 1.0005, 300, true);
          previous_factor = 0.0;
          continue;
        }
        // a first guess of d stress / d ln(factor): 3 E_c (a dense packing of linear springs
        // has a bulk modulus near E_c)
        double slope = 3.0 * o.modulus;
        if (previous_factor > 0.0 && previous_factor != factor) {
          const double secant = (pressure - previous_pressure) / std::log(factor / previous_factor);
          if (secant > 0.0) slope = secant;
        }
        const double limit = pressure > 10.0 * stress_target ? 1e-2 : 2e-3;
        const double change = std::clamp(0.5 * (stress_target - pressure) / slope, -limit, limit);
        previous_factor = factor;
        previous_pressure = pressure;
        factor *= std::exp(change);
        pressure = relax(factor, 300, true);
      }
    };
    for (int k = 0; pressure < 0.1 * stress_target && k < 100; ++k) pressure = relax(factor *= 1.002, 300);
    approach(30.0);
    // Step 3, at 30 x the target, where the packing relaxes fast: floaters (fewer than
    // min_contacts contacts) are grown, each to touch its min_contacts-th nearest neighbour, and
    // the packing relaxed, until none is left (a floater that touches its neighbours may move off
    // them while the packing relaxes: grown again). Those within 2 R_max of a wall lean on it and
    // are carved away: not counted.
    std::vector<char> grown(p.size(), 0);
    const double depth = 2.0 * o.radius_max;
    for (int round = 0; round < 6 && o.min_contacts > 0; ++round) {
      const auto gaps = neighbour_gaps(p, o.radius_max);
      std::size_t floaters = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (!inside(c, p.position[i], depth) || contacts(gaps[i]) >= o.min_contacts) continue;
        ++floaters;
        grown[i] = 1;
        std::vector<double> g = gaps[i];
        const auto k = static_cast<std::size_t>(o.min_contacts - 1);
        // no neighbour within reach: grow by the reach and look again next round
        double needed = o.radius_max;
        if (g.size() > k) {
          std::nth_element(g.begin(), g.begin() + static_cast<std::ptrdiff_t>(k), g.end());
          needed = g[k];
        }
        // into contact by 1e-4 of its radius; at most half its radius a round
        const double grow = std::min(needed + 1e-4 * p.radius[i], 0.5 * p.radius[i]);
        radii[i] *= 1.0 + grow / p.radius[i];
      }
      if (floaters == 0) break;
      pressure = relax(factor, 300);
    }
    result.floaters_grown = static_cast<std::size_t>(std::count(grown.begin(), grown.end(), 1));
    previous_factor = 0.0;
    approach(2.0);
    for (int k = 0; pressure < 0.5 * stress_target && k < 20; ++k) pressure = relax(factor *= 1.0002, 300, true);
    const auto gaps = neighbour_gaps(p, 0.0);
    std::size_t counted = 0, touching = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!inside(c, p.position[i], 4.0 * o.radius_max)) continue;
      const int n = contacts(gaps[i]);
      ++counted;
      touching += static_cast<std::size_t>(n);
      if (n < o.min_contacts) ++result.floaters_left;
    }
    result.contact_coordination = counted ? static_cast<double>(touching) / static_cast<double>(counted) : 0.0;
    result.isotropic_stress = pressure;
  }
  set_radii(p, radii, factor, o.density);
  {
    std::ostringstream s;
    s << (o.genesis == Genesis::isotropic_stress ? "jammed at the isotropic stress, " : "relaxed, ")
      << "mean stress " << std::setprecision(3) << pressure << " Pa";
    report(s.str());
  }
  const auto [mean, largest] = overlap_stats(p);
  result.mean_overlap = mean;
  result.max_overlap = largest;
  double volume = 0.0;
  for (double r : p.radius) volume += 4.0 / 3.0 * pi * r * r * r;
  result.porosity = 1.0 - volume / c.volume;
  result.radius_factor = factor;
  const double depth = measure_depth(c, o.radius_max);
  double inner_solid = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (inside(c, p.position[i], depth)) inner_solid += 4.0 / 3.0 * pi * p.radius[i] * p.radius[i] * p.radius[i];
  const double inner_volume = c.interior_volume(depth);
  if (inner_volume > 0.0) result.interior_porosity = 1.0 - inner_solid / inner_volume;
  result.particles = std::move(p);
  return result;
}

}  // namespace agglo
