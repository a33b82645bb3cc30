// agglo._core: the engine in the Python process (issue 16, section 3). What a pure-Python reader
// cannot do well: run a case in process (the CLI's own run and resume, app/commands.hpp), read an
// agglomerate file with the engine's own reader and checks, and make a case's specimen and its bond
// network exactly as a run would (packing or the cache, then install_bonds with the case's seed).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <string>
#include <vector>

#include "agglo/agglomerate_file.hpp"
#include "agglo/bonds.hpp"
#include "agglo/case_config.hpp"
#include "agglo/impact_case.hpp"
#include "agglo/output_error.hpp"
#include "agglo/provenance.hpp"
#include "agglo/series_h5.hpp"
#include "agglo/specimen.hpp"
#include "commands.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace py = pybind11;

namespace {

// An (n, 3) float64 array of a vector of Vec3 (Eigen's Vector3d: three contiguous doubles).
py::array_t<double> vec3_array(const std::vector<agglo::Vec3>& v) {
  py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (py::ssize_t k = 0; k < 3; ++k) m(static_cast<py::ssize_t>(i), k) = v[i][k];
  return a;
}

template <class T>
py::array_t<T> array_of(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(T));
  return a;
}

py::dict particles_dict(const agglo::Particles& p, bool with_mass) {
  py::dict d;
  d["position"] = vec3_array(p.position);
  d["radius"] = array_of(p.radius);
  d["velocity"] = vec3_array(p.velocity);
  d["angular_velocity"] = vec3_array(p.angular_velocity);
  if (with_mass) {
    d["mass"] = array_of(p.mass);
    d["inertia"] = array_of(p.inertia);
  }
  return d;
}

py::dict bonds_dict(const agglo::Bonds& b) {
  py::dict d;
  std::vector<std::int64_t> a(b.a.begin(), b.a.end()), bb(b.b.begin(), b.b.end());
  d["a"] = array_of(a);
  d["b"] = array_of(bb);
  d["rest_length"] = array_of(b.rest_length);
  d["tensile_strength"] = array_of(b.tensile_strength);
  d["cohesion"] = array_of(b.cohesion);
  return d;
}

// The case's OpenMP threads for one call, the process's own afterwards.
struct ThreadScope {
  int before = 1;
  explicit ThreadScope(int threads) {
#ifdef _OPENMP
    before = omp_get_max_threads();
    if (threads > 0) omp_set_num_threads(threads);
#else
    (void)threads;
#endif
  }
  ~ThreadScope() {
#ifdef _OPENMP
    omp_set_num_threads(before);
#endif
  }
  ThreadScope(const ThreadScope&) = delete;
  ThreadScope& operator=(const ThreadScope&) = delete;
};

// The provenance's command line: the CLI command the call is equivalent to, named as in process.
void record_command(std::vector<std::string> args) {
  args.insert(args.begin(), "agglo (in process: python agglo._core)");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  agglo::set_command_line(static_cast<int>(argv.size()), argv.data());
}

