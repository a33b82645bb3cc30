#pragma once
// Off-screen images of agglomerate frames, montages and charts (OSMesa + VTK, no display).
// This header carries no VTK: scenes come in as plain arrays.
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "agglo/types.hpp"

namespace agglo::render {

enum class Colouring { fragment, speed, broken_bonds, cutaway };
enum class Camera { side, oblique };

Colouring parse_colouring(const std::string& name);  // throws InputError naming the choices
Camera parse_camera(const std::string& name);
std::string to_string(Colouring c);
std::string to_string(Camera c);

struct ImageOptions {
  int width = 1280, height = 720;  // pixels
  Colouring colouring = Colouring::fragment;
  Camera camera = Camera::oblique;
  bool light_background = false;  // white behind the scene, dark text (for print); else the dark slate
  bool scale_bar = false;         // a bar of a round length at the bottom left (exact at the specimen's centre)
};

// One frame as the renderer sees it. Arrays are per particle; fragment_id, velocity and
// broken_bonds may be empty when the colouring does not need them.
struct FrameView {
  std::span<const Vec3> position;        // m
  std::span<const double> radius;        // m
  std::span<const std::int64_t> fragment_id;
  std::span<const Vec3> velocity;        // m/s
  std::span<const int> broken_bonds;     // broken bonds per particle
  bool wall = true;                      // the target wall z = 0, normal +z
  std::string caption;                   // lines separated by '\n'
};

// The fixed framing of a sequence: the region the camera keeps in view, from the first frame.
struct SceneFrame {
  Vec3 centre = Vec3::Zero();  // m, of the specimen at the start
  double size = 0.0;           // m, its diameter (largest extent)
  double speed_scale = 1.0;    // m/s, top of the speed colour scale
};
SceneFrame frame_scene(std::span<const Vec3> position, std::span<const double> radius, double speed_scale);

// An 8-bit RGB image, rows top-down.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  [[nodiscard]] const std::uint8_t* pixel(int x, int y) const {
    return &rgb[3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x))];
  }
};

void write_png(const Image& image, const std::string& path);  // atomically (write, then rename)
Image read_png(const std::string& path);

// Renders a sequence with a fixed camera. Fragment colours persist across frames: a fragment
// keeps its colour while it lives, the largest fragments get distinct colours, debris is grey.
class FrameRenderer {
 public:
  FrameRenderer(const ImageOptions& options, const SceneFrame& scene);
  ~FrameRenderer();
  FrameRenderer(const FrameRenderer&) = delete;
  FrameRenderer& operator=(const FrameRenderer&) = delete;

  Image render(const FrameView& frame);
  void render_png(const FrameView& frame, const std::string& path) { write_png(render(frame), path); }

  // Where a world point lands in the image (pixels from the top-left), for tests and labels.
  [[nodiscard]] std::pair<double, double> project(const Vec3& world) const;

  static constexpr std::uint8_t debris_grey = 150;

  // The palette entry of every fragment seen so far (fragment id, entry), by id: what a restart
  // carries so that a continued sequence keeps its colours.
  [[nodiscard]] std::vector<std::pair<std::int64_t, std::size_t>> fragment_colours() const;
  void set_fragment_colours(const std::vector<std::pair<std::int64_t, std::size_t>>& colours);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The colour of palette entry k (distinct hues for the largest fragments).
std::array<std::uint8_t, 3> palette_colour(std::size_t k);
std::size_t palette_size();

// Tiles of equal size in a grid, with a title band on top; tiles row-major. An empty tile (a
// condition with nothing to show) says "n/a"; the grid's slots past the last tile stay blank.
Image montage(const std::vector<Image>& tiles, int columns, const std::string& title);

// Line charts (vtkChartXY off screen).
struct Line {
  std::string name;
  std::vector<double> x, y;
  bool points = false;  // markers at the data
  // error bars: y_low[i] to y_high[i] at x[i], in the line's colour (empty: none; a NaN end:
  // none at that point), e.g. a replicate ensemble's 95 % interval
  std::vector<double> y_low = {}, y_high = {};
  double bar_offset = 0.0;  // x shift of the bars, so that lines through the same x keep theirs apart
};
struct Chart {
  std::string title, x_label, y_label;
  std::vector<Line> lines;
  bool log_x = false;
  int width = 960, height = 600;
};
Image render_chart(const Chart& chart);
// The same chart as SVG text (a vector figure: the data in a frame with 1-2-5 ticks, each line in
// its palette colour with its markers and error bars, the legend right of the data), and a
// writer that never leaves a half-written file.
std::string chart_svg(const Chart& chart);
void write_svg(const std::string& svg, const std::string& path);

}  // namespace agglo::render
