#pragma once
// A fragment size distribution in the forms comminution uses: a sqrt(2) sieve series (mass
// retained on and passing each sieve), the JK t-family (t_n, the mass fraction passing a n-th
// of the original size; Napier-Munn et al. 1996) and a fitted Rosin-Rammler curve
// P(x) = 1 - exp(-(x / x63)^n). Sizes are the fragments' equivalent (equal-volume) diameters.
// Sizes near the primary spheres are not resolved: a fragment cannot be smaller than one
// sphere (diameter d), and two spheres already make 1.26 d, so below twice the smallest
// sphere's diameter (resolved_size) the curve shows the spheres, not the material: those sieves
// and t_n are marked unresolved and left out of the fit.
#include <array>
#include <string>
#include <vector>

#include "agglo/fragments.hpp"

namespace agglo {

inline constexpr std::array<int, 6> t_family = {2, 4, 10, 25, 50, 75};

struct SizeDistribution {
  double original_diameter = 0.0;  // m, D0
  double resolution = 0.0;         // m, the smallest primary sphere's diameter
  std::vector<double> sieve;       // m: D0, D0/sqrt(2), ... down to the first below the resolution
  std::vector<double> retained;    // mass fraction between this sieve and the one above (above D0 for the first)
  std::vector<double> passing;     // mass fraction finer than the sieve
  std::array<double, 6> t{};       // t2, t4, t10, t25, t50, t75 (fractions, not percent)
  std::array<bool, 6> t_resolved{};  // D0 / n at or above resolved_size(resolution)
  // Rosin-Rammler over the resolved sieves with 0 < passing < 1 (least squares of
  // ln(-ln(1 - P)) on ln x); NaN (JSON null) when fewer than two such sieves.
  double rosin_rammler_x63 = 0.0;  // m
  double rosin_rammler_n = 0.0;
  std::size_t rosin_rammler_points = 0;
  // Gates-Gaudin-Schuhmann, P = (x / k)^m, over the same sieves (ln P on ln x); NaN likewise.
  double gates_gaudin_schuhmann_k = 0.0;  // m, the size modulus
  double gates_gaudin_schuhmann_m = 0.0;
};

// The finest size a distribution resolves, from the smallest primary sphere's diameter.
inline double resolved_size(double resolution) { return 2.0 * resolution; }

SizeDistribution size_distribution(const FragmentReport& r, double original_diameter, double resolution);

// size_distribution.csv: sieve_m, retained, passing, resolved (1/0: at or above
// resolved_size), at round-trip precision.
void write_size_distribution_csv(const std::string& path, const SizeDistribution& d);

}  // namespace agglo