std::vector<std::string> with_sets(std::vector<std::string> args, const std::vector<std::string>& sets) {
  for (const auto& s : sets) {
    args.emplace_back("--set");
    args.push_back(s);
  }
  return args;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "agglo's engine in process: run and resume a case, read an agglomerate, make a case's specimen";
  agglo::keep_hdf5_out_of_exit();

  // agglo's three kinds of error, as the CLI's exit codes 2, 3 and 5 tell them apart
  static py::exception<agglo::InputError> input_error(m, "InputError", PyExc_ValueError);
  static py::exception<agglo::SimulationError> simulation_error(m, "SimulationError", PyExc_RuntimeError);
  static py::exception<agglo::OutputError> output_error(m, "OutputError", PyExc_OSError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const agglo::InputError& e) {
      input_error(e.what());
    } catch (const agglo::SimulationError& e) {
      simulation_error(e.what());
    } catch (const agglo::OutputError& e) {
      output_error(e.what());
    }
  });

  m.def("version", &agglo::version_line, "agglo's version, commit and build type");

  m.def(
      "case_output_dir",
      [](const std::string& case_path, const std::vector<std::string>& sets) {
        return agglo::read_case_config(case_path, agglo::commands::parse_sets(sets)).output.dir;
      },
      py::arg("case_path"), py::arg("sets") = std::vector<std::string>{},
      "The output folder of a case ([output] dir, relative paths as the CLI resolves them)");

  m.def(
      "run_case",
      [](const std::string& case_path, const std::string& out, const std::vector<std::string>& sets, bool overwrite,
         const std::string& restart, int threads, int verbosity) {
        std::vector<std::string> args = with_sets({"run", case_path}, sets);
        if (!out.empty()) args.insert(args.end(), {"--out", out});
        if (overwrite) args.emplace_back("--overwrite");
        if (!restart.empty()) args.insert(args.end(), {"--restart", restart});
        record_command(args);
        const py::gil_scoped_release release;  // the run calls no Python
        const ThreadScope scope(threads);
        agglo::commands::set_verbosity(verbosity);
        return agglo::commands::run_case(case_path, out, sets, overwrite, restart);
      },
      py::arg("case_path"), py::arg("out") = "", py::arg("sets") = std::vector<std::string>{},
      py::arg("overwrite") = false, py::arg("restart") = "", py::arg("threads") = 0, py::arg("verbosity") = -1,
      "agglo run in process; returns the exit status (0, or 128 + the signal that stopped it at a checkpoint)");

  m.def(
      "resume_case",
      [](const std::string& dir, const std::vector<std::string>& sets, int threads, int verbosity) {
        record_command(with_sets({"resume", dir}, sets));
        const py::gil_scoped_release release;
        const ThreadScope scope(threads);
        agglo::commands::set_verbosity(verbosity);
        return agglo::commands::resume_case(dir, sets);
      },
      py::arg("dir"), py::arg("sets") = std::vector<std::string>{}, py::arg("threads") = 0, py::arg("verbosity") = -1,
      "agglo resume in process; returns the exit status");

  m.def(
      "read_agglomerate",
      [](const std::string& path, double density) {
        // the engine's reader: CSV or HDF5 by extension, every particle checked in bounds
        const agglo::Particles p = agglo::load_agglomerate(path, density > 0.0 ? density : 1.0);
        py::dict d = particles_dict(p, density > 0.0);
        d["description"] = agglo::agglomerate_description(path);
        return d;
      },
      py::arg("path"), py::arg("density") = 0.0,
      "An agglomerate file (.h5 or .csv) as arrays; mass and inertia too when density (kg/m^3) is given");

  m.def(
      "specimen",
      [](const std::string& case_path, const std::vector<std::string>& sets, int threads) {
        agglo::Specimen sp;
        agglo::Bonds bonds;
        bool from_cache = false;
        agglo::CaseConfig c;
        {
          const py::gil_scoped_release release;
          const ThreadScope scope(threads);
          c = agglo::read_case_config(case_path, agglo::commands::parse_sets(sets));
          if (c.specimen.shape == "particles") {
            sp.particles = agglo::load_agglomerate(c.specimen.file, c.material.density);
          } else {
            sp = agglo::case_specimen(c, &from_cache, nullptr);
          }
          bonds = agglo::install_bonds(sp.particles, c.material.bond, static_cast<std::uint64_t>(c.specimen.seed));
        }
        py::dict d;
        d["particles"] = particles_dict(sp.particles, true);
        d["bonds"] = bonds_dict(bonds);
        d["report_json"] = c.specimen.shape == "particles" ? std::string("{}")
                                                           : agglo::specimen_json(sp.report, from_cache).str();
        d["from_cache"] = from_cache;
        return d;
      },
      py::arg("case_path"), py::arg("sets") = std::vector<std::string>{}, py::arg("threads") = 0,
      "A case's specimen as its run makes it (packed, or reloaded from [specimen] cache) with the bonds its run "
      "installs (the case's material and seed), before settling and launch");
}
