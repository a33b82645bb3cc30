#include "agglo/fragment_sink.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace agglo {

void FragmentSink::on_frame(const Simulation& sim, std::size_t /*frame*/) {
  // without a nominal size (a particle file), the original size is that of the whole specimen
  if (original_diameter_ <= 0.0) original_diameter_ = equivalent_diameter(sim.particles());
  labeller_.label(sim.particles(), sim.bonds());
  history_.add_frame(sim.time(), sim.particles(), labeller_.labels());
}

void FragmentSink::finish(const Simulation& sim) {
  labeller_.label(sim.particles(), sim.bonds());
  report_ = fragment_report(sim.particles(), labeller_.labels(), original_diameter_);
  double smallest = std::numeric_limits<double>::infinity();
  for (double r : sim.particles().radius) smallest = std::min(smallest, r);
  resolution_ = 2.0 * smallest;
}

void FragmentSink::save_state(StateArchive& archive) {
  archive.put_scalar("fragments/original_diameter", original_diameter_);
  labeller_.save_state(archive, "fragments/labeller/");
  history_.save_state(archive, "fragments/history/");
}

void FragmentSink::restore_state(const StateArchive& archive, const std::string& /*from_dir*/, std::size_t /*frames*/) {
  original_diameter_ = archive.scalar<double>("fragments/original_diameter");
  labeller_.restore_state(archive, "fragments/labeller/");
  history_.restore_state(archive, "fragments/history/");
}

double equivalent_diameter(const Particles& p) {
  double volume = 0.0;
  for (double r : p.radius) volume += 4.0 / 3.0 * pi * r * r * r;
  return std::cbrt(6.0 * volume / pi);
}

}  // namespace agglo
