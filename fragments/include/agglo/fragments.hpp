#pragma once
// Fragments: connected components of the particles over intact bonds. A fragment has two or
// more particles; a lone particle is debris. Labels are stable from frame to frame: when a
// fragment splits, its largest piece (by mass) keeps the id and the others take new ones.
#include <cstdint>
#include <string>
#include <vector>

#include "agglo/bonds.hpp"
#include "agglo/particles.hpp"
#include "agglo/state_archive.hpp"

namespace agglo {

// Union-find over intact bonds, O((N + B) alpha(N)); returns a root per particle.
std::vector<Index> connected_components(std::size_t particles, const Bonds& bonds);

// Number of fragments (components of two or more particles) over intact bonds.
std::size_t count_fragments(std::size_t particles, const Bonds& bonds);

class FragmentLabeller {
 public:
  // Labels the particles; ids persist across calls where fragments persist.
  const std::vector<std::int64_t>& label(const Particles& p, const Bonds& bonds);
  [[nodiscard]] const std::vector<std::int64_t>& labels() const { return labels_; }
  // Restart: the labels and the next id, under `prefix`
  void save_state(StateArchive& archive, const std::string& prefix) const;
  void restore_state(const StateArchive& archive, const std::string& prefix);

 private:
  std::vector<std::int64_t> labels_;
  std::int64_t next_id_ = 0;
};

struct Fragment {
  std::int64_t id = 0;
  std::size_t particles = 0;
  double mass = 0.0;                 // kg
  double equivalent_diameter = 0.0;  // m, of the sphere of the particles' volume
  Vec3 centroid = Vec3::Zero();      // m, centre of mass
  Vec3 velocity = Vec3::Zero();      // m/s, of the centre of mass
  double hull_volume = 0.0;          // m^3, convex hull of the particle centres (0 below 4 non-coplanar)
  double hull_area = 0.0;            // m^2
  double hull_sphericity = 0.0;      // Wadell sphericity of the hull (0 when the hull is flat)
  double aspect_intermediate = 1.0;  // principal-axis ratios: b/a and c/a, a the longest
  double aspect_short = 1.0;
};

struct FragmentReport {
  std::vector<Fragment> fragments;  // by mass, largest first; debris included (particles == 1)
  std::size_t fragment_count = 0;   // with two or more particles
  std::size_t debris_count = 0;
  double total_mass = 0.0;
  double largest_fragment_mass_fraction = 0.0;
  double d10 = 0.0, d50 = 0.0, d90 = 0.0;  // m, sizes with 10, 50, 90 % of the mass finer
  double t10 = 0.0;  // mass fraction finer than a tenth of the original equivalent size
};

// Per-fragment and per-case statistics of a labelled frame. `original_diameter` is the
// equivalent diameter of the intact specimen (for t10).
FragmentReport fragment_report(const Particles& p, const std::vector<std::int64_t>& labels, double original_diameter);

// Cumulative mass fraction passing `size` (m), by equivalent diameter.
double mass_fraction_finer(const FragmentReport& r, double size);

// fragments.csv: one row per fragment, debris included, numbers at round-trip precision.
void write_fragments_csv(const std::string& path, const FragmentReport& r);

}  // namespace agglo
