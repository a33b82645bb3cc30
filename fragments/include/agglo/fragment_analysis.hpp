#pragma once
// `agglo fragments CASE_DIR`: the fragment detector over a case's saved frames.
#include <string>

#include "agglo/fragment_history.hpp"
#include "agglo/fragments.hpp"

namespace agglo {

struct FrameFragments {
  double time = 0.0;
  std::size_t fragment_count = 0, debris_count = 0;
  double largest_fragment_mass_fraction = 0.0;
};

struct CaseFragments {
  FragmentReport final;               // the last frame
  std::vector<FrameFragments> frames; // every saved frame, in order
  FragmentHistory history;            // every frame's fragments, one row each
};

// Labels every frame of particles.pvd/bonds.pvd in `case_dir` (ids stable across frames) and
// reports the last. `original_diameter` <= 0: the equal-volume diameter of all particles.
CaseFragments analyse_case_frames(const std::string& case_dir, double original_diameter);

// fragments_series.csv: time, fragment_count, debris_count, largest_fragment_mass_fraction.
void write_fragment_series_csv(const std::string& path, const std::vector<FrameFragments>& frames);

}  // namespace agglo
