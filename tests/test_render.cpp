// Off-screen rendering: images are checked for content, not only written. Runs with DISPLAY
// unset (main below and the ctest environment): OSMesa never needs an X server.
#include <gtest/gtest.h>

#include <cstdio>
#include <sstream>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "agglo/render.hpp"
#include "agglo/lattice.hpp"

using namespace agglo;
using namespace agglo::render;

namespace {

struct Scene {
  std::vector<Vec3> position;
  std::vector<double> radius;
  std::vector<std::int64_t> fragment;
  std::vector<Vec3> velocity;
  std::vector<int> broken;
  FrameView view() const {
    FrameView v;
    v.position = position;
    v.radius = radius;
    v.fragment_id = fragment;
    v.velocity = velocity;
    v.broken_bonds = broken;
    return v;
  }
};

// Two blocks of particles side by side along x, 1 mm spheres, resting on the wall: fragment 0
// on the left (x < 0), fragment 1 on the right.
Scene two_blocks() {
  Scene s;
  const double r = 0.5e-3;
  for (int side = 0; side < 2; ++side)
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) {
          const double x = (side == 0 ? -4.5e-3 : 1.5e-3) + 2 * r * i;
          s.position.emplace_back(x, -1.5e-3 + 2 * r * j, r + 2 * r * k);
          s.radius.push_back(r);
          s.fragment.push_back(side);
          s.velocity.emplace_back(0.0, 0.0, side == 0 ? -1.0 : -10.0);
          s.broken.push_back(side == 0 ? 0 : 3);
        }
  return s;
}

int distance(const std::uint8_t* a, const std::array<std::uint8_t, 3>& b) {
  return std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]);
}

std::array<std::uint8_t, 3> at(const Image& im, double x, double y) {
  const std::uint8_t* p = im.pixel(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
  return {p[0], p[1], p[2]};
}

ImageOptions side(Colouring c, int w = 640, int h = 360) {
  ImageOptions o;
  o.width = w;
  o.height = h;
  o.colouring = c;
  o.camera = Camera::side;
  return o;
}

}  // namespace

TEST(Render, SideViewPutsBackgroundWallAndParticlesWhereTheCameraRuleSays) {
  const Scene s = two_blocks();
  const SceneFrame frame = frame_scene(s.position, s.radius, 10.0);
  // frame: x from -5 mm to 5 mm, z from 0 to 4 mm -> size 10 mm, centre (0, 0, 2 mm)
  ASSERT_NEAR(frame.size, 10e-3, 1e-12);
  FrameRenderer renderer(side(Colouring::fragment), frame);
  const Image im = renderer.render(s.view());
  if (std::getenv("AGGLO_KEEP_IMAGES")) write_png(im, "/tmp/side.png");
  ASSERT_EQ(im.width, 640);
  ASSERT_EQ(im.height, 360);

  // The side camera by hand: orthographic, looking along +y at (0, 0, 0.6 size), the image
  // height spanning 2 * parallel scale = 2 * 0.8 * size * max(1, 1.6 / aspect) = 16 mm, so
  // 22.5 px/mm; world x to the right, z up.
  const double px_per_m = 360.0 / 16e-3;
  auto pixel_of = [&](double x, double z) { return std::pair{319.5 + x * px_per_m, 179.5 - (z - 6e-3) * px_per_m}; };
  // agrees with VTK's own projection to a pixel
  const auto [vx, vy] = renderer.project(Vec3(2e-3, 0.0, 1e-3));
  const auto [hx, hy] = pixel_of(2e-3, 1e-3);
  EXPECT_NEAR(vx, hx, 1.0);
  EXPECT_NEAR(vy, hy, 1.0);

  // background at the top corners, dark blue-grey
  for (const auto& [x, y] : {std::pair{5.0, 5.0}, std::pair{634.0, 5.0}}) {
    const auto c = at(im, x, y);
    EXPECT_LT(c[0], 60) << x;
    EXPECT_LT(c[2], 70) << x;
  }
  // the wall slab (z from -0.5 mm to 0) seen edge-on: grey, brighter than the background
  {
    const auto [x, y] = pixel_of(-8e-3, -0.25e-3);
    const auto c = at(im, x, y);
    EXPECT_GT(c[0], 70);
    EXPECT_LT(std::abs(c[0] - c[2]), 40);
  }
  // below the slab: background again
  {
    const auto [x, y] = pixel_of(-8e-3, -2e-3);
    EXPECT_LT(at(im, x, y)[0], 60);
  }
  // fragment 0 (left) and fragment 1 (right) in two different palette colours; each block's
  // centre pixel is the colour of its fragment, shaded (within the lit range of the palette)
  const auto left = at(im, pixel_of(-2.5e-3, 2.5e-3).first, pixel_of(-2.5e-3, 2.5e-3).second);
  const auto right = at(im, pixel_of(2.5e-3, 2.5e-3).first, pixel_of(2.5e-3, 2.5e-3).second);
  EXPECT_GT(distance(left.data(), right), 60);
  // spheres drawn at their radius: 0.8 R from a centre is inside the disc, and the hollow
  // between four touching spheres (sqrt(2) R from their centres) is background
  {
    const auto [x, y] = pixel_of(-2.5e-3 + 0.8 * 0.5e-3, 2.5e-3);
    EXPECT_GT(distance(at(im, x, y).data(), at(im, 5, 5)), 60);
    const auto [hx2, hy2] = pixel_of(-3e-3, 2e-3);
    EXPECT_LT(distance(at(im, hx2, hy2).data(), at(im, 5, 5)), 20);
  }
  // empty space between the blocks (x = 0) is background
  EXPECT_LT(at(im, pixel_of(0.0, 2e-3).first, pixel_of(0.0, 2e-3).second)[0], 60);
  // above the blocks (z = 6 mm) background too
  EXPECT_LT(at(im, pixel_of(3e-3, 6e-3).first, pixel_of(3e-3, 6e-3).second)[0], 60);
}

