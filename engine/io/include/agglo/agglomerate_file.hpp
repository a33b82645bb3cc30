#pragma once
// Agglomerate files: a specimen saved once and reloaded (the [specimen] cache, `agglo pack --out`,
// a particle file), and the bounds every particle read from a file must meet.
#include <string>

#include "agglo/particles.hpp"

namespace agglo {

// Agglomerate files: CSV (engine particle format) or HDF5 (/particles/position Nx3, radius,
// velocity, angular_velocity; attributes describe how it was built), chosen by extension.
void save_agglomerate(const std::string& path, const Particles& p, const std::string& description = "");
// Reads and checks the file (check_particles_in_bounds).
Particles load_agglomerate(const std::string& path, double density);
// Coordinates farther than this from the origin are an input error: a lump of coal is not a
// kilometre away, and positions near 1e308 overflow every extent and cell index.
inline constexpr double max_coordinate = 1e3;  // m
// What a particle file's particle may be: radii from a nanometre to a metre (beyond, the grid's
// cells and the time step leave double precision), speeds to 10 km/s, spins to 1e9 rad/s.
inline constexpr double min_particle_radius = 1e-9, max_particle_radius = 1.0;  // m
inline constexpr double max_speed = 1e4;                       // m/s
inline constexpr double max_spin = 1e9;                        // rad/s
// Throws InputError naming `source` and the particle for an empty set, a non-finite position or
// velocity, or a coordinate beyond max_coordinate.
void check_particles_in_bounds(const Particles& p, const std::string& source);
// The description attribute of an HDF5 agglomerate ("" for CSV or when absent).
std::string agglomerate_description(const std::string& path);

}  // namespace agglo
