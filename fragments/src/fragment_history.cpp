#include "agglo/csv_units.hpp"
#include "agglo/fragment_history.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include "agglo/json.hpp"

namespace agglo {

void FragmentHistory::add_frame(double time, const Particles& p, const std::vector<std::int64_t>& labels) {
  const std::size_t n = p.size();
  std::unordered_map<std::int64_t, std::size_t> index;  // id -> row of this frame
  std::vector<FragmentHistoryRow> frame;
  std::vector<double> volume;
  for (std::size_t i = 0; i < n; ++i) {
    auto [it, added] = index.emplace(labels[i], frame.size());
    if (added) {
      FragmentHistoryRow r;
      r.time = time;
      r.id = labels[i];
      // fragments only split (bonds do not heal): every particle of a fragment had one label before
      r.parent = previous_.size() == n ? previous_[i] : -1;
      frame.push_back(r);
      volume.push_back(0.0);
    }
    FragmentHistoryRow& r = frame[it->second];
    ++r.particles;
    r.mass += p.mass[i];
    r.velocity += p.mass[i] * p.velocity[i];
    volume[it->second] += 4.0 / 3.0 * pi * p.radius[i] * p.radius[i] * p.radius[i];
  }
  for (std::size_t k = 0; k < frame.size(); ++k) {
    if (frame[k].mass > 0.0) frame[k].velocity /= frame[k].mass;
    frame[k].equivalent_diameter = std::cbrt(6.0 * volume[k] / pi);
  }
  std::sort(frame.begin(), frame.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  rows_.insert(rows_.end(), frame.begin(), frame.end());
  previous_ = labels;
}

void write_fragment_history_csv(const std::string& path, const std::vector<FragmentHistoryRow>& rows) {
  std::ostringstream s;
  s << "time,fragment_id,particles,mass,equivalent_diameter,velocity_x,velocity_y,velocity_z,parent_fragment\n";
  for (const auto& r : rows) {
    s << format_double(r.time) << ',' << r.id << ',' << r.particles << ',' << format_double(r.mass) << ','
      << format_double(r.equivalent_diameter) << ',' << format_double(r.velocity.x()) << ','
      << format_double(r.velocity.y()) << ',' << format_double(r.velocity.z()) << ',';
    if (r.parent >= 0) s << r.parent;  // empty: no frame before
    s << '\n';
  }
  write_csv_with_units(path, s.str());
}

void FragmentHistory::save_state(StateArchive& archive, const std::string& prefix) const {
  const std::size_t n = rows_.size();
  std::vector<double> time(n), mass(n), diameter(n);
  std::vector<std::int64_t> id(n), parent(n);
  std::vector<std::uint64_t> particles(n);
  std::vector<Vec3> velocity(n);
  for (std::size_t k = 0; k < n; ++k) {
    const FragmentHistoryRow& r = rows_[k];
    time[k] = r.time;
    id[k] = r.id;
    particles[k] = r.particles;
    mass[k] = r.mass;
    diameter[k] = r.equivalent_diameter;
    velocity[k] = r.velocity;
    parent[k] = r.parent;
  }
  archive.put(prefix + "time", time);
  archive.put(prefix + "id", id);
  archive.put(prefix + "particles", particles);
  archive.put(prefix + "mass", mass);
  archive.put(prefix + "equivalent_diameter", diameter);
  archive.put(prefix + "velocity", velocity);
  archive.put(prefix + "parent", parent);
  archive.put(prefix + "previous_labels", previous_);
}

void FragmentHistory::restore_state(const StateArchive& archive, const std::string& prefix) {
  std::vector<double> time, mass, diameter;
  std::vector<std::int64_t> id, parent;
  std::vector<std::uint64_t> particles;
  std::vector<Vec3> velocity;
  archive.get(prefix + "time", time);
  archive.get(prefix + "id", id);
  archive.get(prefix + "particles", particles);
  archive.get(prefix + "mass", mass);
  archive.get(prefix + "equivalent_diameter", diameter);
  archive.get(prefix + "velocity", velocity);
  archive.get(prefix + "parent", parent);
  archive.get(prefix + "previous_labels", previous_);
  const std::size_t n = time.size();
  if (id.size() != n || particles.size() != n || mass.size() != n || diameter.size() != n || velocity.size() != n ||
      parent.size() != n)
    throw InputError("checkpoint: the fragment history's arrays disagree in length");
  rows_.resize(n);
  for (std::size_t k = 0; k < n; ++k)
    rows_[k] = {time[k], id[k], static_cast<std::size_t>(particles[k]), mass[k], diameter[k], velocity[k], parent[k]};
}

}  // namespace agglo
