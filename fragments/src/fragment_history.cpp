#include "agglo/csv_units.hpp"
#include "agglo/fragment_history.hpp"

#include "agglo/series_h5.hpp"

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

void write_fragment_history_h5(const std::string& path, const std::vector<FragmentHistoryRow>& rows) {
  const auto column = [](std::string name, std::string units, bool integer = false) {
    H5TableColumn c;
    c.name = std::move(name);
    c.units = std::move(units);
    c.is_integer = integer;
    return c;
  };
  std::vector<H5TableColumn> c = {column("time", "s"),           column("fragment_id", "1", true),
                                  column("particles", "1", true), column("mass", "kg"),
                                  column("equivalent_diameter", "m"), column("velocity_x", "m/s"),
                                  column("velocity_y", "m/s"),    column("velocity_z", "m/s"),
                                  column("parent_fragment", "1", true)};
  for (const auto& r : rows) {
    c[0].real.push_back(r.time);
    c[1].integer.push_back(r.id);
    c[2].integer.push_back(static_cast<std::int64_t>(r.particles));
    c[3].real.push_back(r.mass);
    c[4].real.push_back(r.equivalent_diameter);
    for (int k = 0; k < 3; ++k) c[5 + k].real.push_back(r.velocity[k]);
    c[8].integer.push_back(r.parent);
  }
  write_h5_table(path, "fragment_history",
                 "the fragments (debris included) of every saved frame, one row per fragment and frame, as "
                 "fragments_history.csv; parent_fragment is the id the fragment's particles had in the frame "
                 "before (-1 at the first frame)",
                 c);
}

namespace {
// The rows as a column per field, for the checkpoint; one field list saves and restores them.
struct HistoryColumns {
  std::vector<double> time, mass, diameter;
  std::vector<std::int64_t> id, parent;
  std::vector<std::uint64_t> particles;
  std::vector<Vec3> velocity;
};
template <class Io, class C> void history_fields(const Io& io, C& c, const std::string& prefix) {
  io(prefix + "time", c.time);
  io(prefix + "id", c.id);
  io(prefix + "particles", c.particles);
  io(prefix + "mass", c.mass);
  io(prefix + "equivalent_diameter", c.diameter);
  io(prefix + "velocity", c.velocity);
  io(prefix + "parent", c.parent);
}
}  // namespace

void FragmentHistory::save_state(StateArchive& archive, const std::string& prefix) const {
  HistoryColumns c;
  for (const FragmentHistoryRow& r : rows_) {
    c.time.push_back(r.time);
    c.id.push_back(r.id);
    c.particles.push_back(r.particles);
    c.mass.push_back(r.mass);
    c.diameter.push_back(r.equivalent_diameter);
    c.velocity.push_back(r.velocity);
    c.parent.push_back(r.parent);
  }
  history_fields(StateWriter{archive}, c, prefix);
  archive.put(prefix + "previous_labels", previous_);
}

void FragmentHistory::restore_state(const StateArchive& archive, const std::string& prefix) {
  HistoryColumns c;
  history_fields(StateReader{archive}, c, prefix);
  archive.get(prefix + "previous_labels", previous_);
  const std::size_t n = c.time.size();
  if (c.id.size() != n || c.particles.size() != n || c.mass.size() != n || c.diameter.size() != n ||
      c.velocity.size() != n || c.parent.size() != n)
    throw InputError("checkpoint: the fragment history's arrays disagree in length");
  rows_.resize(n);
  for (std::size_t k = 0; k < n; ++k)
    rows_[k] = {c.time[k], c.id[k], static_cast<std::size_t>(c.particles[k]), c.mass[k], c.diameter[k], c.velocity[k],
                c.parent[k]};
}

}  // namespace agglo
