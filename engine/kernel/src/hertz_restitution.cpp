#include <cmath>
#include <mutex>
#include <utility>
#include <vector>

#include "agglo/contact_law.hpp"

namespace agglo {

double hertz_restitution(double damping_factor) {
  // The collision in units where K / m* = 1 and the approach speed is 1 (the equation does not
  // depend on either, see the header): x'' = -max(x^{3/2} + g sqrt(3/2) x^{1/4} x', 0), x the
  // overlap, from x = 0, x' = 1 until the surfaces part (x < 0; the clamped force never pulls,
  // so a rebound always ends). RK4 in steps of 5e-4 (the contact lasts ~3.2;
  // halving the step moves e by under 1e-6).
  const double g = damping_factor * std::sqrt(1.5);
  auto acceleration = [g](double x, double v) {
    if (x <= 0.0) return 0.0;
    const double force = x * std::sqrt(x) + g * std::sqrt(std::sqrt(x)) * v;
    return force > 0.0 ? -force : 0.0;
  };
  double x = 0.0, v = 1.0;
  const double h = 5e-4;
  for (int step = 0; step < 2000000; ++step) {
    const double a1 = acceleration(x, v);
    const double x2 = x + 0.5 * h * v, v2 = v + 0.5 * h * a1;
    const double a2 = acceleration(x2, v2);
    const double x3 = x + 0.5 * h * v2, v3 = v + 0.5 * h * a2;
    const double a3 = acceleration(x3, v3);
    const double x4 = x + h * v3, v4 = v + h * a3;
    const double a4 = acceleration(x4, v4);
    const double x_next = x + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4);
    const double v_next = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    if (x_next <= 0.0 && step > 0) {
      // the surfaces part within this step: the speed at x = 0 by linear interpolation
      const double s = x / (x - x_next);
      return -(v + s * (v_next - v));
    }
    x = x_next;
    v = v_next;
  }
  return -v;
}

double hertz_damping_factor(double restitution) {
  if (!(restitution < 1.0)) return 0.0;
  if (!(restitution > 0.0)) restitution = 1e-6;
  static std::mutex mutex;
  static std::vector<std::pair<double, double>> solved;  // (restitution, factor)
  {
    const std::lock_guard<std::mutex> lock(mutex);
    for (const auto& [e, factor] : solved)
      if (e == restitution) return factor;
  }
  // hertz_restitution falls from 1 as the factor grows: bisection, from the Tsuji et al. factor
  // (exact without the clamp) up to where the rebound is slower than asked.
  const double ln_e = std::log(restitution);
  double lo = 2.0 * std::sqrt(5.0 / 6.0) * std::abs(ln_e / std::sqrt(ln_e * ln_e + pi * pi));
  double hi = 2.0 * lo + 1.0;
  while (hertz_restitution(hi) > restitution && hi < 1e6) hi *= 2.0;
  if (hertz_restitution(lo) < restitution) lo = 0.0;
  for (int k = 0; k < 50 && hi - lo > 1e-9 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (hertz_restitution(mid) > restitution ? lo : hi) = mid;
  }
  const double factor = 0.5 * (lo + hi);
  const std::lock_guard<std::mutex> lock(mutex);
  solved.emplace_back(restitution, factor);
  return factor;
}

}  // namespace agglo
