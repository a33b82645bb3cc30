#pragma once
// Linked-cell grid (counting sort of particles into cubic cells) for O(N) pair searches.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "agglo/types.hpp"

namespace agglo::detail {

class CellGrid {
 public:
  // Cells of at least `min_cell` edge; grows the cells if the box would need far more cells
  // than particles (a cloud of debris spread over a large volume).
  void build(const std::vector<Vec3>& x, double min_cell) {
    const std::size_t n = x.size();
    lo_ = Vec3::Constant(0.0);
    Vec3 hi = Vec3::Constant(0.0);
    if (n > 0) {
      lo_ = x[0];
      hi = x[0];
      for (const auto& p : x) {
        lo_ = lo_.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    }
    const Vec3 extent = hi - lo_;
    // a non-finite extent or cell would make the search below loop for ever (NaN compares false)
    if (!extent.allFinite() || !std::isfinite(min_cell) || !(min_cell > 0.0))
      throw SimulationError("cell grid: non-finite particle positions or a cell size of " + std::to_string(min_cell) +
                            " m (a particle blew up, or the input holds positions that overflow)");
    cell_ = min_cell;
    const double max_cells = 4.0 * static_cast<double>(n) + 64.0;
    for (;;) {
      const double cells = (std::floor(extent.x() / cell_) + 1) * (std::floor(extent.y() / cell_) + 1) *
                           (std::floor(extent.z() / cell_) + 1);
      if (cells <= max_cells) break;
      cell_ *= 1.25;
    }
    inverse_cell_ = 1.0 / cell_;
    dims_[0] = static_cast<int>(std::floor(extent.x() * inverse_cell_)) + 1;
    dims_[1] = static_cast<int>(std::floor(extent.y() * inverse_cell_)) + 1;
    dims_[2] = static_cast<int>(std::floor(extent.z() * inverse_cell_)) + 1;
    const std::size_t cells = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
    cell_of_.resize(n);
    cell_start_.assign(cells + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      cell_of_[i] = cell_index(x[i]);
      ++cell_start_[cell_of_[i] + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
    cursor_.assign(cell_start_.begin(), cell_start_.end() - 1);
    particles_.resize(n);
    for (std::size_t i = 0; i < n; ++i) particles_[cursor_[cell_of_[i]]++] = static_cast<Index>(i);
  }

  // Calls f(j) for every particle j > i in the 27 cells around i's cell, in a fixed order.
  template <class F>
  void for_each_candidate(Index i, F&& f) const {
    const Index c = cell_of_[i];
    const int cz = static_cast<int>(c / (static_cast<Index>(dims_[0]) * dims_[1]));
    const int rem = static_cast<int>(c % (static_cast<Index>(dims_[0]) * dims_[1]));
    const int cy = rem / dims_[0];
    const int cx = rem % dims_[0];
    for (int dz = -1; dz <= 1; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= dims_[2]) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= dims_[1]) continue;
        const Index row = (static_cast<Index>(z) * dims_[1] + y) * dims_[0];
        const int x0 = std::max(cx - 1, 0), x1 = std::min(cx + 1, dims_[0] - 1);
        // cells x0..x1 of a row are contiguous in the particle array
        const Index begin = cell_start_[row + x0], end = cell_start_[row + x1 + 1];
        for (Index k = begin; k < end; ++k) {
          const Index j = particles_[k];
          if (j > i) f(j);
        }
      }
    }
  }

 private:
  Index cell_index(const Vec3& p) const {
    int ix = static_cast<int>((p.x() - lo_.x()) * inverse_cell_);
    int iy = static_cast<int>((p.y() - lo_.y()) * inverse_cell_);
    int iz = static_cast<int>((p.z() - lo_.z()) * inverse_cell_);
    ix = std::clamp(ix, 0, dims_[0] - 1);
    iy = std::clamp(iy, 0, dims_[1] - 1);
    iz = std::clamp(iz, 0, dims_[2] - 1);
    return (static_cast<Index>(iz) * dims_[1] + iy) * dims_[0] + ix;
  }

  Vec3 lo_ = Vec3::Zero();
  double cell_ = 1.0, inverse_cell_ = 1.0;
  int dims_[3] = {1, 1, 1};
  std::vector<Index> cell_of_, cell_start_, cursor_, particles_;
};

}  // namespace agglo::detail
