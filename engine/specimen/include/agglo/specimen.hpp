#pragma once
#include <functional>
// Building an agglomerate: pack a box around the shape, carve it to the shape, remove
// floaters, and orient it for an impact mode. Bonds are installed afterwards by install_bonds
// with the material's installation gap (the same rule for packed and file specimens).
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "agglo/bonds.hpp"
#include "agglo/packing.hpp"
#include "agglo/particles.hpp"
#include "agglo/shapes.hpp"

namespace agglo {

struct SpecimenOptions {
  double radius_min = 0.4e-3, radius_max = 0.6e-3;  // m
  double porosity = 0.38;        // target of the packing before carving
  double density = 1540.0;       // kg/m^3
  double modulus = 2.3e9;        // Pa, contact modulus of the packing run
  double installation_gap = 1e-4;  // m, neighbours closer than this count (floaters, bonds)
  double installation_gap_ratio = 0.0;  // x min(R_a, R_b), added to installation_gap
  int min_neighbours = 3;        // fewer neighbours within the gap: a floater, removed
  // mean overlap / smaller radius of the packed pairs the specimen keeps: the radii are shrunk
  // uniformly to reach it (0: as packed, about 2e-3)
  double locked_in_overlap = 0.0;
  std::uint64_t seed = 1;
  Genesis genesis = Genesis::relaxed;
  double isotropic_stress = 1e5;  // Pa, Genesis::isotropic_stress
  // The specimen must be dense (checked for every genesis): solid fraction (sphere volumes over
  // the shape's volume) and mean bonded coordination at least these, or it is refused.
  double min_solid_fraction = 0.5;
  double min_coordination = 5.0;
  // Told how the packing goes (PackingOptions::progress) and what carving kept (null: silent).
  std::function<void(const std::string&)> progress;
};

[[nodiscard]] const char* to_string(Genesis genesis);

struct SpecimenReport {
  std::string shape;
  std::size_t packed = 0;             // particles in the packed box
  double packing_porosity = 0.0;      // of the packed box away from its walls, before carving
  double packing_mean_overlap = 0.0;  // mean overlap / smaller radius
  std::size_t carved = 0;             // centres inside the shape
  std::size_t floaters_removed = 0;
  std::size_t particles = 0;          // final
  double porosity = 0.0;              // 1 - particle volume / shape volume, after floaters
  double locked_in_radius_factor = 1.0;  // the uniform shrink of specimen.locked_in_overlap
  double mean_overlap = 0.0;          // of the pairs touching after packing, as the specimen is
  std::string genesis;                // "relaxed" or "isotropic_stress"
  double isotropic_stress = 0.0;      // Pa, installed in the packed box (isotropic_stress genesis)
  std::size_t floaters_grown = 0;     // in the packed box (isotropic_stress genesis)
  std::size_t particles_lost = 0;     // carved but not kept (floaters removed at the surface)
  double solid_fraction = 0.0;        // sphere volumes / shape volume = 1 - porosity
  double contact_coordination = 0.0;  // mean touching neighbours per particle, as bonded
  double bonded_coordination = 0.0;   // mean neighbours within the installation gap (the bonds)
};

struct Specimen {
  Particles particles;  // in the shape's frame: centroid at the origin
  Shape shape;
  SpecimenReport report;
};

// Packs, carves and removes floaters; refuses (InputError) a specimen below
// min_solid_fraction or min_coordination, with the cause. Deterministic: the same options give the same
// particles bit for bit (on any thread count).
Specimen build_specimen(const Shape& shape, const SpecimenOptions& options);

// Fills the report's particles, porosity, solid fraction and coordinations from the particles.
void measure_specimen(SpecimenReport& report, const Particles& particles, const Shape& shape,
                      const SpecimenOptions& options);
// Refuses (InputError, with the cause) a specimen below options.min_solid_fraction or
// options.min_coordination.
void check_dense(const SpecimenReport& report, const SpecimenOptions& options);

// Number of neighbours of each particle with a surface gap below `gap` (+ `gap_ratio` x the
// smaller radius of the pair).
std::vector<int> neighbour_counts(const Particles& p, double gap, double gap_ratio = 0.0);

// Mean bonded coordination: each bond counted at both particles.
double mean_coordination(const Bonds& b, std::size_t particles);

// The rotation that points the chosen feature at -z (the wall below): "face" (a face's
// outward normal), "edge" (centroid to an edge midpoint) or "vertex" (centroid to a vertex).
// A sphere has one mode, "face"; "edge" or "vertex" for it is an InputError.
Eigen::Matrix3d impact_orientation(const Shape& shape, const std::string& mode);

// A rotation drawn uniformly over SO(3) from a seed (Shoemake's quaternion method).
Eigen::Matrix3d random_rotation(std::uint64_t seed);

// Turns positions (about the origin), velocities and spins.
void rotate_particles(Particles& p, const Eigen::Matrix3d& rotation);

}  // namespace agglo