TEST(Render, FragmentColoursAreStableAndDebrisIsGrey) {
  Scene s = two_blocks();
  FrameRenderer renderer(side(Colouring::fragment), frame_scene(s.position, s.radius, 10.0));
  const Image first = renderer.render(s.view());
  // fragment 1 loses its top particle as debris (new id 2, alone), and fragment 0 keeps its id
  std::size_t debris = 0;
  for (std::size_t i = 0; i < s.position.size(); ++i)
    if (s.fragment[i] == 1 && s.position[i].z() > 3e-3 && s.position[i].x() > 2e-3 && s.position[i].x() < 3e-3 &&
        s.position[i].y() > 0) {
      debris = i;
      break;
    }
  s.fragment[debris] = 2;
  s.position[debris] += Vec3(0.0, 0.0, 3e-3);  // thrown up
  const Image second = renderer.render(s.view());
  const double px_per_m = 360.0 / 16e-3;
  auto pixel = [&](const Vec3& p) {
    return std::pair{319.5 + p.x() * px_per_m, 179.5 - (p.z() - 6e-3) * px_per_m};
  };
  // the same left pixel in both frames: fragment 0 kept its colour
  const auto [lx, ly] = pixel(Vec3(-2.5e-3, 0, 2.5e-3));
  EXPECT_EQ(at(first, lx, ly), at(second, lx, ly));
  const auto [rx, ry] = pixel(Vec3(2.5e-3, 0, 2.5e-3));
  EXPECT_EQ(at(first, rx, ry), at(second, rx, ry));
  // the thrown particle is grey (r = g = b), lit at its centre
  const auto [dx, dy] = pixel(s.position[debris]);
  const auto d = at(second, dx, dy);
  EXPECT_EQ(d[0], d[1]);
  EXPECT_EQ(d[1], d[2]);
  EXPECT_GT(d[0], 60);
  // and the frame after breakage differs from the first
  std::size_t changed = 0;
  for (std::size_t k = 0; k < first.rgb.size(); ++k) changed += first.rgb[k] != second.rgb[k];
  EXPECT_GT(changed, 100u);
}

