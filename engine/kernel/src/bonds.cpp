#include "agglo/bonds.hpp"

#include <algorithm>
#include <numeric>

#include "agglo/cell_grid.hpp"
#include "agglo/material.hpp"
#include "agglo/particles.hpp"
#include "agglo/strength.hpp"

namespace agglo {

std::size_t Bonds::broken_count() const {
  return static_cast<std::size_t>(
      std::count_if(status.begin(), status.end(), [](BondStatus s) { return s != BondStatus::intact; }));
}

std::size_t Bonds::broken_count(BondStatus mode) const {
  return static_cast<std::size_t>(std::count(status.begin(), status.end(), mode));
}

void add_bond(Bonds& bonds, const Particles& p, Index a, Index b, double tensile_strength,
              double cohesion) {
  if (a > b) std::swap(a, b);
  bonds.a.push_back(a);
  bonds.b.push_back(b);
  bonds.rest_length.push_back((p.position[b] - p.position[a]).norm());
  bonds.normal_force.push_back(0.0);
  bonds.shear_force.push_back(Vec3::Zero());
  bonds.twist_moment.push_back(0.0);
  bonds.bending_moment.push_back(Vec3::Zero());
  bonds.tensile_strength.push_back(tensile_strength);
  bonds.cohesion.push_back(cohesion);
  bonds.status.push_back(BondStatus::intact);
  bonds.break_time.push_back(-1.0);
  bonds.strain_rate.push_back(0.0);
}

void finalize_bonds(Bonds& bonds, std::size_t particle_count) {
  const std::size_t m = bonds.size();
  // sort by (a, b) if the caller did not
  std::vector<Index> order(m);
  std::iota(order.begin(), order.end(), Index{0});
  const bool sorted = std::is_sorted(order.begin(), order.end(), [&](Index x, Index y) {
    return std::pair(bonds.a[x], bonds.b[x]) < std::pair(bonds.a[y], bonds.b[y]);
  });
  if (!sorted) {
    std::sort(order.begin(), order.end(), [&](Index x, Index y) {
      return std::pair(bonds.a[x], bonds.b[x]) < std::pair(bonds.a[y], bonds.b[y]);
    });
    auto permute = [&](auto& v) {
      auto copy = v;
      for (std::size_t k = 0; k < m; ++k) v[k] = copy[order[k]];
    };
    permute(bonds.a);
    permute(bonds.b);
    permute(bonds.rest_length);
    permute(bonds.normal_force);
    permute(bonds.shear_force);
    permute(bonds.twist_moment);
    permute(bonds.bending_moment);
    permute(bonds.tensile_strength);
    permute(bonds.cohesion);
    permute(bonds.status);
    permute(bonds.break_time);
    permute(bonds.strain_rate);
  }
  bonds.start.assign(particle_count + 1, 0);
  bonds.b_start.assign(particle_count + 1, 0);
  for (std::size_t k = 0; k < m; ++k) {
    ++bonds.start[bonds.a[k] + 1];
    ++bonds.b_start[bonds.b[k] + 1];
  }
  for (std::size_t i = 0; i < particle_count; ++i) {
    bonds.start[i + 1] += bonds.start[i];
    bonds.b_start[i + 1] += bonds.b_start[i];
  }
  bonds.b_list.resize(m);
  std::vector<Index> cursor(bonds.b_start.begin(), bonds.b_start.end() - 1);
  for (std::size_t k = 0; k < m; ++k) bonds.b_list[cursor[bonds.b[k]]++] = static_cast<Index>(k);
  bonds.strain_rate.resize(m, 0.0);
  bonds.pair.assign(m, Bonds::no_pair);
  bonds.slot_force_b.assign(m, Vec3::Zero());
  bonds.slot_torque_b.assign(m, Vec3::Zero());
  bonds.initial_count = m;
}

Bonds install_bonds(const Particles& p, const BondParameters& bp, std::uint64_t seed) {
  const std::size_t n = p.size();
  double max_radius = 0.0;
  for (double r : p.radius) max_radius = std::max(max_radius, r);
  detail::CellGrid grid;
  grid.build(p.position, 2.0 * max_radius + bp.installation_gap_of(max_radius, max_radius));

  // Strengths keyed by the pair (a, b), not by install order, so a bond keeps its strength
  // however the list is built. Different streams for the two strengths.
  // With the Weibull law the two strengths of a bond share one draw (the same quantile), so the
  // weak bonds are weak in tension and in shear alike: the flaw of the weakest-link picture.
  const bool weibull = bp.strength_distribution == "weibull";
  const std::uint64_t tensile_stream = mix64(seed ^ 0x7465'6e73'696c'6531ULL);
  const auto tensile = make_strength_distribution(bp.strength_distribution, bp.tensile_strength,
                                                  bp.tensile_strength_std, bp.weibull_modulus, tensile_stream);
  const auto cohesion = make_strength_distribution(bp.strength_distribution, bp.cohesion, bp.cohesion_std,
                                                   bp.weibull_modulus,
                                                   weibull ? tensile_stream : mix64(seed ^ 0x636f'6865'7369'6f6eULL));
  Bonds bonds;
  std::vector<Index> partners;
  for (std::size_t ii = 0; ii < n; ++ii) {
    const auto i = static_cast<Index>(ii);
    partners.clear();
    grid.for_each_candidate(i, [&](Index j) {
      const double gap = (p.position[j] - p.position[i]).norm() - p.radius[i] - p.radius[j];
      if (gap < bp.installation_gap_of(p.radius[i], p.radius[j])) partners.push_back(j);
    });
    std::sort(partners.begin(), partners.end());
    for (Index j : partners) {
      const std::uint64_t key = (static_cast<std::uint64_t>(i) << 32) | j;
      add_bond(bonds, p, i, j, tensile->sample(key), cohesion->sample(key));
    }
  }
  finalize_bonds(bonds, n);
  return bonds;
}

Bonds bonds_among(const Bonds& bonds, const std::vector<Index>& new_index, std::size_t particle_count) {
  Bonds out;
  const std::size_t m = bonds.size();
  const FlatJointState& fj = bonds.flat_joint;
  const std::size_t elements = m > 0 && fj.shear.size() % m == 0 ? fj.shear.size() / m : 0;
  auto has = [m](const auto& v) { return v.size() == m && m > 0; };
  for (std::size_t k = 0; k < m; ++k) {
    const Index a = new_index[bonds.a[k]], b = new_index[bonds.b[k]];
    if (a == Bonds::no_pair || b == Bonds::no_pair) continue;
    if (a >= b || a >= particle_count || b >= particle_count)
      throw std::invalid_argument("bonds_among: the subset's indices must increase with the particles' and lie below its size");
    out.a.push_back(a);
    out.b.push_back(b);
    out.rest_length.push_back(bonds.rest_length[k]);
    out.normal_force.push_back(bonds.normal_force[k]);
    out.shear_force.push_back(bonds.shear_force[k]);
    out.twist_moment.push_back(bonds.twist_moment[k]);
    out.bending_moment.push_back(bonds.bending_moment[k]);
    out.tensile_strength.push_back(bonds.tensile_strength[k]);
    out.cohesion.push_back(bonds.cohesion[k]);
    out.status.push_back(bonds.status[k]);
    out.break_time.push_back(bonds.break_time[k]);
    out.strain_rate.push_back(k < bonds.strain_rate.size() ? bonds.strain_rate[k] : 0.0);
    if (has(bonds.acting)) out.acting.push_back(bonds.acting[k]);
    if (has(fj.axis)) out.flat_joint.axis.push_back(fj.axis[k]);
    if (has(fj.bonded)) out.flat_joint.bonded.push_back(fj.bonded[k]);
    if (has(fj.initial)) out.flat_joint.initial.push_back(fj.initial[k]);
    if (has(fj.broken_tensile)) out.flat_joint.broken_tensile.push_back(fj.broken_tensile[k]);
    if (has(fj.broken_shear)) out.flat_joint.broken_shear.push_back(fj.broken_shear[k]);
    for (std::size_t e = 0; e < elements; ++e) out.flat_joint.shear.push_back(fj.shear[k * elements + e]);
  }
  finalize_bonds(out, particle_count);
  return out;
}

void rotate_bonds(Bonds& bonds, const Eigen::Matrix3d& rotation) {
  for (auto& f : bonds.shear_force) f = rotation * f;
  for (auto& t : bonds.bending_moment) t = rotation * t;
  for (auto& x : bonds.flat_joint.axis) x = rotation * x;
  for (auto& f : bonds.flat_joint.shear) f = rotation * f;
}

}  // namespace agglo
