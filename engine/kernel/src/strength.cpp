#include "agglo/strength.hpp"

#include <cmath>
#include <sstream>

#include "agglo/types.hpp"

namespace agglo {

std::uint64_t mix64(std::uint64_t x) {
  // SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective avalanche mix.
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double uniform_open01(std::uint64_t key) {
  // 53 random bits, shifted by half an ulp so neither 0 nor 1 occurs.
  return (static_cast<double>(mix64(key) >> 11) + 0.5) * 0x1.0p-53;
}

std::string ConstantStrength::describe() const {
  std::ostringstream s;
  s << "constant " << value_ << " Pa";
  return s.str();
}

double TruncatedNormalStrength::sample(std::uint64_t key) const {
  // Box–Muller on two keyed uniforms; redraw with the next attempt index while negative.
  for (std::uint64_t attempt = 0;; ++attempt) {
    const std::uint64_t base = mix64(seed_ ^ mix64(key * 64 + attempt));
    const double u1 = uniform_open01(base);
    const double u2 = uniform_open01(base + 1);
    const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * pi * u2);
    const double value = mean_ + std_dev_ * z;
    if (value >= 0.0 || attempt >= 63) return value >= 0.0 ? value : 0.0;
  }
}

std::string TruncatedNormalStrength::describe() const {
  std::ostringstream s;
  s << "normal, mean " << mean_ << " Pa, std " << std_dev_ << " Pa, truncated at 0";
  return s.str();
}

std::unique_ptr<StrengthDistribution> make_strength_distribution(double mean, double std_dev,
                                                                 std::uint64_t seed) {
  if (std_dev > 0.0) return std::make_unique<TruncatedNormalStrength>(mean, std_dev, seed);
  return std::make_unique<ConstantStrength>(mean);
}

WeibullStrength::WeibullStrength(double mean, double modulus, std::uint64_t seed)
    : mean_(mean), modulus_(modulus), scale_(mean / std::tgamma(1.0 + 1.0 / modulus)), seed_(seed) {}

double WeibullStrength::sample(std::uint64_t key) const {
  const double u = uniform_open01(mix64(seed_ ^ mix64(key * 64 + 63)));
  return scale_ * std::pow(-std::log(u), 1.0 / modulus_);
}

double WeibullStrength::mean_of(double scale, double modulus) { return scale * std::tgamma(1.0 + 1.0 / modulus); }

double WeibullStrength::variance_of(double scale, double modulus) {
  const double g1 = std::tgamma(1.0 + 1.0 / modulus);
  return scale * scale * (std::tgamma(1.0 + 2.0 / modulus) - g1 * g1);
}

std::string WeibullStrength::describe() const {
  std::ostringstream s;
  s << "weibull, mean " << mean_ << " Pa, modulus " << modulus_ << ", scale " << scale_ << " Pa";
  return s.str();
}

std::unique_ptr<StrengthDistribution> make_strength_distribution(const std::string& law, double mean,
                                                                 double std_dev, double weibull_modulus,
                                                                 std::uint64_t seed) {
  if (law == "weibull" && mean > 0.0) return std::make_unique<WeibullStrength>(mean, weibull_modulus, seed);
  return make_strength_distribution(mean, std_dev, seed);
}

}  // namespace agglo
