#include "agglo/csv_units.hpp"
#include "agglo/fragment_analysis.hpp"

#include <filesystem>
#include <sstream>

#include "agglo/fragment_sink.hpp"
#include "agglo/json.hpp"
#include "agglo/vtu_reader.hpp"

namespace agglo {

namespace fs = std::filesystem;

CaseFragments analyse_case_frames(const std::string& case_dir, double original_diameter) {
  const auto particle_frames = read_pvd((fs::path(case_dir) / "particles.pvd").string());
  const auto bond_frames = read_pvd((fs::path(case_dir) / "bonds.pvd").string());
  if (particle_frames.empty() || particle_frames.size() != bond_frames.size())
    throw InputError(case_dir + ": particles.pvd and bonds.pvd must list the same, non-empty frames");
  CaseFragments out;
  FragmentLabeller labeller;
  for (std::size_t f = 0; f < particle_frames.size(); ++f) {
    const VtuFrame pf = read_vtu((fs::path(case_dir) / particle_frames[f].second).string());
    const VtuFrame bf = read_vtu((fs::path(case_dir) / bond_frames[f].second).string());
    const std::vector<double> x = pf.points_array.as_double();
    const std::vector<double> radius = pf.point_data.at("radius").as_double();
    const std::vector<double> mass = pf.point_data.at("mass").as_double();
    const std::vector<double> velocity = pf.point_data.at("velocity").as_double();
    Particles p;
    for (std::size_t i = 0; i < pf.points; ++i) {
      p.add({x[3 * i], x[3 * i + 1], x[3 * i + 2]}, radius[i], 1.0, {velocity[3 * i], velocity[3 * i + 1], velocity[3 * i + 2]});
      p.mass[i] = mass[i];
    }
    const std::vector<std::int64_t> conn = bf.connectivity.as_int();
    const std::vector<std::int64_t> intact = bf.cell_data.at("intact").as_int();
    Bonds b;
    for (std::size_t k = 0; k < bf.cells; ++k) {
      b.a.push_back(static_cast<Index>(conn[2 * k]));
      b.b.push_back(static_cast<Index>(conn[2 * k + 1]));
      b.status.push_back(intact[k] ? BondStatus::intact : BondStatus::broken_tensile);
    }
    if (original_diameter <= 0.0) original_diameter = equivalent_diameter(p);
    const std::vector<std::int64_t>& labels = labeller.label(p, b);
    out.history.add_frame(particle_frames[f].first, p, labels);
    FragmentReport r = fragment_report(p, labels, original_diameter);
    out.frames.push_back({particle_frames[f].first, r.fragment_count, r.debris_count, r.largest_fragment_mass_fraction});
    if (f + 1 == particle_frames.size()) out.final = std::move(r);
  }
  return out;
}

void write_fragment_series_csv(const std::string& path, const std::vector<FrameFragments>& frames) {
  std::ostringstream s;
  s << "time,fragment_count,debris_count,largest_fragment_mass_fraction\n";
  for (const auto& f : frames)
    s << format_double(f.time) << ',' << f.fragment_count << ',' << f.debris_count << ','
      << format_double(f.largest_fragment_mass_fraction) << '\n';
  write_csv_with_units(path, s.str());
}

}  // namespace agglo
