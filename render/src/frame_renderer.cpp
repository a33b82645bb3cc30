// The VTK scene of one agglomerate frame: particles as shaded sphere impostors (a splat shader
// on vtkPointGaussianMapper that discards outside the unit disc and shades by the sphere
// normal: at 50,000 particles several times faster on llvmpipe than sphere glyphs), the target
// wall as a slab, a caption, and a colour legend where the colouring has a scale.
#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkCellArray.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty2D.h>
#include <vtkCamera.h>
#include <vtkCubeSource.h>
#include <vtkDoubleArray.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPointGaussianMapper.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "agglo/render.hpp"
#include "osmesa_context.hpp"
#include "vtk_window.hpp"

namespace agglo::render {

namespace {

using Rgb = std::array<std::uint8_t, 3>;

// Distinct hues for the largest fragments (Okabe-Ito and Tableau-like, readable on dark grey).
constexpr std::array<Rgb, 12> fragment_palette = {{{230, 159, 0},   {86, 180, 233},  {0, 158, 115},
                                                   {240, 228, 66},  {213, 94, 0},    {204, 121, 167},
                                                   {0, 114, 178},   {255, 127, 127}, {148, 103, 189},
                                                   {140, 220, 90},  {188, 143, 95},  {120, 240, 230}}};

// A perceptual dark-to-bright map (viridis control points), t in [0, 1].
Rgb scale_colour(double t) {
  static constexpr std::array<std::array<double, 3>, 6> stops = {
      {{68, 1, 84}, {65, 68, 135}, {42, 120, 142}, {34, 168, 132}, {122, 209, 81}, {253, 231, 37}}};
  t = std::clamp(t, 0.0, 1.0) * static_cast<double>(stops.size() - 1);
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(t), stops.size() - 2);
  const double f = t - static_cast<double>(k);
  Rgb c{};
  for (int i = 0; i < 3; ++i)
    c[static_cast<std::size_t>(i)] =
        static_cast<std::uint8_t>(std::lround(stops[k][static_cast<std::size_t>(i)] * (1 - f) +
                                              stops[k + 1][static_cast<std::size_t>(i)] * f));
  return c;
}

// Broken bonds per particle: intact particles light grey, then yellow to red as cracks gather.
constexpr int broken_scale_top = 4;
Rgb broken_colour(int broken) {
  if (broken <= 0) return {200, 200, 200};
  static constexpr std::array<Rgb, broken_scale_top> steps = {{{255, 230, 80}, {255, 160, 40}, {235, 80, 30}, {180, 20, 20}}};
  return steps[static_cast<std::size_t>(std::min(broken, broken_scale_top) - 1)];
}

constexpr double background[3] = {0.13, 0.15, 0.19};
constexpr double wall_colour[3] = {0.30, 0.32, 0.36};  // darker than the grey of debris

}  // namespace

std::array<std::uint8_t, 3> palette_colour(std::size_t k) { return fragment_palette[k % fragment_palette.size()]; }
std::size_t palette_size() { return fragment_palette.size(); }

Colouring parse_colouring(const std::string& name) {
  if (name == "fragment") return Colouring::fragment;
  if (name == "speed") return Colouring::speed;
  if (name == "broken_bonds") return Colouring::broken_bonds;
  if (name == "cutaway") return Colouring::cutaway;
  throw InputError("colouring \"" + name + "\": expected fragment, speed, broken_bonds or cutaway");
}
Camera parse_camera(const std::string& name) {
  if (name == "side") return Camera::side;
  if (name == "oblique") return Camera::oblique;
  throw InputError("camera \"" + name + "\": expected side or oblique");
}
std::string to_string(Colouring c) {
  switch (c) {
    case Colouring::fragment: return "fragment";
    case Colouring::speed: return "speed";
    case Colouring::broken_bonds: return "broken_bonds";
    case Colouring::cutaway: return "cutaway";
  }
  return "fragment";
}
std::string to_string(Camera c) { return c == Camera::side ? "side" : "oblique"; }

SceneFrame frame_scene(std::span<const Vec3> position, std::span<const double> radius, double speed_scale) {
  SceneFrame s;
  s.speed_scale = speed_scale > 0 ? speed_scale : 1.0;
  if (position.empty()) {
    s.size = 1.0;
    return s;
  }
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (std::size_t i = 0; i < position.size(); ++i) {
    const double r = i < radius.size() ? radius[i] : 0.0;
    lo = lo.cwiseMin(position[i] - Vec3::Constant(r));
    hi = hi.cwiseMax(position[i] + Vec3::Constant(r));
  }
  s.centre = 0.5 * (lo + hi);
  s.size = std::max((hi - lo).maxCoeff(), 1e-9);
  return s;
}

