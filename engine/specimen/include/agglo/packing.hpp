#pragma once
// Dense random packing of polydisperse spheres by radius expansion inside a box of six walls,
// relaxed with the engine itself (Potyondy & Cundall 2004, sec. 3.1, "compact initial
// assembly"): random centres at a fraction of the final radii, radii grown in stages with
// frictionless contacts and PFC local damping, then either relaxed until the overlaps are small
// (Genesis::relaxed, the target porosity is the result) or brought to a small isotropic stress
// and rid of floaters by growing them into contact (Genesis::isotropic_stress, P&C 2004 sec. 3.1
// steps 2-3: the packing is jammed, with the contact coordination of a dense random packing).
#include <cstdint>
#include <functional>
#include <string>
#include <functional>
#include <vector>

#include "agglo/particles.hpp"
#include "agglo/wall.hpp"

namespace agglo {

enum class Genesis {
  relaxed,           // grown to the target porosity and relaxed (the genesis before 2026-12-17)
  isotropic_stress,  // Potyondy & Cundall 2004: isotropic stress installed, floaters grown
};

struct PackingOptions {
  double radius_min = 0.4e-3;  // m, radii uniform in [radius_min, radius_max]
  double radius_max = 0.6e-3;  // m
  double porosity = 0.38;      // target porosity of the box
  double density = 1540.0;     // kg/m^3
  double modulus = 2.3e9;      // Pa, contact modulus of the packing run
  std::uint64_t seed = 1;
  Genesis genesis = Genesis::relaxed;
  double isotropic_stress = 1e5;  // Pa, Genesis::isotropic_stress: the mean wall pressure installed
  int min_contacts = 3;           // Genesis::isotropic_stress: a particle with fewer is a floater, grown
  // Told how the packing goes: at each stage, and every few seconds while it relaxes (null: silent).
  std::function<void(const std::string&)> progress;
};

struct PackingResult {
  Particles particles;          // at rest
  double porosity = 0.0;        // of the whole box, measured at the end (walls included)
  double interior_porosity = 0.0;  // at least 4 R_max inside the walls, away from their looser layers
  double radius_factor = 1.0;   // final radii / drawn radii (< 1 after shrinking out overlaps)
  double mean_overlap = 0.0;    // mean overlap / smaller radius over touching pairs
  double max_overlap = 0.0;
  std::uint64_t steps = 0;      // engine steps spent
  double isotropic_stress = 0.0;  // Pa, mean wall pressure at the end (Genesis::isotropic_stress)
  std::size_t floaters_grown = 0;  // particles grown into contact (Genesis::isotropic_stress)
  std::size_t floaters_left = 0;   // particles with fewer than min_contacts contacts at the end
  double contact_coordination = 0.0;  // mean contacts per particle away from the walls (4 R_max)
};

// A convex region bounded by walls whose normals point inside.
struct PackingContainer {
  std::vector<Wall> walls;
  Vec3 lo, hi;            // m, bounding box (where initial centres are drawn)
  double volume = 0.0;    // m^3
  // volume of the points at least `depth` inside every wall
  std::function<double(double)> interior_volume;
};

// Throws InputError for bad options (radii, porosity outside (0.3, 0.9), a container too small).
PackingResult pack_container(const PackingContainer& container, const PackingOptions& options);
// The container is the box [lo, hi].
PackingResult pack_box(const Vec3& lo, const Vec3& hi, const PackingOptions& options);

}  // namespace agglo
