#pragma once
// ParaView time series of a run: frames/particles_NNNNNN.vtu and frames/bonds_NNNNNN.vtu (VTK
// XML unstructured grids, binary arrays inline in base64, which every ParaView, VTK and meshio
// reads) listed by particles.pvd and bonds.pvd. Written directly (no VTK library in the hot
// path); each file goes through a temporary name and a rename, and the .pvd files are rewritten
// after every frame, so a killed run leaves a valid series of the frames written so far.
#include <functional>
#include <string>
#include <vector>

#include "agglo/frame_sink.hpp"

namespace agglo {

class VtkFrameWriter final : public FrameSink {
 public:
  explicit VtkFrameWriter(std::string out_dir);
  void on_frame(const Simulation& sim, std::size_t frame) override;
  // the frames listed so far and the first frame's positions (the displacement's origin)
  void save_state(StateArchive& archive) override;
  void restore_state(const StateArchive& archive, const std::string& from_dir, std::size_t frames) override;
  // A per-particle integer field supplied by another sink (e.g. the fragment detector's
  // `fragment_id`), written as a point array of every frame; the source is read at write time.
  void add_point_field(std::string name, std::function<const std::vector<std::int64_t>&()> source) {
    fields_.emplace_back(std::move(name), std::move(source));
  }

 private:
  void write_pvd(const std::string& name) const;
  std::string dir_;
  std::vector<Vec3> initial_position_;
  std::vector<std::pair<double, std::size_t>> frames_;  // time, index
  std::vector<std::pair<std::string, std::function<const std::vector<std::int64_t>&()>>> fields_;
};

}  // namespace agglo
