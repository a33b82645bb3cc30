#include "agglo/lattice.hpp"

#include <cmath>

namespace agglo {

namespace {
// Sites a (cell + basis) with |x| <= ball, cells in [-n, n]^3, in (k, j, i) order.
Particles carve(double cell, const std::vector<Vec3>& basis, double radius, double ball, double density) {
  Particles p;
  const int n = static_cast<int>(std::ceil(ball / cell)) + 1;
  for (int k = -n; k <= n; ++k)
    for (int j = -n; j <= n; ++j)
      for (int i = -n; i <= n; ++i)
        for (const Vec3& b : basis) {
          const Vec3 x = cell * (Vec3(i, j, k) + b);
          if (x.norm() <= ball) p.add(x, radius, density);
        }
  return p;
}
}  // namespace

Particles fcc_ball(double radius, double ball, double density) {
  return carve(2.0 * std::sqrt(2.0) * radius, {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}}, radius, ball,
               density);
}

Particles cubic_ball(double radius, double ball, double density) {
  return carve(2.0 * radius, {{0, 0, 0}}, radius, ball, density);
}

Particles cubic_block(int nx, int ny, int nz, double radius, double gap_fraction, double density) {
  Particles p;
  const double a = 2.0 * radius * (1.0 + gap_fraction);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) p.add({a * i, a * j, a * k}, radius, density);
  return p;
}

}  // namespace agglo