TEST(Render, SpeedAndBrokenBondColouringsFollowTheirScales) {
  const Scene s = two_blocks();
  const double px_per_m = 360.0 / 16e-3;
  auto pixel = [&](double x, double z) { return std::pair{319.5 + x * px_per_m, 179.5 - (z - 6e-3) * px_per_m}; };
  {
    // left block at 1 m/s (dark end of the scale), right at 10 m/s (yellow, the top)
    FrameRenderer r(side(Colouring::speed), frame_scene(s.position, s.radius, 10.0));
    const Image im = r.render(s.view());
    if (std::getenv("AGGLO_KEEP_IMAGES")) write_png(im, "/tmp/speed.png");
    const auto slow = at(im, pixel(-2.5e-3, 2.5e-3).first, pixel(-2.5e-3, 2.5e-3).second);
    const auto fast = at(im, pixel(2.5e-3, 2.5e-3).first, pixel(2.5e-3, 2.5e-3).second);
    EXPECT_GT(fast[0] + fast[1], slow[0] + slow[1] + 100);
    EXPECT_GT(fast[1], fast[2]);  // yellow: green above blue
  }
  {
    // left block intact (light grey), right block three broken bonds each (orange-red)
    FrameRenderer r(side(Colouring::broken_bonds), frame_scene(s.position, s.radius, 10.0));
    const Image im = r.render(s.view());
    const auto intact = at(im, pixel(-2.5e-3, 2.5e-3).first, pixel(-2.5e-3, 2.5e-3).second);
    const auto cracked = at(im, pixel(2.5e-3, 2.5e-3).first, pixel(2.5e-3, 2.5e-3).second);
    EXPECT_LT(std::abs(intact[0] - intact[2]), 8);
    EXPECT_GT(cracked[0], cracked[2] + 60);
  }
}

TEST(Render, CutAwayDropsTheNearHalf) {
  // a ball; the cut-away shows only particles with y at or beyond the centre, so from the side
  // the silhouette is unchanged but the particles nearest the camera are gone
  const auto ball = fcc_ball(0.5e-3, 4e-3, 2500.0);
  std::vector<Vec3> pos;
  std::vector<double> rad;
  for (std::size_t i = 0; i < ball.size(); ++i) {
    pos.push_back(ball.position[i] + Vec3(0, 0, 4.1e-3));
    rad.push_back(ball.radius[i]);
  }
  std::vector<int> broken(pos.size(), 0);
  FrameView v;
  v.position = pos;
  v.radius = rad;
  v.broken_bonds = broken;
  ImageOptions o = side(Colouring::cutaway);
  o.camera = Camera::oblique;
  FrameRenderer cut(o, frame_scene(pos, rad, 1.0));
  o.colouring = Colouring::broken_bonds;
  FrameRenderer whole(o, frame_scene(pos, rad, 1.0));
  const Image a = cut.render(v), b = whole.render(v);
  std::size_t changed = 0;
  for (std::size_t k = 0; k < a.rgb.size(); k += 3) changed += a.rgb[k] != b.rgb[k];
  EXPECT_GT(changed, 500u);
}

// output.background = "light" (issue 16): the scene on white, for print; the default's slate
// (0.13, 0.15, 0.19 x 255) otherwise. The corner holds no particle and no wall in either.
TEST(Render, ALightBackgroundIsWhite) {
  const Scene s = two_blocks();
  ImageOptions o = side(Colouring::fragment, 320, 180);
  const Image dark = FrameRenderer(o, frame_scene(s.position, s.radius, 10.0)).render(s.view());
  o.light_background = true;
  const Image light = FrameRenderer(o, frame_scene(s.position, s.radius, 10.0)).render(s.view());
  const std::uint8_t* d = dark.pixel(318, 90);
  const std::uint8_t* l = light.pixel(318, 90);
  EXPECT_NEAR(d[0], 33, 2);
  EXPECT_NEAR(d[2], 48, 2);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(l[k], 255);
}

