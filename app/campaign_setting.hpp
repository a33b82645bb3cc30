#pragma once
// What sets a campaign's condition apart beyond its shape and mode: the impact velocity, its angle
// to the wall normal, the resolution (the particle-size factor: radii divided by it) and the
// lump's size. A campaign without an angle, resolution or sizes axis has its base case's angle,
// resolution 1 and size 0 (the base case's); its tags and labels then name the velocity alone,
// as before those axes existed.
#include <cmath>
#include <compare>
#include <string>

#include "agglo/json.hpp"

namespace agglo {

struct CampaignSetting {
  double velocity = 0.0;    // m/s
  double angle = 0.0;       // degrees
  double resolution = 1.0;  // radii / resolution
  double size = 0.0;        // m, the lump's equivalent diameter; 0 = the base case's

  auto operator<=>(const CampaignSetting&) const = default;

  // the size in mm, to the micrometre (0.0123 m: "12.3", not 12.299999999999999)
  [[nodiscard]] std::string millimetres() const { return format_double(std::round(size * 1e6) / 1e3); }
  // the size's part of a file name: "_d12mm", "" at the base case's size
  [[nodiscard]] std::string size_tag() const { return size != 0.0 ? "_d" + millimetres() + "mm" : std::string(); }
  // the file-name tag: v10, v10_a30, v10_r1.5, v10_a30_r1.5, v10_d12mm
  [[nodiscard]] std::string tag() const {
    // appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on "v" + std::string
    std::string t = "v";
    t += format_double(velocity);
    if (angle != 0.0) t.append("_a").append(format_double(angle));
    if (resolution != 1.0) t.append("_r").append(format_double(resolution));
    t.append(size_tag());
    return t;
  }
  // in words: "10 m/s", "10 m/s at 30°", "10 m/s, radii / 1.5", "10 m/s, 12 mm lumps"
  [[nodiscard]] std::string label() const {
    std::string l = format_double(velocity);
    l += " m/s";
    if (angle != 0.0) l.append(" at ").append(format_double(angle)).append("°");
    if (resolution != 1.0) l.append(", radii / ").append(format_double(resolution));
    if (size != 0.0) l.append(", ").append(millimetres()).append(" mm lumps");
    return l;
  }
};

}  // namespace agglo
