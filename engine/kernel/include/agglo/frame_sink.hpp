#pragma once
// The output interface of a run: what the writers of other rooms (VTK frames, fragments, images,
// extra series columns) implement, so that they depend on the kernel and not on a scenario.
#include <cstddef>
#include <functional>
#include <string>

#include "agglo/simulation.hpp"

namespace agglo {

// Called at each saved frame of a run and once at its end.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void on_frame(const Simulation& sim, std::size_t frame) = 0;
  virtual void finish(const Simulation& /*sim*/) {}
};

// A quantity another room adds to series.h5 (e.g. the fragment count), sampled with the others.
struct SeriesColumn {
  std::string name, units, description;
  std::function<double(const Simulation&)> value;
};

}  // namespace agglo