// output.scale_bar (issue 16): in the orthographic side view a metre is height / (2 x the
// parallel scale) pixels everywhere, the parallel scale 0.8 x the specimen's size (x 1.6 / aspect
// for narrow images) by the camera rule; the bar is the 1-2-5 length nearest below a fifth of
// the width. Measured here as the run of dark pixels on its row of a light image, +-2 px (its
// line's ends).
TEST(Render, TheScaleBarIsItsLengthInPixels) {
  const Scene s = two_blocks();
  ImageOptions o = side(Colouring::fragment, 640, 360);
  o.light_background = true;
  o.scale_bar = true;
  const SceneFrame scene = frame_scene(s.position, s.radius, 10.0);
  const Image im = FrameRenderer(o, scene).render(s.view());
  const double m_per_px = 2.0 * 0.8 * scene.size * std::max(1.0, 1.6 / (640.0 / 360.0)) / 360.0;
  const double target = 0.2 * 640 * m_per_px;
  const double decade = std::pow(10.0, std::floor(std::log10(target)));
  double length = decade;
  for (double m : {2.0, 5.0})
    if (m * decade <= target) length = m * decade;
  const int row = 360 - 1 - static_cast<int>(std::lround(0.05 * 360));
  int first = -1, last = -1;
  for (int x = 0; x < 320; ++x)
    if (im.pixel(x, row)[0] < 100) {
      if (first < 0) first = x;
      last = x;
    }
  ASSERT_GE(first, 0) << "no bar on row " << row;
  EXPECT_NEAR(first, 0.03 * 640, 2.0);
  EXPECT_NEAR(last - first, length / m_per_px, 2.0) << length;
}

TEST(Render, PngRoundTripAndMontage) {
  const Scene s = two_blocks();
  FrameRenderer r(side(Colouring::fragment, 320, 180), frame_scene(s.position, s.radius, 10.0));
  const Image im = r.render(s.view());
  const auto dir = std::filesystem::temp_directory_path() / "agglo_render_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frame.png").string();
  write_png(im, path);
  const Image back = read_png(path);
  ASSERT_EQ(back.width, im.width);
  ASSERT_EQ(back.height, im.height);
  EXPECT_EQ(back.rgb, im.rgb);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));

  const Image m = montage({im, im, im}, 2, "three tiles");
  EXPECT_EQ(m.width, 2 * 320 + 3 * 4);
  const int band = std::max(24, 180 / 8);
  EXPECT_EQ(m.height, band + 2 * 180 + 3 * 4);
  // tile 2 (second row, first column) holds the image; the empty slot beside it is blank
  const int y0 = band + 4 + 180 + 4, x0 = 4;
  EXPECT_EQ(std::vector<std::uint8_t>(m.pixel(x0, y0 + 90), m.pixel(x0, y0 + 90) + 3),
            std::vector<std::uint8_t>(im.pixel(0, 90), im.pixel(0, 90) + 3));
  EXPECT_EQ(m.pixel(4 + 320 + 4 + 100, y0 + 90)[0], 20);
  // an empty tile says n/a: light text on the dark background at its centre, and nowhere else
  const Image na = montage({im, Image{}}, 2, "one missing");
  int light = 0;
  for (int y = band + 4; y < band + 4 + 180; ++y)
    for (int x = 4 + 320 + 4; x < 4 + 320 + 4 + 320; ++x) light += na.pixel(x, y)[0] > 150;
  EXPECT_GT(light, 20);
  EXPECT_LT(light, 320 * 180 / 10);
  std::filesystem::remove_all(dir);
}

TEST(Render, ChartDrawsItsLinesInPaletteColours) {
  Chart c;
  c.title = "test";
  c.x_label = "x";
  c.y_label = "y";
  c.width = 480;
  c.height = 320;
  Line a{"a", {0, 1, 2, 3}, {0, 1, 4, 9}, false};
  Line b{"b", {0, 1, 2, 3}, {9, 4, 1, 0}, true};
  c.lines = {a, b};
  const Image im = render_chart(c);
  std::size_t white = 0, first = 0, second = 0;
  const auto c0 = palette_colour(0), c1 = palette_colour(1);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const std::uint8_t* p = im.pixel(x, y);
      white += p[0] == 255 && p[1] == 255 && p[2] == 255;
      first += distance(p, c0) < 40;
      second += distance(p, c1) < 40;
    }
  EXPECT_GT(white, static_cast<std::size_t>(im.width * im.height / 2));
  EXPECT_GT(first, 50u);
  EXPECT_GT(second, 50u);
}

