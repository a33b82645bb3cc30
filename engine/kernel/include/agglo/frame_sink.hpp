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
  // Restart (state_archive.hpp): what the sink carries from one frame to the next, under names of
  // its own. On restore, `from_dir` is the folder of the run that wrote the checkpoint and `frames`
  // the frames it had saved (numbers 0 .. frames - 1): a sink whose files must be whole in its own
  // folder copies those frames' files from there, or, when it is its own folder, removes the files
  // of later frames (written after the checkpoint by the run that stopped). Stateless sinks need
  // neither.
  virtual void save_state(StateArchive& /*archive*/) {}
  virtual void restore_state(const StateArchive& /*archive*/, const std::string& /*from_dir*/, std::size_t /*frames*/) {}
};

// A quantity another room adds to series.h5 (e.g. the fragment count), sampled with the others.
struct SeriesColumn {
  std::string name, units, description;
  std::function<double(const Simulation&)> value;
};

}  // namespace agglo
