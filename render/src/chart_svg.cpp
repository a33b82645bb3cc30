// The charts as SVG, vector figures for a paper beside the PNG (issue 16): the same Chart drawn
// as plain SVG text (no library): the data in a frame with 1-2-5 ticks (log x ticks as the PNG's),
// each line in its palette colour with its markers and error bars, and the legend to the right
// of the data, off it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "agglo/render.hpp"

namespace agglo::render {

namespace {

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&') out += "&amp;";
    else if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// Ticks at 1, 2 or 5 times a power of ten, about six over [lo, hi].
std::vector<double> linear_ticks(double lo, double hi) {
  const double raw = (hi - lo) / 6.0;
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  double step = decade;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * decade >= raw) {
      step = m * decade;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

}  // namespace

std::string chart_svg(const Chart& chart) {
  const double width = chart.width, height = chart.height;
  const double left = 0.1 * width, right = 0.74 * width, top = 0.09 * height, bottom = 0.86 * height;
  // the data's extent, error bars included; x as log10 on a log axis
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  const auto xt = [&](double x) { return chart.log_x ? std::log10(x) : x; };
  for (const auto& line : chart.lines) {
    if (line.x.size() != line.y.size())
      throw std::invalid_argument("chart \"" + chart.title + "\": line \"" + line.name + "\" has x and y of different lengths");
    for (std::size_t i = 0; i < line.x.size(); ++i) {
      if (!std::isfinite(line.x[i]) || (chart.log_x && line.x[i] <= 0)) continue;
      for (double y : {line.y[i], i < line.y_low.size() ? line.y_low[i] : line.y[i], i < line.y_high.size() ? line.y_high[i] : line.y[i]})
        if (std::isfinite(y)) {
          x0 = std::min(x0, xt(line.x[i]));
          x1 = std::max(x1, xt(line.x[i]));
          y0 = std::min(y0, y);
          y1 = std::max(y1, y);
        }
    }
  }
  if (!(x0 <= x1)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 - x0 <= 0) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 <= 0) y0 -= 0.5, y1 += 0.5;
  const double pad_x = 0.03 * (x1 - x0), pad_y = 0.05 * (y1 - y0);
  x0 -= pad_x, x1 += pad_x, y0 -= pad_y, y1 += pad_y;
  const auto px = [&](double x) { return left + (xt(x) - x0) / (x1 - x0) * (right - left); };
  const auto px_raw = [&](double xl) { return left + (xl - x0) / (x1 - x0) * (right - left); };
  const auto py = [&](double y) { return bottom - (y - y0) / (y1 - y0) * (bottom - top); };
  const double font = std::max(11.0, height / 40.0);

