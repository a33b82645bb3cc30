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

// Mean and std from the material; std 0 gives the constant law.
std::unique_ptr<StrengthDistribution> make_strength_distribution(double mean, double std_dev,
                                                                 std::uint64_t seed);

// Counter-based hash (SplitMix64 finaliser) behind the keyed samples.
std::uint64_t mix64(std::uint64_t x);
// Uniform in (0, 1) from a key.
double uniform_open01(std::uint64_t key);

}  // namespace agglo