TEST(Render, ChartDrawsErrorBarsInTheLinesColour) {
  // one point at (1, 5) with a bar from 1 to 9 on axes 0-2 x 0-10: the bar's colour fills a
  // vertical run of pixels far longer than the marker, in one column
  Chart c;
  c.title = "bars";
  c.width = 480;
  c.height = 320;
  Line a{"a", {0, 1, 2}, {5, 5, 5}, true};
  a.y_low = {std::nan(""), 1.0, std::nan("")};
  a.y_high = {std::nan(""), 9.0, std::nan("")};
  Line bounds{"", {0, 2}, {0, 10}, false};  // fixes the axes
  c.lines = {a, bounds};
  const Image im = render_chart(c);
  const auto c0 = palette_colour(0);
  int longest = 0;
  for (int x = 0; x < im.width; ++x) {
    int run = 0;
    for (int y = 0; y < im.height; ++y) run += distance(im.pixel(x, y), c0) < 40;
    longest = std::max(longest, run);
  }
  Chart plain = c;
  plain.lines[0].y_low.clear();
  plain.lines[0].y_high.clear();
  const Image without = render_chart(plain);
  int longest_without = 0;
  for (int x = 0; x < without.width; ++x) {
    int run = 0;
    for (int y = 0; y < without.height; ++y) run += distance(without.pixel(x, y), c0) < 40;
    longest_without = std::max(longest_without, run);
  }
  // the bar spans 8 / 10 of the plot's height (~200 px): far more than a marker's dozen
  EXPECT_GT(longest, 100);
  EXPECT_LT(longest_without, 40);
  Chart bad = c;
  bad.lines[0].y_low = {1.0};
  EXPECT_THROW((void)render_chart(bad), std::invalid_argument);
}

TEST(Render, BadChoicesAreInputErrors) {
  EXPECT_THROW(parse_colouring("rainbow"), InputError);
  EXPECT_THROW(parse_camera("top"), InputError);
  EXPECT_EQ(parse_colouring("speed"), Colouring::speed);
  ImageOptions o;
  o.width = 4;
  EXPECT_ANY_THROW(FrameRenderer(o, SceneFrame{}));
}

int main(int argc, char** argv) {
  unsetenv("DISPLAY");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// The SVG twin of a chart (issue 16): one polyline per line of two points or more, its points the
// data mapped linearly into the frame (checked against the frame's corners read back from the
// SVG), a marker per point of a line with markers, an error bar per bar, the legend naming each.
TEST(Render, ChartSvgMapsTheDataIntoItsFrame) {
  Chart c;
  c.title = "a & b";
  c.x_label = "x (m)";
  c.y_label = "y";
  Line a{"rising", {0, 1, 2, 3}, {0, 1, 4, 9}, false};
  Line b{"falling <2>", {0, 1, 2, 3}, {9, 4, 1, 0}, true};
  b.y_low = {8, 3, 0, -1};
  b.y_high = {10, 5, 2, 1};
  Line lone{"one point", {1.5}, {2.0}, false};
  c.lines = {a, b, lone};
  const std::string svg = chart_svg(c);
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = svg.find(what); at != std::string::npos; at = svg.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("<polyline"), 2u);  // the lone point is a marker, not a line
  EXPECT_EQ(count("<circle"), 4u + 1u);
  EXPECT_EQ(count("class=\"error\""), 4u);
  EXPECT_NE(svg.find("a &amp; b"), std::string::npos);
  EXPECT_NE(svg.find("falling &lt;2&gt;"), std::string::npos);
  // the frame, and the first polyline's points in it: x from 0 to 3 and y from -1 to 10 padded
  // by 3 % and 5 % of the range (the extent includes the error bars)
  double fx, fy, fw, fh;
  ASSERT_EQ(std::sscanf(svg.c_str() + svg.find("class=\"frame\""), "class=\"frame\" x=\"%lf\" y=\"%lf\" width=\"%lf\" height=\"%lf\"",
                        &fx, &fy, &fw, &fh), 4);
  const double x0 = -0.09, x1 = 3.09, y0 = -1.55, y1 = 10.55;
  const std::size_t at = svg.find("<polyline points=\"") + 18;
  std::vector<std::pair<double, double>> pts;
  std::istringstream in(svg.substr(at, svg.find('"', at) - at));
  for (std::string p; in >> p;) pts.emplace_back(std::stod(p.substr(0, p.find(','))), std::stod(p.substr(p.find(',') + 1)));
  ASSERT_EQ(pts.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(pts[i].first, fx + (a.x[i] - x0) / (x1 - x0) * fw, 1e-3 * fw);
    EXPECT_NEAR(pts[i].second, fy + fh - (a.y[i] - y0) / (y1 - y0) * fh, 1e-3 * fh);
  }
}
