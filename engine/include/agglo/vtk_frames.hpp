#pragma once
// ParaView time series of a run: frames/particles_NNNNNN.vtu and frames/bonds_NNNNNN.vtu (VTK
// XML unstructured grids, appended raw binary) listed by particles.pvd and bonds.pvd. Written
// directly (no VTK library in the hot path); each file goes through a temporary name and a
// rename, and the .pvd files are rewritten after every frame, so a killed run leaves a valid
// series of the frames written so far.
#include <string>
#include <vector>

#include "agglo/impact_case.hpp"

namespace agglo {

class VtkFrameWriter final : public FrameSink {
 public:
  explicit VtkFrameWriter(std::string out_dir);
  void on_frame(const Simulation& sim, std::size_t frame) override;

 private:
  void write_pvd(const std::string& name) const;
  std::string dir_;
  std::vector<Vec3> initial_position_;
  std::vector<std::pair<double, std::size_t>> frames_;  // time, index
};

}  // namespace agglo
