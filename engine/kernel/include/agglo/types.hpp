#pragma once
// Small shared vocabulary of the engine: the vector type and the error types.
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <cstdint>
#include <stdexcept>
#include <string>

namespace agglo {

using Vec3 = Eigen::Vector3d;
using Index = std::uint32_t;

// Bad user input: a parameter, a file or a config value. The message names what, where and
// which value; the CLI turns it into a non-zero exit.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The simulation itself went wrong (a particle blew up, a NaN appeared).
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Loops over fewer items than this run on one thread: below it, starting a parallel region
// costs more than the work (a two-particle test would spend its time in OpenMP).
inline constexpr std::int64_t parallel_threshold_default = 2048;
// The threshold in force: parallel_threshold_default, or AGGLO_PARALLEL_THRESHOLD from the
// environment (read once), so that `bench/thread-speedup` can measure where threads start to pay.
std::int64_t parallel_threshold();

inline constexpr double pi = 3.14159265358979323846;

}  // namespace agglo
