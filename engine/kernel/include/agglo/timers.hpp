#pragma once
// Per-phase wall-clock timers of the step loop (the idea of Taichi-DEM's phase timers).
#include <array>
#include <chrono>
#include <string_view>

namespace agglo {

enum class Phase { neighbours = 0, contacts, bonds, walls, integration, count };

inline constexpr std::array<std::string_view, static_cast<int>(Phase::count)> phase_names = {
    "neighbours", "contacts", "bonds", "walls", "integration"};

class PhaseTimers {
 public:
  using clock = std::chrono::steady_clock;
  void add(Phase p, clock::duration d) { seconds_[static_cast<int>(p)] += std::chrono::duration<double>(d).count(); }
  [[nodiscard]] double seconds(Phase p) const { return seconds_[static_cast<int>(p)]; }
  [[nodiscard]] double total() const {
    double t = 0.0;
    for (double s : seconds_) t += s;
    return t;
  }
  void reset() { seconds_.fill(0.0); }

 private:
  std::array<double, static_cast<int>(Phase::count)> seconds_{};
};

// Adds the time from construction to destruction to one phase.
class ScopedPhase {
 public:
  ScopedPhase(PhaseTimers& t, Phase p) : timers_(t), phase_(p), start_(PhaseTimers::clock::now()) {}
  ~ScopedPhase() { timers_.add(phase_, PhaseTimers::clock::now() - start_); }
  ScopedPhase(const ScopedPhase&) = delete;
  ScopedPhase& operator=(const ScopedPhase&) = delete;

 private:
  PhaseTimers& timers_;
  Phase phase_;
  PhaseTimers::clock::time_point start_;
};

}  // namespace agglo
