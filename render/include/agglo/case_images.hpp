#pragma once
// Images of an impact case: in situ as a frame sink, or afterwards from the saved frames
// (`agglo render CASE_DIR`). Files are images/frame_NNNNNN.png, NNNNNN the frame index of
// frames/particles_NNNNNN.vtu.
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "agglo/frame_sink.hpp"
#include "agglo/render.hpp"

namespace agglo::render {

struct CaseImageOptions {
  ImageOptions image;
  double image_interval = 0.0;  // s between images; 0 = one per saved frame
  std::string title;            // first caption line, e.g. "cube · edge · 10 m/s"
};

// Which frames get an image: the first, the last, and the first frame at or past each
// multiple of the image interval.
class ImageSchedule {
 public:
  explicit ImageSchedule(double interval) : interval_(interval) {}
  bool take(double time, bool last);
  // restart: where the schedule stands
  [[nodiscard]] double next() const { return next_; }
  [[nodiscard]] bool started() const { return started_; }
  void restore(double next, bool started) {
    next_ = next;
    started_ = started;
  }

 private:
  double interval_, next_ = 0.0;
  bool started_ = false;
};

// "t = 0.150 ms   damage 12.3 %   fragments 5" under the title.
std::string frame_caption(const std::string& title, double time, double damage_ratio, std::size_t fragments);

// Broken bonds per particle.
std::vector<int> broken_bonds_per_particle(std::size_t particles, const Bonds& bonds);

// Renders on a worker thread of its own (with its own OSMesa context), so the simulation goes
// on while an image is drawn: a frame's state is copied, and the sink waits only when the
// previous image is not finished yet.
class RenderSink final : public FrameSink {
 public:
  // `labels` gives the current fragment ids (the fragment sink, called before this one).
  RenderSink(std::string case_dir, CaseImageOptions options, double speed_scale,
             std::function<const std::vector<std::int64_t>&()> labels);
  ~RenderSink() override;
  void on_frame(const Simulation& sim, std::size_t frame) override;
  // Renders the last frame if it has no image yet, waits for the worker; rethrows its error.
  void finish(const Simulation& sim) override;
  // the schedule, the camera's framing and the images so far (the worker is drained first, so
  // every image before the checkpoint is on disk)
  void save_state(StateArchive& archive) override;
  void restore_state(const StateArchive& archive, const std::string& from_dir, std::size_t frames) override;
  [[nodiscard]] std::size_t images() const;
  [[nodiscard]] double seconds() const;       // s, rendering and writing on the worker
  [[nodiscard]] double wait_seconds() const;  // s, the simulation waited for the worker

 private:
  struct Worker;
  void submit(const Simulation& sim, std::size_t frame);
  std::string dir_;
  CaseImageOptions options_;
  double speed_scale_;
  std::function<const std::vector<std::int64_t>&()> labels_;
  ImageSchedule schedule_;
  std::size_t last_frame_ = 0;
  bool last_rendered_ = false;
  // the camera frames the specimen as it was at the first image, for every image of the run
  SceneFrame scene_;
  bool has_scene_ = false;
  std::unique_ptr<Worker> worker_;
};

struct RenderedCase {
  std::size_t images = 0;
  double seconds = 0.0;  // rendering alone, reading excluded
};

// Renders the saved frames of a case folder into `images_dir` (default CASE_DIR/images).
// Reads particles.pvd and bonds.pvd; fragment colours come from the saved fragment_id.
RenderedCase render_case_frames(const std::string& case_dir, const CaseImageOptions& options,
                                const std::string& images_dir, std::ostream& log);

// The last saved frame of a case, rendered at the given options (montage tiles).
Image render_last_frame(const std::string& case_dir, const CaseImageOptions& options);

// The caption title of a case from its case.resolved.toml ("shape · mode · v m/s"), and its
// impact velocity (m/s, the top of the speed scale); empty / 0 when the file is missing.
std::string case_title(const std::string& shape, const std::string& mode, double velocity);
struct CaseLabel {
  std::string title;
  double velocity = 0.0;
};
CaseLabel case_label(const std::string& case_dir);

}  // namespace agglo::render