struct FrameRenderer::Impl {
  ImageOptions options;
  SceneFrame scene;
  OffscreenContext context;
  VtkWindow window;
  vtkNew<vtkRenderer> renderer;
  vtkNew<vtkPoints> points;
  vtkNew<vtkDoubleArray> radii;
  vtkNew<vtkUnsignedCharArray> colours;
  vtkNew<vtkPolyData> cloud;
  vtkNew<vtkPointGaussianMapper> mapper;
  vtkNew<vtkActor> particles;
  vtkNew<vtkActor> wall;
  vtkNew<vtkTextActor> caption;
  vtkNew<vtkActor2D> scale_bar;
  vtkNew<vtkTextActor> scale_label;
  vtkNew<vtkScalarBarActor> legend;
  vtkNew<vtkLookupTable> legend_table;

  // fragment id -> palette entry, kept for the whole sequence (no flicker)
  std::unordered_map<std::int64_t, std::size_t> fragment_colour;

  Impl(const ImageOptions& o, const SceneFrame& s)
      : options(o), scene(s), context(o.width, o.height), window(context) {
    window.window()->AddRenderer(renderer);
    if (o.light_background) renderer->SetBackground(1.0, 1.0, 1.0);
    else renderer->SetBackground(background[0], background[1], background[2]);

    radii->SetName("radius");
    colours->SetName("colour");
    colours->SetNumberOfComponents(3);
    cloud->SetPoints(points);
    cloud->GetPointData()->AddArray(radii);
    cloud->GetPointData()->SetScalars(colours);
    mapper->SetInputData(cloud);
    mapper->SetScaleArray("radius");
    mapper->SetScaleFactor(1.0);
    mapper->SetTriangleScale(1.0);  // the splat covers the particle's disc exactly
    mapper->EmissiveOff();
    mapper->SetColorModeToDirectScalars();
    // A sphere impostor: the splat offset is the position on the unit disc; outside it is
    // empty, inside the sphere's normal follows, lit by one light above and to the left.
    mapper->SetSplatShaderCode(
        "//VTK::Color::Impl\n"
        "float dist2 = dot(offsetVCVSOutput.xy, offsetVCVSOutput.xy);\n"
        "if (dist2 > 1.0) { discard; }\n"
        "vec3 sphereNormal = vec3(offsetVCVSOutput.xy, sqrt(1.0 - dist2));\n"
        "float lambert = max(dot(sphereNormal, normalize(vec3(-0.4, 0.5, 0.77))), 0.0);\n"
        "ambientColor = diffuseColor * 0.3;\n"
        "diffuseColor = diffuseColor * (0.75 * lambert);\n");
    particles->SetMapper(mapper);
    renderer->AddActor(particles);

    const double size = scene.size;
    vtkNew<vtkCubeSource> slab;
    const double thickness = 0.05 * size;
    slab->SetBounds(scene.centre.x() - 3 * size, scene.centre.x() + 3 * size, scene.centre.y() - 3 * size,
                    scene.centre.y() + 3 * size, -thickness, 0.0);
    vtkNew<vtkPolyDataMapper> wall_mapper;
    wall_mapper->SetInputConnection(slab->GetOutputPort());
    wall->SetMapper(wall_mapper);
    wall->GetProperty()->SetColor(wall_colour[0], wall_colour[1], wall_colour[2]);
    wall->GetProperty()->SetAmbient(0.35);
    wall->GetProperty()->SetDiffuse(0.65);
    renderer->AddActor(wall);

    caption->GetTextProperty()->SetFontSize(std::max(10, o.height / 34));
    const double text = o.light_background ? 0.1 : 0.95;  // dark text on white, light on the slate
    caption->GetTextProperty()->SetColor(text, text, text);
    caption->GetTextProperty()->SetFontFamilyToArial();
    caption->GetTextProperty()->SetVerticalJustificationToTop();
    caption->SetPosition(0.02 * o.width, 0.97 * o.height);
    renderer->AddActor2D(caption);

    if (o.colouring == Colouring::speed || o.colouring == Colouring::broken_bonds || o.colouring == Colouring::cutaway) {
      const bool speed = o.colouring == Colouring::speed;
      const int entries = speed ? 256 : broken_scale_top + 1;
      legend_table->SetNumberOfTableValues(entries);
      legend_table->SetTableRange(0.0, speed ? scene.speed_scale : static_cast<double>(broken_scale_top));
      for (int k = 0; k < entries; ++k) {
        const Rgb c = speed ? scale_colour(static_cast<double>(k) / (entries - 1)) : broken_colour(k);
        legend_table->SetTableValue(k, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0, 1.0);
      }
      legend_table->Build();
      legend->SetLookupTable(legend_table);
      legend->SetTitle(speed ? "speed (m/s)" : "broken bonds");
      legend->SetNumberOfLabels(speed ? 5 : broken_scale_top + 1);
      legend->SetLabelFormat(speed ? "%.3g" : "%.0f");
      legend->SetPosition(0.90, 0.15);
      legend->SetWidth(0.07);
      legend->SetHeight(0.6);
      legend->GetTitleTextProperty()->SetFontSize(std::max(10, o.height / 40));
      legend->GetLabelTextProperty()->SetFontSize(std::max(9, o.height / 48));
      legend->GetTitleTextProperty()->SetColor(text, text, text);
      legend->GetLabelTextProperty()->SetColor(text, text, text);
      legend->UnconstrainedFontSizeOn();
      renderer->AddActor2D(legend);
    }
    set_camera();
    if (o.scale_bar) add_scale_bar(text);
  }