  std::ostringstream s;
  s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << number(width)
    << "\" height=\"" << number(height) << "\" viewBox=\"0 0 " << number(width) << " " << number(height)
    << "\" font-family=\"DejaVu Sans, Arial, sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<text x=\"" << number(width / 2) << "\" y=\"" << number(0.05 * height) << "\" font-size=\"" << number(font * 1.2)
    << "\" text-anchor=\"middle\">" << escape(chart.title) << "</text>\n";
  // ticks and grid
  s << "<g class=\"axes\" stroke=\"#999\" stroke-width=\"0.5\" font-size=\"" << number(font * 0.85) << "\">\n";
  std::vector<std::pair<double, std::string>> x_ticks;
  if (chart.log_x) {
    for (int decade = static_cast<int>(std::floor(x0)); decade <= static_cast<int>(std::ceil(x1)); ++decade)
      for (double m : {1.0, 2.0, 5.0}) {
        const double v = m * std::pow(10.0, decade);
        if (std::log10(v) >= x0 && std::log10(v) <= x1) x_ticks.emplace_back(std::log10(v), number(v));
      }
  } else {
    for (double v : linear_ticks(x0, x1)) x_ticks.emplace_back(v, number(v));
  }
  for (const auto& [v, text] : x_ticks)
    s << "<line x1=\"" << number(px_raw(v)) << "\" y1=\"" << number(top) << "\" x2=\"" << number(px_raw(v)) << "\" y2=\""
      << number(bottom) << "\"/><text x=\"" << number(px_raw(v)) << "\" y=\"" << number(bottom + font * 1.2)
      << "\" text-anchor=\"middle\" stroke=\"none\">" << text << "</text>\n";
  for (double v : linear_ticks(y0, y1))
    s << "<line x1=\"" << number(left) << "\" y1=\"" << number(py(v)) << "\" x2=\"" << number(right) << "\" y2=\""
      << number(py(v)) << "\"/><text x=\"" << number(left - font * 0.4) << "\" y=\"" << number(py(v) + font * 0.3)
      << "\" text-anchor=\"end\" stroke=\"none\">" << number(v) << "</text>\n";
  s << "</g>\n<rect class=\"frame\" x=\"" << number(left) << "\" y=\"" << number(top) << "\" width=\"" << number(right - left)
    << "\" height=\"" << number(bottom - top) << "\" fill=\"none\" stroke=\"black\"/>\n";
  s << "<text x=\"" << number((left + right) / 2) << "\" y=\"" << number(bottom + font * 2.6) << "\" font-size=\""
    << number(font) << "\" text-anchor=\"middle\">" << escape(chart.x_label) << "</text>\n";
  s << "<text transform=\"translate(" << number(left - font * 3.6) << " " << number((top + bottom) / 2)
    << ") rotate(-90)\" font-size=\"" << number(font) << "\" text-anchor=\"middle\">" << escape(chart.y_label) << "</text>\n";
  // the lines, clipped to the frame
  s << "<clipPath id=\"data\"><rect x=\"" << number(left) << "\" y=\"" << number(top) << "\" width=\"" << number(right - left)
    << "\" height=\"" << number(bottom - top) << "\"/></clipPath>\n<g clip-path=\"url(#data)\" fill=\"none\">\n";
  for (std::size_t k = 0; k < chart.lines.size(); ++k) {
    const Line& line = chart.lines[k];
    const auto c = palette_colour(k);
    char colour[8];
    std::snprintf(colour, sizeof colour, "#%02x%02x%02x", c[0], c[1], c[2]);
    std::ostringstream points;
    std::size_t n = 0;
    for (std::size_t i = 0; i < line.x.size(); ++i) {
      if (!std::isfinite(line.x[i]) || !std::isfinite(line.y[i]) || (chart.log_x && line.x[i] <= 0)) continue;
      points << (n++ ? " " : "") << number(px(line.x[i])) << "," << number(py(line.y[i]));
    }
    s << "<g class=\"line\" data-name=\"" << escape(line.name) << "\" stroke=\"" << colour << "\">\n";
    if (n >= 2) s << "<polyline points=\"" << points.str() << "\" stroke-width=\"2\"/>\n";
    for (std::size_t i = 0; i < line.x.size(); ++i) {
      if (!std::isfinite(line.x[i]) || (chart.log_x && line.x[i] <= 0)) continue;
      if ((line.points || n < 2) && std::isfinite(line.y[i]))
        s << "<circle cx=\"" << number(px(line.x[i])) << "\" cy=\"" << number(py(line.y[i])) << "\" r=\"3.5\" fill=\""
          << colour << "\"/>\n";
      if (i < line.y_low.size() && i < line.y_high.size() && std::isfinite(line.y_low[i]) && std::isfinite(line.y_high[i])) {
        const double bx = px_raw(xt(line.x[i]) + line.bar_offset);
        s << "<line class=\"error\" x1=\"" << number(bx) << "\" y1=\"" << number(py(line.y_low[i])) << "\" x2=\"" << number(bx)
          << "\" y2=\"" << number(py(line.y_high[i])) << "\" stroke-width=\"1.5\"/>\n";
      }
    }
    s << "</g>\n";
  }
  s << "</g>\n";
  // the legend, right of the data
  s << "<g class=\"legend\" font-size=\"" << number(font * 0.85) << "\">\n";
  for (std::size_t k = 0; k < chart.lines.size(); ++k) {
    const auto c = palette_colour(k);
    char colour[8];
    std::snprintf(colour, sizeof colour, "#%02x%02x%02x", c[0], c[1], c[2]);
    const double y = top + font * (1.4 * static_cast<double>(k) + 0.5);
    s << "<line x1=\"" << number(right + font) << "\" y1=\"" << number(y) << "\" x2=\"" << number(right + font * 2.5)
      << "\" y2=\"" << number(y) << "\" stroke=\"" << colour << "\" stroke-width=\"2\"/><text x=\"" << number(right + font * 3)
      << "\" y=\"" << number(y + font * 0.3) << "\">" << escape(chart.lines[k].name) << "</text>\n";
  }
  s << "</g>\n</svg>\n";
  return s.str();
}

void write_svg(const std::string& svg, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << svg;
    if (!out.flush()) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw std::runtime_error(path + ": could not write the SVG");
    }
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace agglo::render
