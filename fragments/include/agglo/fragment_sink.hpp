#pragma once
// The fragment detector as a frame sink: labels every saved frame (before the VTK writer reads
// the labels as `fragment_id`) and reports the final frame.
#include "agglo/fragment_history.hpp"
#include "agglo/fragments.hpp"
#include "agglo/frame_sink.hpp"

namespace agglo {

class FragmentSink final : public FrameSink {
 public:
  explicit FragmentSink(double original_diameter) : original_diameter_(original_diameter) {}
  void on_frame(const Simulation& sim, std::size_t frame) override;
  void finish(const Simulation& sim) override;
  void save_state(StateArchive& archive) override;
  void restore_state(const StateArchive& archive, const std::string& from_dir, std::size_t frames) override;
  [[nodiscard]] const std::vector<std::int64_t>& labels() const { return labeller_.labels(); }
  [[nodiscard]] const FragmentReport& report() const { return report_; }
  // every saved frame's fragments (fragments_history.csv)
  [[nodiscard]] const FragmentHistory& history() const { return history_; }
  // m, the equal-volume size of the intact specimen (t10 is measured against it)
  [[nodiscard]] double original_diameter() const { return original_diameter_; }
  // m, the smallest primary sphere's diameter: the finest size a fragment can have
  [[nodiscard]] double resolution() const { return resolution_; }

 private:
  double original_diameter_;
  double resolution_ = 0.0;
  FragmentLabeller labeller_;
  FragmentReport report_;
  FragmentHistory history_;
};

// Equivalent (equal-volume) diameter of a set of particles, m.
double equivalent_diameter(const Particles& p);

}  // namespace agglo