  // m per pixel at the focal point (the specimen's centre at the start): the orthographic side
  // view's is the same everywhere, the perspective view's holds at the focal distance only
  double metres_per_pixel = 0.0;

  // A bar of a round length (1, 2 or 5 times a power of ten, about a fifth of the width) at the
  // bottom left, labelled with its length
  void add_scale_bar(double text) {
    const double target = 0.2 * options.width * metres_per_pixel;
    const double decade = std::pow(10.0, std::floor(std::log10(target)));
    double length = decade;
    for (double m : {2.0, 5.0})
      if (m * decade <= target) length = m * decade;
    const double pixels = length / metres_per_pixel;
    const double x0 = 0.03 * options.width, y0 = 0.05 * options.height;
    vtkNew<vtkPoints> ends;
    ends->InsertNextPoint(x0, y0, 0.0);
    ends->InsertNextPoint(x0 + pixels, y0, 0.0);
    vtkNew<vtkCellArray> line;
    const vtkIdType ids[2] = {0, 1};
    line->InsertNextCell(2, ids);
    vtkNew<vtkPolyData> bar;
    bar->SetPoints(ends);
    bar->SetLines(line);
    vtkNew<vtkPolyDataMapper2D> bar_mapper;
    bar_mapper->SetInputData(bar);
    scale_bar->SetMapper(bar_mapper);
    scale_bar->GetProperty()->SetColor(text, text, text);
    scale_bar->GetProperty()->SetLineWidth(std::max(2.0, options.height / 180.0));
    renderer->AddActor2D(scale_bar);
    char label[48];
    if (length >= 1e-3) std::snprintf(label, sizeof label, "%g mm", length * 1e3);
    else std::snprintf(label, sizeof label, "%g um", length * 1e6);
    scale_label->SetInput(label);
    scale_label->GetTextProperty()->SetFontSize(std::max(10, options.height / 40));
    scale_label->GetTextProperty()->SetColor(text, text, text);
    scale_label->GetTextProperty()->SetFontFamilyToArial();
    scale_label->SetPosition(x0, y0 + 0.01 * options.height);
    renderer->AddActor2D(scale_label);
  }

  void set_camera() {
    vtkCamera* cam = renderer->GetActiveCamera();
    const double size = scene.size;
    const double aspect = static_cast<double>(options.width) / options.height;
    // keep the specimen and the debris thrown sideways in view: 1.6 diameters high, and the
    // wall near the bottom edge
    const Vec3 focal(scene.centre.x(), scene.centre.y(), 0.6 * size);
    cam->SetFocalPoint(focal.data());
    cam->SetViewUp(0.0, 0.0, 1.0);
    if (options.camera == Camera::side) {
      // along the wall, orthographic: the engineering view, straight lines stay straight
      cam->ParallelProjectionOn();
      cam->SetPosition(focal.x(), focal.y() - 10.0 * size, focal.z());
      cam->SetParallelScale(0.8 * size * std::max(1.0, 1.6 / aspect));
      metres_per_pixel = 2.0 * cam->GetParallelScale() / options.height;
      cam->SetClippingRange(5.0 * size, 15.0 * size);
    } else {
      cam->ParallelProjectionOff();
      cam->SetViewAngle(30.0);
      const double distance = 0.9 * size / std::tan(15.0 * M_PI / 180.0) * std::max(1.0, 1.6 / aspect);
      const double elevation = 25.0 * M_PI / 180.0, azimuth = -35.0 * M_PI / 180.0;
      const Vec3 direction(std::cos(elevation) * std::sin(azimuth), -std::cos(elevation) * std::cos(azimuth),
                           std::sin(elevation));
      const Vec3 eye = focal + distance * direction;
      cam->SetPosition(eye.data());
      cam->SetClippingRange(0.2 * distance, 3.0 * distance);
      metres_per_pixel = 2.0 * distance * std::tan(0.5 * 30.0 * M_PI / 180.0) / options.height;
    }
  }

