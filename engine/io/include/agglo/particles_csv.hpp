#pragma once
// Particles from and to CSV: a header naming the columns, then one particle per line.
// Required columns x, y, z, radius (m); optional vx, vy, vz (m/s) and wx, wy, wz (rad/s).
// Other columns are ignored (packings from other tools carry ids and types).
#include <string>

#include "agglo/particles.hpp"

namespace agglo {

// Throws InputError naming the file, line and column of the first bad value.
Particles read_particles_csv(const std::string& path, double density);

// Throws InputError when two particles overlap by more than `tolerance` times the smaller
// radius, naming both (as 1-based data rows) and the overlap.
void check_overlaps(const Particles& p, double tolerance, const std::string& source);

// Writes x,y,z,radius,vx,vy,vz,wx,wy,wz at round-trip precision, atomically (temp + rename).
void write_particles_csv(const std::string& path, const Particles& p);

}  // namespace agglo
