#pragma once
// Regular packings of equal spheres: the standard cases of the benchmark and the tests, and
// what users bring from lattice-based tools.
#include "agglo/particles.hpp"

namespace agglo {

// FCC lattice (nearest-neighbour distance 2R, one site at the origin, [001] along z) carved
// to the sites with |x| <= ball: the packing of the peer benchmark in ../shared/bench.
Particles fcc_ball(double radius, double ball, double density);

// Simple cubic lattice (spacing 2R, coordination 6 inside) carved to |x| <= ball.
Particles cubic_ball(double radius, double ball, double density);

// nx * ny * nz spheres on a simple cubic lattice from the origin, spacing 2R(1 + gap_fraction).
Particles cubic_block(int nx, int ny, int nz, double radius, double gap_fraction, double density);

}  // namespace agglo