  void assign_fragment_colours(const FrameView& f, std::vector<std::size_t>& particle_count) {
    // sizes of the fragments present (ids are dense small integers in practice; map anyway)
    std::unordered_map<std::int64_t, std::size_t> count;
    for (std::int64_t id : f.fragment_id) ++count[id];
    // new fragments, largest first, take the first palette entry no larger live fragment uses
    std::vector<std::pair<std::size_t, std::int64_t>> fresh, live;
    for (const auto& [id, n] : count) {
      if (n < 2) continue;
      (fragment_colour.count(id) ? live : fresh).emplace_back(n, id);
    }
    std::sort(fresh.begin(), fresh.end(), [](auto a, auto b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
    std::vector<std::size_t> used(fragment_palette.size(), 0);
    for (const auto& [n, id] : live) used[fragment_colour[id]] += n;
    for (const auto& [n, id] : fresh) {
      const std::size_t k = static_cast<std::size_t>(std::min_element(used.begin(), used.end()) - used.begin());
      fragment_colour[id] = k;
      used[k] += n;
    }
    particle_count.resize(f.fragment_id.size());
    for (std::size_t i = 0; i < f.fragment_id.size(); ++i) particle_count[i] = count[f.fragment_id[i]];
  }

  Image render(const FrameView& f) {
    const std::size_t n = f.position.size();
    std::vector<std::size_t> fragment_size;
    if (options.colouring == Colouring::fragment && f.fragment_id.size() == n) assign_fragment_colours(f, fragment_size);
    points->SetDataTypeToDouble();
    points->Reset();
    radii->Reset();
    colours->Reset();
    points->Allocate(static_cast<vtkIdType>(n));
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3& x = f.position[i];
      // the cut-away drops the half nearer the side camera (y below the starting centre)
      if (options.colouring == Colouring::cutaway && x.y() < scene.centre.y()) continue;
      Rgb c{debris_grey, debris_grey, debris_grey};
      switch (options.colouring) {
        case Colouring::fragment:
          if (!fragment_size.empty() && fragment_size[i] >= 2) c = fragment_palette[fragment_colour[f.fragment_id[i]]];
          break;
        case Colouring::speed:
          if (i < f.velocity.size()) c = scale_colour(f.velocity[i].norm() / scene.speed_scale);
          break;
        case Colouring::broken_bonds:
        case Colouring::cutaway:
          c = broken_colour(i < f.broken_bonds.size() ? f.broken_bonds[i] : 0);
          break;
      }
      points->InsertNextPoint(x.data());
      radii->InsertNextValue(i < f.radius.size() ? f.radius[i] : 0.0);
      colours->InsertNextTypedTuple(c.data());
    }
    points->Modified();
    radii->Modified();
    colours->Modified();
    cloud->Modified();
    wall->SetVisibility(f.wall);
    caption->SetInput(f.caption.c_str());
    return window.render();
  }
};

FrameRenderer::FrameRenderer(const ImageOptions& options, const SceneFrame& scene)
    : impl_(std::make_unique<Impl>(options, scene)) {}
std::vector<std::pair<std::int64_t, std::size_t>> FrameRenderer::fragment_colours() const {
  std::vector<std::pair<std::int64_t, std::size_t>> out(impl_->fragment_colour.begin(), impl_->fragment_colour.end());
  std::sort(out.begin(), out.end());
  return out;
}

void FrameRenderer::set_fragment_colours(const std::vector<std::pair<std::int64_t, std::size_t>>& colours) {
  impl_->fragment_colour.clear();
  for (const auto& [id, entry] : colours) impl_->fragment_colour[id] = entry % fragment_palette.size();
}

FrameRenderer::~FrameRenderer() = default;

Image FrameRenderer::render(const FrameView& frame) { return impl_->render(frame); }

std::pair<double, double> FrameRenderer::project(const Vec3& world) const {
  vtkRenderer* r = impl_->renderer;
  r->SetWorldPoint(world.x(), world.y(), world.z(), 1.0);
  r->WorldToDisplay();
  double d[3];
  r->GetDisplayPoint(d);
  return {d[0], static_cast<double>(impl_->options.height) - 1.0 - d[1]};
}

}  // namespace agglo::render
