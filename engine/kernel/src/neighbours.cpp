#include "agglo/neighbours.hpp"

#include <algorithm>

namespace agglo {

void NeighbourList::build(const Particles& p) {
  const std::size_t n = p.size();
  double max_radius = 0.0;
  for (double r : p.radius) max_radius = std::max(max_radius, r);
  grid_.build(p.position, 2.0 * max_radius + skin_);

  std::swap(old_start_, start);
  std::swap(old_partner_, partner);
  std::swap(old_shear_, shear);
  std::swap(old_rolling_, rolling);
  std::swap(old_state_, state);
  const bool have_history = old_start_.size() == n + 1;

  const auto& x = p.position;
  const auto& r = p.radius;
  const double skin = skin_;
  count_.resize(n);
  const auto ni = static_cast<std::int64_t>(n);
#pragma omp parallel for schedule(static) if (ni > parallel_threshold())
  for (std::int64_t ii = 0; ii < ni; ++ii) {
    const auto i = static_cast<Index>(ii);
    Index c = 0;
    grid_.for_each_candidate(i, [&](Index j) {
      const double cut = r[i] + r[j] + skin;
      if ((x[j] - x[i]).squaredNorm() < cut * cut) ++c;
    });
    count_[i] = c;
  }
  start.resize(n + 1);
  start[0] = 0;
  for (std::size_t i = 0; i < n; ++i) start[i + 1] = start[i] + count_[i];
  const std::size_t pairs = start[n];
  partner.resize(pairs);
  shear.resize(pairs);
  rolling.resize(pairs);
  state.resize(pairs);
  slot_force_j.resize(pairs);
  slot_torque_j.resize(pairs);

#pragma omp parallel for schedule(static) if (ni > parallel_threshold())
  for (std::int64_t ii = 0; ii < ni; ++ii) {
    const auto i = static_cast<Index>(ii);
    Index k = start[i];
    grid_.for_each_candidate(i, [&](Index j) {
      const double cut = r[i] + r[j] + skin;
      if ((x[j] - x[i]).squaredNorm() < cut * cut) partner[k++] = j;
    });
    std::sort(partner.begin() + start[i], partner.begin() + start[i + 1]);
    // carry the contact history of pairs that persist (both lists sorted by j)
    Index o = have_history ? old_start_[i] : 0;
    const Index o_end = have_history ? old_start_[i + 1] : 0;
    for (Index q = start[i]; q < start[i + 1]; ++q) {
      while (o < o_end && old_partner_[o] < partner[q]) ++o;
      if (o < o_end && old_partner_[o] == partner[q]) {
        shear[q] = old_shear_[o];
        rolling[q] = old_rolling_[o];
        state[q] = old_state_[o] & pair_in_contact;  // bonds are mapped afresh
      } else {
        shear[q].setZero();
        rolling[q].setZero();
        state[q] = 0;
      }
    }
  }

  // j-side CSR in pair order, so each particle gathers its slots in a fixed order
  j_start.assign(n + 1, 0);
  for (std::size_t q = 0; q < pairs; ++q) ++j_start[partner[q] + 1];
  for (std::size_t i = 0; i < n; ++i) j_start[i + 1] += j_start[i];
  j_list.resize(pairs);
  count_.assign(j_start.begin(), j_start.end() - 1);
  for (std::size_t q = 0; q < pairs; ++q) j_list[count_[partner[q]]++] = static_cast<Index>(q);

  position_at_build_ = x;
  ++builds_;
}

bool NeighbourList::needs_rebuild(const Particles& p) const {
  if (position_at_build_.size() != p.size()) return true;
  const double limit = 0.25 * skin_ * skin_;
  for (std::size_t i = 0; i < p.size(); ++i)
    if ((p.position[i] - position_at_build_[i]).squaredNorm() > limit) return true;
  return false;
}

void NeighbourList::save_state(StateArchive& archive, const std::string& prefix) const {
  state_fields(StateWriter{archive}, *this, prefix);
}

void NeighbourList::restore_state(const StateArchive& archive, const std::string& prefix) {
  state_fields(StateReader{archive}, *this, prefix);
  const std::size_t pairs = partner.size();
  if (start.empty() || start.back() != pairs || shear.size() != pairs || rolling.size() != pairs ||
      state.size() != pairs || j_list.size() != pairs || slot_force_j.size() != pairs || slot_torque_j.size() != pairs)
    throw InputError("checkpoint: the neighbour list's arrays disagree in length");
}

}  // namespace agglo
