#include "agglo/csv_units.hpp"
#include "agglo/size_distribution.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "agglo/json.hpp"

namespace agglo {

SizeDistribution size_distribution(const FragmentReport& r, double original_diameter, double resolution) {
  SizeDistribution d;
  d.original_diameter = original_diameter;
  d.resolution = resolution;
  if (!(original_diameter > 0.0) || !(resolution > 0.0))
    throw InputError("size distribution: the original size and the resolution must be positive");
  double above = 1.0;  // the whole mass passes an infinitely coarse sieve above D0
  for (int k = 0;; ++k) {
    const double x = original_diameter * std::pow(2.0, -0.5 * k);
    const double passing = std::clamp(mass_fraction_finer(r, x), 0.0, 1.0);  // a sum of masses may round past 1
    d.sieve.push_back(x);
    d.passing.push_back(passing);
    d.retained.push_back(std::max(0.0, above - passing));
    above = passing;
    if (x < resolution || k > 200) break;
  }
  for (std::size_t k = 0; k < t_family.size(); ++k) {
    const double x = original_diameter / t_family[k];
    d.t[k] = mass_fraction_finer(r, x);
    d.t_resolved[k] = x >= resolved_size(resolution);
  }
  // Both fits are straight lines by least squares over the resolved sieves with 0 < P < 1:
  // Rosin-Rammler, ln(-ln(1 - P)) = n ln x - n ln x63; Gates-Gaudin-Schuhmann, P = (x / k)^m below
  // its size modulus k, ln P = m ln x - m ln k.
  struct LineFit {
    double slope, intercept;
    std::size_t points;
  };
  const auto fit = [&](auto y_of) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    std::size_t m = 0;
    for (std::size_t k = 0; k < d.sieve.size(); ++k) {
      const double p = d.passing[k];
      if (d.sieve[k] < resolved_size(resolution) || !(p > 0.0 && p < 1.0)) continue;
      const double x = std::log(d.sieve[k]), y = y_of(p);
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
      ++m;
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double den = static_cast<double>(m) * sxx - sx * sx;
    if (m < 2 || !(den > 0.0)) return LineFit{nan, nan, m};
    const double slope = (static_cast<double>(m) * sxy - sx * sy) / den;
    return LineFit{slope, (sy - slope * sx) / static_cast<double>(m), m};
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const LineFit rr = fit([](double p) { return std::log(-std::log1p(-p)); });
  d.rosin_rammler_points = rr.points;
  d.rosin_rammler_n = rr.slope;
  d.rosin_rammler_x63 = rr.slope > 0.0 ? std::exp(-rr.intercept / rr.slope) : nan;
  const LineFit ggs = fit([](double p) { return std::log(p); });
  d.gates_gaudin_schuhmann_m = ggs.slope;
  d.gates_gaudin_schuhmann_k = ggs.slope > 0.0 ? std::exp(-ggs.intercept / ggs.slope) : nan;
  return d;
}

void write_size_distribution_csv(const std::string& path, const SizeDistribution& d) {
  std::ostringstream s;
  s << "sieve_m,retained,passing,resolved\n";
  for (std::size_t k = 0; k < d.sieve.size(); ++k)
    s << format_double(d.sieve[k]) << ',' << format_double(d.retained[k]) << ',' << format_double(d.passing[k]) << ','
      << (d.sieve[k] >= resolved_size(d.resolution) ? 1 : 0) << '\n';
  write_csv_with_units(path, s.str());
}

}  // namespace agglo
