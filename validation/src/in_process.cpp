// The in-process simulator of laboratory tests, and the mapping of conditions to overrides.
#include <filesystem>
#include <map>
#include <memory>

#include "agglo/case_config.hpp"
#include "agglo/json.hpp"
#include "agglo/lab_test.hpp"
#include "agglo/types.hpp"
#include "agglo/validation.hpp"

namespace agglo {

Overrides condition_overrides(const Conditions& c) {
  Overrides o;
  const bool impact = c.test == "impact";
  if (!c.shape.empty()) o.emplace_back("specimen.shape", c.shape);
  if (c.size > 0) o.emplace_back(impact ? "specimen.equivalent_diameter" : "specimen.diameter", format_double(c.size));
  if (!impact && c.strain_rate > 0) o.emplace_back("test.strain_rate", format_double(c.strain_rate));
  if (impact && c.velocity > 0) o.emplace_back("impact.velocity", format_double(c.velocity));
  if (impact && !c.mode.empty()) o.emplace_back("impact.mode", c.mode);
  return o;
}

Simulator in_process_lab_simulator(const std::string& bases_dir, const Overrides& common) {
  auto cache = std::make_shared<std::map<std::string, Particles>>();
  return [bases_dir, common, cache](const std::vector<SimJob>& jobs) {
    std::vector<SimOutcome> out;
    for (const SimJob& j : jobs) {
      SimOutcome r;
      try {
        if (j.conditions.test == "impact") throw InputError("the in-process simulator runs laboratory tests only");
        Overrides sets = common;
        const Overrides cond = condition_overrides(j.conditions);
        sets.insert(sets.end(), cond.begin(), cond.end());
        sets.emplace_back("specimen.seed", std::to_string(j.seed));
        sets.insert(sets.end(), j.sets.begin(), j.sets.end());
        const std::string base = (std::filesystem::path(bases_dir) / (j.conditions.test + ".toml")).string();
        const CaseConfig c = read_case_config(base, sets);
        const std::string key = j.conditions.test + "_" + c.specimen.shape + "_" + format_double(c.specimen.diameter) + "_" +
                                std::to_string(c.specimen.seed);
        auto it = cache->find(key);
        if (it == cache->end()) it = cache->emplace(key, lab_specimen(c).particles).first;
        const LabResult lab = run_lab_test(c, it->second);
        r.values["ucs"] = lab.kind == TestKind::uniaxial ? lab.peak_stress : 0.0;
        r.values["youngs_modulus"] = lab.youngs_modulus;
        r.values["poisson_ratio"] = lab.poisson_ratio;
        r.values["tensile_strength"] = lab.tensile_strength;
        r.values["peak_stress"] = lab.peak_stress;
        r.values["peak_cracks_near_platens"] = lab.peak_cracks_near_platens;
        r.values["strain_rate"] = c.test.strain_rate;
        r.values["diameter"] = lab.diameter;
        r.values["damage_ratio"] =
            lab.bonds_initial ? static_cast<double>(lab.bonds_broken) / static_cast<double>(lab.bonds_initial) : 0.0;
        r.ok = true;
      } catch (const std::exception& e) {
        r.error = e.what();
      }
      out.push_back(r);
    }
    return out;
  };
}

}  // namespace agglo
