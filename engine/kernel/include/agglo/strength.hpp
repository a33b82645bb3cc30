#pragma once
// Bond-strength distributions: one interface, one class per law, so that Weibull or other
// distributions can be added without touching the bond kernel. Samples are keyed by
// (seed, bond index), not drawn from a shared stream, so they do not depend on install order or
// thread count.
#include <cstdint>
#include <memory>
#include <string>

namespace agglo {

class StrengthDistribution {
 public:
  virtual ~StrengthDistribution() = default;
  // Strength in Pa of the bond with this key (a bond index).
  [[nodiscard]] virtual double sample(std::uint64_t key) const = 0;
  [[nodiscard]] virtual std::string describe() const = 0;
};

// Every bond has the mean strength.
class ConstantStrength final : public StrengthDistribution {
 public:
  explicit ConstantStrength(double value) : value_(value) {}
  [[nodiscard]] double sample(std::uint64_t) const override { return value_; }
  [[nodiscard]] std::string describe() const override;

 private:
  double value_;
};

// Normal with mean and standard deviation, truncated at zero by redrawing: the distribution of
// Potyondy & Cundall 2004 (section 3.1, strengths "normally distributed").
class TruncatedNormalStrength final : public StrengthDistribution {
 public:
  TruncatedNormalStrength(double mean, double std_dev, std::uint64_t seed)
      : mean_(mean), std_dev_(std_dev), seed_(seed) {}
  [[nodiscard]] double sample(std::uint64_t key) const override;
  [[nodiscard]] std::string describe() const override;

 private:
  double mean_, std_dev_;
  std::uint64_t seed_;
};

// Two-parameter Weibull with modulus m and the scale chosen so that the mean is `mean`:
// scale = mean / Gamma(1 + 1/m); variance = scale^2 [Gamma(1 + 2/m) - Gamma(1 + 1/m)^2].
// Sampled by inversion, x = scale (-ln u)^(1/m). The weakest-link law of brittle strength
// (Weibull 1951): a low m gives a wide scatter and, through the weakest bond of a larger
// specimen, a size effect.
class WeibullStrength final : public StrengthDistribution {
 public:
  WeibullStrength(double mean, double modulus, std::uint64_t seed);
  [[nodiscard]] double sample(std::uint64_t key) const override;
  [[nodiscard]] std::string describe() const override;
  [[nodiscard]] double scale() const { return scale_; }
  [[nodiscard]] double modulus() const { return modulus_; }
  // The analytic moments, for tests and reports.
  [[nodiscard]] static double mean_of(double scale, double modulus);
  [[nodiscard]] static double variance_of(double scale, double modulus);

 private:
  double mean_, modulus_, scale_;
  std::uint64_t seed_;
};

// Mean and std from the material; std 0 gives the constant law.
std::unique_ptr<StrengthDistribution> make_strength_distribution(double mean, double std_dev,
                                                                 std::uint64_t seed);
// "normal" (mean, std) or "weibull" (mean, modulus m); the std is unused by the Weibull law.
std::unique_ptr<StrengthDistribution> make_strength_distribution(const std::string& law, double mean,
                                                                 double std_dev, double weibull_modulus,
                                                                 std::uint64_t seed);

// Counter-based hash (SplitMix64 finaliser) behind the keyed samples.
std::uint64_t mix64(std::uint64_t x);
// Uniform in (0, 1) from a key.
double uniform_open01(std::uint64_t key);

}  // namespace agglo
