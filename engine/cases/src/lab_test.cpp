#include "agglo/csv_units.hpp"
#include "agglo/lab_test.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <ostream>
#include <sstream>

#include "agglo/json.hpp"
#include "agglo/provenance.hpp"
#include "agglo/series_h5.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace agglo {

namespace fs = std::filesystem;

Specimen lab_specimen(const CaseConfig& c, bool* from_cache, std::ostream* log) {
  if (c.specimen.shape != "cylinder" && c.specimen.shape != "disc")
    throw InputError(c.source + ": a laboratory test needs [specimen] shape = \"cylinder\" or \"disc\"");
  return case_specimen(c, from_cache, log);
}

double brazilian_tensile_strength(double force, double diameter, double thickness) {
  return 2.0 * force / (pi * diameter * thickness);
}

ElasticFit fit_elastic(const std::vector<LabSample>& curve, std::size_t peak_index, double low, double high) {
  ElasticFit fit;
  fit.youngs_modulus = fit.poisson_ratio = std::numeric_limits<double>::quiet_NaN();
  if (curve.empty()) return fit;
  peak_index = std::min(peak_index, curve.size() - 1);
  const double peak = curve[peak_index].stress;
  double sx = 0, sy = 0, sl = 0;
  std::size_t n = 0;
  auto in_window = [&](const LabSample& s) { return s.stress >= low * peak && s.stress <= high * peak; };
  for (std::size_t i = 0; i <= peak_index; ++i) {
    if (!in_window(curve[i])) continue;
    sx += curve[i].strain;
    sy += curve[i].stress;
    sl += curve[i].lateral_strain;
    ++n;
  }
  fit.points = n;
  if (n < 3) return fit;
  const double count = static_cast<double>(n);
  const double mx = sx / count, my = sy / count, ml = sl / count;
  double sxx = 0, sxy = 0, sxl = 0;
  for (std::size_t i = 0; i <= peak_index; ++i) {
    if (!in_window(curve[i])) continue;
    const double dx = curve[i].strain - mx;
    sxx += dx * dx;
    sxy += dx * (curve[i].stress - my);
    sxl += dx * (curve[i].lateral_strain - ml);
  }
  if (!(sxx > 0.0)) return fit;
  fit.youngs_modulus = sxy / sxx;
  fit.poisson_ratio = sxl / sxx;  // lateral expansion per unit axial shortening
  return fit;
}

namespace {

// A laboratory test's checkpoint beside the simulation's state: the test's geometry, the
// record so far and the loop's counters, one field list for saving and restoring each
// (state_archive.hpp).
template <class Io, class R> void lab_result_fields(const Io& io, R& r) {
  io("lab/local_damping", r.local_damping);
  io("lab/bonds_initial", r.bonds_initial);
  io("lab/particles", r.particles);
  io("lab/coordination", r.coordination);
  io("lab/diameter", r.diameter);
  io("lab/thickness", r.thickness);
  io("lab/area", r.area);
  io("lab/initial_length", r.initial_length);
  io("lab/platen_speed", r.platen_speed);
  io("lab/grip_particles", r.grip_particles);
  io("lab/peak_index", r.peak_index);
}

constexpr std::pair<const char*, double LabSample::*> curve_values[] = {
    {"lab/curve/time", &LabSample::time},
    {"lab/curve/strain", &LabSample::strain},
    {"lab/curve/stress", &LabSample::stress},
    {"lab/curve/lateral_strain", &LabSample::lateral_strain},
    {"lab/curve/force_bottom", &LabSample::force_bottom},
    {"lab/curve/force_top", &LabSample::force_top}};
constexpr std::pair<const char*, std::size_t LabSample::*> curve_counts[] = {
    {"lab/curve/cracks_tensile", &LabSample::cracks_tensile}, {"lab/curve/cracks_shear", &LabSample::cracks_shear}};

void save_curve(StateArchive& a, const std::vector<LabSample>& curve) {
  for (const auto& [name, member] : curve_values) {
    std::vector<double> v;
    for (const auto& x : curve) v.push_back(x.*member);
    a.put(name, v);
  }
  for (const auto& [name, member] : curve_counts) {
    std::vector<std::uint64_t> v;
    for (const auto& x : curve) v.push_back(x.*member);
    a.put(name, v);
  }
}

std::vector<LabSample> curve_of(const StateArchive& a) {
  std::vector<LabSample> curve;
  for (const auto& [name, member] : curve_values) {
    std::vector<double> v;
    a.get(name, v);
    curve.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) curve[i].*member = v[i];
  }
  for (const auto& [name, member] : curve_counts) {
    std::vector<std::uint64_t> v;
    a.get(name, v);
    if (v.size() != curve.size()) throw InputError("checkpoint: " + std::string(name) + " has the wrong length");
    for (std::size_t i = 0; i < v.size(); ++i) curve[i].*member = static_cast<std::size_t>(v[i]);
  }
  return curve;
}

// The loop's own state: the platen loads summed since the last sample, the crack counts seen,
// where the post-peak drop began, the frames written, and whether the test has ended.
struct LabLoop {
  double sum_bottom = 0.0, sum_top = 0.0;
  std::uint64_t summed = 0;
  std::size_t broken_seen = 0, tensile = 0, shear = 0;
  double below_since = -1.0;  // strain at which the stress fell below the fraction of the peak
  std::uint64_t frame = 0;
  bool finished = false;
};

template <class Io, class L> void loop_fields(const Io& io, L& l) {
  io("lab/loop/sum_bottom", l.sum_bottom);
  io("lab/loop/sum_top", l.sum_top);
  io("lab/loop/summed", l.summed);
  io("lab/loop/broken_seen", l.broken_seen);
  io("lab/loop/tensile", l.tensile);
  io("lab/loop/shear", l.shear);
  io("lab/loop/below_since", l.below_since);
  io("lab/loop/frame", l.frame);
  io("lab/loop/finished", l.finished);
}

}  // namespace

LabResult run_lab_test(const CaseConfig& c, Particles p, const LabRunHooks& hooks) {
  const TestConfig& t = c.test;
  if (t.kind == TestKind::impact)
    throw InputError(c.source + ": run_lab_test needs [test] kind = uniaxial, brazilian or tension");
  const bool tension = t.kind == TestKind::tension;
  const StateArchive* restart = hooks.control.restart ? &hooks.control.restart->archive : nullptr;
  LabResult r;
  r.kind = t.kind;
  Material material = c.material;
  if (t.local_damping >= 0.0) material.damping.local = t.local_damping;
  SimulationOptions so;
  so.safety = c.time.safety;
  so.runaway_speed = c.time.runaway_speed;
  so.time_step = c.time.step;  // the Simulation estimates the critical step and resolves it
  // the particles of the middle third of the height carry the lateral strain; each bond's
  // midpoint height at the start, against the middle of the platen gap
  std::vector<Index> middle;
  double radial0 = 0.0;
  std::vector<double> bond_height;
  auto mean_radial = [&](const Particles& q) {
    if (middle.empty()) return 0.0;
    double cx = 0, cy = 0;
    for (Index i : middle) {
      cx += q.position[i].x();
      cy += q.position[i].y();
    }
    cx /= static_cast<double>(middle.size());
    cy /= static_cast<double>(middle.size());
    double sum = 0;
    for (Index i : middle) sum += std::hypot(q.position[i].x() - cx, q.position[i].y() - cy);
    return sum / static_cast<double>(middle.size());
  };
  LabLoop loop;
  std::unique_ptr<Simulation> simulation;
  if (restart) {
    // the test continued: its geometry, record and counters from the checkpoint
    lab_result_fields(StateReader{*restart}, r);
    r.curve = curve_of(*restart);
    r.stop_reason = restart->string("lab/stop_reason");
    loop_fields(StateReader{*restart}, loop);
    restart->get("lab/middle", middle);
    restart->get("lab/bond_height", bond_height);
    radial0 = restart->scalar<double>("lab/radial0");
    so.impact_speed = r.platen_speed;
    simulation = restore_simulation(*restart, material, so);
    if (hooks.log)
      *hooks.log << "agglo: " << to_string(t.kind) << " test continued from " << hooks.control.restart_dir
                 << " at step " << simulation->step_count() << " (strain " << t.strain_rate * simulation->time()
                 << ", " << r.curve.size() << " samples, " << loop.frame << " frames)\n";
  } else {
    r.local_damping = material.damping.local;
    Bonds bonds = install_bonds(p, material.bond, static_cast<std::uint64_t>(c.specimen.seed));
    r.bonds_initial = bonds.size();
    r.particles = p.size();
    r.coordination = mean_coordination(bonds, p.size());
    if (p.size() == 0) throw InputError(c.source + ": the specimen has no particles");

    // platens touching the extreme particles along z
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i = 0; i < p.size(); ++i) {
      lo = std::min(lo, p.position[i].z() - p.radius[i]);
      hi = std::max(hi, p.position[i].z() + p.radius[i]);
    }
    r.diameter = c.specimen.diameter;
    if (t.kind != TestKind::brazilian) {
      r.area = 0.25 * pi * r.diameter * r.diameter;
    } else {
      r.thickness = c.specimen.thickness;
      r.area = r.diameter * r.thickness;  // the loaded diametral plane
    }
    std::vector<Wall> walls = {Wall{Vec3(0, 0, lo), Vec3::UnitZ(), Vec3::Zero()},
                               Wall{Vec3(0, 0, hi), -Vec3::UnitZ(), Vec3::Zero()}};
    if (t.platen == "curved") {
      // ISRM jaws centred on the disc; an arc of +-30 degrees about the loading axis is wider
      // than the ~10 degrees a disc touches at failure (ISRM 1978). A jaw curves away from the
      // disc more slowly than the disc's own surface, so a grain beside the lowest one may stand
      // in it: each jaw backs off until the nearest grain just touches it.
      double cx = 0.0;
      for (std::size_t i = 0; i < p.size(); ++i) cx += p.position[i].x();
      cx /= static_cast<double>(p.size());
      for (Wall& w : walls) {
        w.point.x() = cx;
        w.jaw_radius = t.jaw_radius_ratio * 0.5 * r.diameter;
        w.jaw_axis = Vec3::UnitY();
        w.jaw_half_angle = pi / 6.0;
        // backing off by the largest overlap frees an off-centre grain only by overlap x cos(its
        // angle): repeat until none is left (each pass leaves (1 - cos) of it, ~0.1 at 25 degrees)
        for (int pass = 0; pass < 1000; ++pass) {
          double overlap = 0.0;
          for (std::size_t i = 0; i < p.size(); ++i)
            overlap = std::max(overlap, p.radius[i] - w.gap(p.position[i], 0.0).distance);
          if (overlap <= 1e-12 * w.jaw_radius) break;
          w.point -= overlap * w.normal;
        }
      }
    }
    r.initial_length = (walls[1].point - walls[0].point).dot(walls[0].normal);
    const double closing = t.strain_rate * r.initial_length;  // m/s, both platens together
    r.platen_speed = 0.5 * closing;
    walls[0].velocity = r.platen_speed * walls[0].normal;
    walls[1].velocity = r.platen_speed * walls[1].normal;
    // Direct tension: no platens, two grips (the particles whose centres lie within grip_fraction
    // of the height from either end) pulled apart at the same speeds, as PFC's fixed-velocity
    // balls of a direct tension test; the specimen's ends are held as if glued to end caps.
    std::vector<Index> grip_bottom, grip_top;
    if (tension) {
      const double grip = t.grip_fraction * r.initial_length;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.position[i].z() < lo + grip) grip_bottom.push_back(static_cast<Index>(i));
        else if (p.position[i].z() > hi - grip) grip_top.push_back(static_cast<Index>(i));
      }
      if (grip_bottom.empty() || grip_top.empty())
        throw InputError(c.source + ": [test] grip_fraction = " + format_double(t.grip_fraction) +
                         " leaves a grip without particles");
      r.grip_particles = grip_bottom.size() + grip_top.size();
    }
    if (tension) walls.clear();
    so.impact_speed = r.platen_speed;

    const double mid = 0.5 * (lo + hi);
    if (t.kind == TestKind::uniaxial)
      for (std::size_t i = 0; i < p.size(); ++i)
        if (std::abs(p.position[i].z() - mid) <= r.initial_length / 6.0) middle.push_back(static_cast<Index>(i));
    radial0 = mean_radial(p);

    if (hooks.log) {
      std::ostream& log = *hooks.log;
      log.precision(4);
      log << "agglo: " << to_string(t.kind) << " test: " << r.particles << " particles, " << r.bonds_initial
          << " bonds (coordination " << r.coordination << "), platen separation " << r.initial_length
          << " m, strain rate " << t.strain_rate << " /s (platens at " << r.platen_speed
          << " m/s each), local damping " << r.local_damping;
      if (t.platen == "curved") log << ", ISRM curved jaws of radius " << t.jaw_radius_ratio * 0.5 * r.diameter << " m";
      if (tension) log << "; grips of " << grip_bottom.size() << " and " << grip_top.size() << " particles pulled apart";
      log << "\n";
    }

    bond_height.resize(bonds.size());
    const double gap_middle = walls.empty() ? 0.5 * (lo + hi) : 0.5 * (walls[0].point.z() + walls[1].point.z());
    for (std::size_t k = 0; k < bonds.size(); ++k)
      bond_height[k] = std::abs(0.5 * (p.position[bonds.a[k]].z() + p.position[bonds.b[k]].z()) - gap_middle);

    simulation = std::make_unique<Simulation>(std::move(p), std::move(bonds), std::move(walls), material, so);
    if (tension) {
      simulation->drive(grip_bottom, -r.platen_speed * Vec3::UnitZ());
      simulation->drive(grip_top, r.platen_speed * Vec3::UnitZ());
    }
  }
  Simulation& sim = *simulation;
  if (hooks.log) {
    *hooks.log << "agglo: critical time step " << sim.critical_step().critical << " s; time step " << sim.time_step() << " s\n";
    if (!sim.time_step_warning().empty()) *hooks.log << "agglo: warning: " << sim.time_step_warning() << "\n";
  }
  // the load each end carries, compressive (platens) or tensile (grips) positive
  auto end_load = [&](std::size_t end) {
    if (!tension) return sim.wall_force(end);
    const double fz = sim.driven_force(end).z();  // the specimen pulls the bottom grip up, the top one down
    return end == 0 ? fz : -fz;
  };
  const double dt = sim.time_step();
  r.time_step = dt;
  r.critical_time_step = sim.critical_step().critical;
  const double strain_per_step = t.strain_rate * dt;
  const std::uint64_t max_steps =
      checked_step_count(t.max_strain / t.strain_rate, dt, "test.max_strain / test.strain_rate", c.limits);
  // a test is quasi-static only when the platens creep: a curve needs many steps to max_strain
  if (max_steps < min_lab_steps || strain_per_step > max_lab_strain_per_step) {
    std::ostringstream m;
    m << c.source << ": [test] strain_rate = " << t.strain_rate << " /s strains the specimen by " << strain_per_step
      << " a step, reaching max_strain = " << t.max_strain << " in " << max_steps << " steps (a quasi-static test strains it by at most "
      << max_lab_strain_per_step << " a step, in at least " << min_lab_steps << " steps): lower test.strain_rate";
    throw InputError(m.str());
  }
  const auto every = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(t.strain_interval / strain_per_step)));
  const auto frame_every = hooks.frame_interval > 0.0
                               ? std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(hooks.frame_interval / dt)))
                               : max_steps + 1;
  const std::uint64_t progress_every = std::max<std::uint64_t>(1, max_steps / 200);

  auto sample = [&] {
    LabSample s;
    s.time = sim.time();
    s.strain = t.strain_rate * s.time;
    s.force_bottom = loop.summed ? loop.sum_bottom / static_cast<double>(loop.summed) : end_load(0);
    s.force_top = loop.summed ? loop.sum_top / static_cast<double>(loop.summed) : end_load(1);
    if (t.kind != TestKind::brazilian) {  // uniaxial: platens; tension: grips
      s.stress = platen_stress(s.force_bottom, s.force_top, r.area);
      if (!tension) s.lateral_strain = radial0 > 0.0 ? mean_radial(sim.particles()) / radial0 - 1.0 : 0.0;
    } else {
      s.stress = brazilian_tensile_strength(0.5 * (s.force_bottom + s.force_top), r.diameter, r.thickness);
    }
    if (sim.bonds_broken() != loop.broken_seen) {
      loop.broken_seen = sim.bonds_broken();
      loop.tensile = sim.bonds().broken_count(BondStatus::broken_tensile);
      loop.shear = sim.bonds().broken_count(BondStatus::broken_shear);
    }
    s.cracks_tensile = loop.tensile;
    s.cracks_shear = loop.shear;
    loop.sum_bottom = loop.sum_top = 0.0;
    loop.summed = 0;
    if (r.curve.empty() || s.stress > r.curve[r.peak_index].stress) r.peak_index = r.curve.size();
    r.curve.push_back(s);
  };

  // Checkpoints: the simulation, the sinks, the record and the loop's counters after a step's
  // outputs; the final one once the test has ended (continuing it only finishes the outputs).
  const bool checkpoints = !hooks.checkpoint_dir.empty() && hooks.control.checkpoints;
  std::string last_checkpoint;
  auto write_checkpoint_now = [&](bool final_state) {
    StateArchive a;
    sim.save_state(a);
    for (auto* sink : hooks.sinks) sink->save_state(a);
    lab_result_fields(StateWriter{a}, r);
    save_curve(a, r.curve);
    a.put_string("lab/stop_reason", r.stop_reason);
    loop_fields(StateWriter{a}, loop);
    a.put("lab/middle", middle);
    a.put("lab/bond_height", bond_height);
    a.put_scalar("lab/radial0", radial0);
    if (hooks.save_setup) hooks.save_setup(a);
    last_checkpoint = write_run_checkpoint(hooks.checkpoint_dir, a, c, sim.step_count(), sim.time(), final_state);
  };

  const double window = t.stop_window >= 0.0 ? t.stop_window : (t.kind == TestKind::brazilian ? 0.5 : 0.0);
  std::uint64_t first_step = 1;
  if (restart) {
    for (auto* sink : hooks.sinks) sink->restore_state(*restart, hooks.control.restart_dir, loop.frame);
    first_step = sim.step_count() + 1;
  } else {
    sample();
    for (auto* sink : hooks.sinks) sink->on_frame(sim, loop.frame);
    ++loop.frame;
    r.stop_reason = "max_strain";
  }
  const auto loop_start = std::chrono::steady_clock::now();
  auto last_checkpoint_time = loop_start;
  for (std::uint64_t step = first_step; !loop.finished && step <= max_steps; ++step) {
    sim.step();
    loop.sum_bottom += end_load(0);
    loop.sum_top += end_load(1);
    ++loop.summed;
    bool stop = false;
    if (step % every == 0 || step == max_steps) {
      sample();
      // after the peak: the stress has fallen below the fraction of it, with bonds broken
      // (an elastic specimen's early noise never stops the test), and stayed there over the
      // window (a Brazilian disc crushed locally under a platen reloads: not yet the split)
      const LabSample& now = r.curve.back();
      const LabSample& peak = r.curve[r.peak_index];
      if (sim.bonds_broken() > 0 && peak.stress > 0.0 && now.strain > peak.strain &&
          now.stress < t.stop_fraction * peak.stress) {
        if (loop.below_since < 0.0) loop.below_since = now.strain;
        if (now.strain - loop.below_since >= window * peak.strain) {
          r.stop_reason = "post_peak";
          stop = true;
        }
      } else {
        loop.below_since = -1.0;
      }
    }
    if (!hooks.sinks.empty() && (step % frame_every == 0 || stop || step == max_steps)) {
      for (auto* sink : hooks.sinks) sink->on_frame(sim, loop.frame);
      ++loop.frame;
    }
    if (hooks.progress && (step % progress_every == 0 || step == max_steps))
      hooks.progress(static_cast<double>(step) / static_cast<double>(max_steps), sim);
    const bool last = stop || step == max_steps;
    if (last) loop.finished = true;
    if (checkpoints) {
      if (last) {
        if (c.output.final_checkpoint) write_checkpoint_now(true);
      } else if (hooks.control.stop && *hooks.control.stop) {
        write_checkpoint_now(false);
        throw RunInterrupted("stopped by a signal at step " + std::to_string(step) + " (strain " +
                                 format_double(t.strain_rate * sim.time()) + "); continue with: agglo resume " +
                                 (hooks.control.resume_dir.empty() ? hooks.checkpoint_dir : hooks.control.resume_dir),
                             last_checkpoint);
      } else if (c.output.checkpoint_interval > 0.0 && step % 16 == 0 &&
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint_time).count() >=
                     c.output.checkpoint_interval) {
        write_checkpoint_now(false);
        last_checkpoint_time = std::chrono::steady_clock::now();
      }
    }
  }
  r.loop_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - loop_start).count();
  for (auto* sink : hooks.sinks) sink->finish(sim);

  const LabSample& peak = r.curve[r.peak_index];
  r.peak_stress = peak.stress;
  r.peak_strain = peak.strain;
  r.peak_force = 0.5 * (peak.force_bottom + peak.force_top);
  if (t.kind == TestKind::uniaxial) {
    const ElasticFit fit = fit_elastic(r.curve, r.peak_index, t.fit_low, t.fit_high);
    r.youngs_modulus = fit.youngs_modulus;
    r.poisson_ratio = fit.poisson_ratio;
    r.fit_points = fit.points;
  } else {
    r.tensile_strength = r.peak_stress;  // Brazilian or direct
  }
  {
    const std::vector<double>& broke = sim.bonds().break_time;
    std::size_t near = 0;
    for (std::size_t k = 0; k < broke.size(); ++k) {
      if (broke[k] < 0.0 || broke[k] > peak.time) continue;
      ++r.peak_cracks;
      if (bond_height[k] > 0.35 * r.initial_length) ++near;
    }
    r.peak_cracks_near_platens = r.peak_cracks ? static_cast<double>(near) / static_cast<double>(r.peak_cracks) : 0.0;
  }
  r.bonds_broken = sim.bonds_broken();
  r.bonds_broken_tensile = sim.bonds().broken_count(BondStatus::broken_tensile);
  r.bonds_broken_shear = sim.bonds().broken_count(BondStatus::broken_shear);
  r.flat_joint = flat_joint_damage(sim.bonds().flat_joint);
  r.steps = sim.step_count();
  r.simulated_time = sim.time();
  r.timers = sim.timers();
  return r;
}

void write_stress_strain_csv(const std::string& path, const LabResult& r) {
  std::ostringstream s;
  s << "time,strain,stress,lateral_strain,force_bottom,force_top,cracks_tensile,cracks_shear\n";
  for (const auto& x : r.curve)
    s << format_double(x.time) << ',' << format_double(x.strain) << ',' << format_double(x.stress) << ','
      << format_double(x.lateral_strain) << ',' << format_double(x.force_bottom) << ',' << format_double(x.force_top)
      << ',' << x.cracks_tensile << ',' << x.cracks_shear << '\n';
  write_csv_with_units(path, s.str());
}

LabResult run_lab_case(const CaseConfig& c, const std::string& out_dir, std::ostream& log,
                       const std::vector<FrameSink*>& sinks,
                       const std::function<void(double, const Simulation&)>& progress, const RunControl& control) {
  const auto start = std::chrono::steady_clock::now();
  check_run_cost(c);
  fs::create_directories(out_dir);
  write_file_atomically((fs::path(out_dir) / "case.resolved.toml").string(), provenance_comment() + resolved_toml(c));
  // a continued test does not pack: how its specimen was made is in the checkpoint
  bool from_cache = false;
  Specimen sp;
  if (control.restart) sp.report = specimen_report_of(control.restart->archive, &from_cache);
  else sp = lab_specimen(c, &from_cache, &log);
  const SpecimenReport& sr = sp.report;
  log_specimen(log, sr, from_cache, c.specimen.cache);
  LabRunHooks hooks;
  hooks.log = &log;
  hooks.sinks = sinks;
  hooks.progress = progress;
  hooks.frame_interval = c.output.frame_interval;
  hooks.checkpoint_dir = out_dir;
  hooks.control = control;
  hooks.save_setup = [&](StateArchive& a) { save_specimen_report(a, sr, from_cache); };
  const LabResult r = run_lab_test(c, std::move(sp.particles), hooks);

  write_stress_strain_csv((fs::path(out_dir) / "stress_strain.csv").string(), r);
  {
    const std::vector<std::string> columns = {"time", "strain", "stress", "lateral_strain", "force_bottom", "force_top",
                                              "cracks_tensile", "cracks_shear"};
    SeriesWriter series((fs::path(out_dir) / "series.h5").string(), columns);
    for (const auto& [key, value] : provenance_attributes()) series.set_root_attribute(key, value);
    series.set_root_attribute("config_hash", config_hash(c));
    series.set_attribute("time", "units", "s");
    series.set_attribute("strain", "units", "1");
    series.set_attribute("strain", "description",
                         r.kind == TestKind::uniaxial    ? "axial strain: platen closure / initial platen separation"
                         : r.kind == TestKind::tension ? "axial extension: grip separation change / initial specimen length"
                                                         : "diametral strain: platen closure / initial platen separation");
    series.set_attribute("stress", "units", "Pa");
    series.set_attribute("stress", "description",
                         r.kind == TestKind::uniaxial    ? "axial stress: mean platen force / (pi D^2 / 4)"
                         : r.kind == TestKind::tension ? "axial tensile stress: mean grip force / (pi D^2 / 4)"
                                                         : "Brazilian indirect tensile stress 2 F / (pi D t), F the mean platen force");
    series.set_attribute("lateral_strain", "units", "1");
    series.set_attribute("lateral_strain", "description",
                         "change of the mean radial position of the particles of the middle third, expansion positive");
    series.set_attribute("force_bottom", "units", "N");
    series.set_attribute("force_top", "units", "N");
    series.set_attribute("cracks_tensile", "description", "bonds broken in tension so far");
    series.set_attribute("cracks_shear", "description", "bonds broken in shear so far");
    std::vector<double> row(columns.size());
    for (const auto& x : r.curve) {
      row = {x.time, x.strain, x.stress, x.lateral_strain, x.force_bottom, x.force_top,
             static_cast<double>(x.cracks_tensile), static_cast<double>(x.cracks_shear)};
      series.append(row.data());
    }
    series.flush();
  }

  const double wall_clock = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  JsonObject s;
  s.set("status", "completed").set("config_hash", config_hash(c)).set("provenance", provenance_json()).set("test", to_string(r.kind)).set("shape", c.specimen.shape);
  if (r.kind == TestKind::uniaxial)
    s.set("ucs", r.peak_stress)
        .set("youngs_modulus", r.youngs_modulus)
        .set("poisson_ratio", r.poisson_ratio)
        .set("modulus_fit_points", static_cast<std::uint64_t>(r.fit_points));
  else
    s.set("tensile_strength", r.tensile_strength);
  s.set("peak_stress", r.peak_stress)
      .set("peak_strain", r.peak_strain)
      .set("peak_force", r.peak_force)
      .set("stop_reason", r.stop_reason)
      .set("diameter", r.diameter);
  if (r.kind == TestKind::brazilian)
    s.set("thickness", r.thickness).set("platen", c.test.platen);
  else
    s.set("height", c.specimen.height);
  if (r.kind == TestKind::tension)
    s.set("grip_fraction", c.test.grip_fraction).set("grip_particles", static_cast<std::uint64_t>(r.grip_particles));
  if (c.test.platen == "curved") s.set("jaw_radius", c.test.jaw_radius_ratio * 0.5 * r.diameter);
  s.set("initial_platen_separation", r.initial_length)
      .set("strain_rate", c.test.strain_rate)
      .set("platen_speed", r.platen_speed)
      .set("local_damping", r.local_damping)
      .set("particles", static_cast<std::uint64_t>(r.particles))
      .set("bonds_initial", static_cast<std::uint64_t>(r.bonds_initial))
      .set("bonds_broken", static_cast<std::uint64_t>(r.bonds_broken))
      .set("bonds_broken_tensile", static_cast<std::uint64_t>(r.bonds_broken_tensile))
      .set("bonds_broken_shear", static_cast<std::uint64_t>(r.bonds_broken_shear))
      .set("damage_ratio", r.bonds_initial ? static_cast<double>(r.bonds_broken) / static_cast<double>(r.bonds_initial) : 0.0)
      .set("mean_coordination", r.coordination)
      .set("bond_effective_tensile_strength", c.material.bond.effective_tensile_strength())
      .set("peak_cracks", static_cast<std::uint64_t>(r.peak_cracks))
      .set("peak_cracks_near_platens", r.peak_cracks_near_platens)
      .set("samples", static_cast<std::uint64_t>(r.curve.size()));
  set_run_cost(s, {r.steps, r.time_step, r.critical_time_step, r.simulated_time, threads, wall_clock, r.loop_seconds,
                   r.particles, r.timers});
  if (r.flat_joint.initial > 0) s.set("flat_joint_elements", flat_joint_json(r.flat_joint));
  s.set("specimen", specimen_json(sr, from_cache));
  s.set("units", summary_units());  // last: readers that take a key's first occurrence see the value
  write_file_atomically((fs::path(out_dir) / "summary.json").string(), s.str() + "\n");
  log.precision(4);
  if (r.kind == TestKind::uniaxial)
    log << "agglo: UCS " << r.peak_stress / 1e6 << " MPa at strain " << r.peak_strain << ", E " << r.youngs_modulus / 1e9
        << " GPa, nu " << r.poisson_ratio;
  else
    log << "agglo: " << (r.kind == TestKind::tension ? "direct tensile strength " : "tensile strength ")
        << r.tensile_strength / 1e6 << " MPa (peak force " << r.peak_force << " N)";
  log << "; " << r.bonds_broken_tensile << " tensile and " << r.bonds_broken_shear << " shear cracks; " << r.steps
      << " steps in " << r.loop_seconds << " s (" << r.stop_reason << "); wrote " << out_dir << "\n";
  if (r.flat_joint.initial > 0)
    log << "agglo: flat-joint elements: " << r.flat_joint.broken_tensile << " tensile and " << r.flat_joint.broken_shear
        << " shear breaks of " << r.flat_joint.initial << " bonded (element damage " << r.flat_joint.ratio() << ")\n";
  if (r.kind == TestKind::brazilian && r.peak_cracks > 0 && r.peak_cracks_near_platens > 0.5)
    log << "agglo: warning: " << static_cast<int>(std::lround(100.0 * r.peak_cracks_near_platens)) << " % of the "
        << r.peak_cracks << " bonds broken up to the peak lay next to a platen: the disc crushed under its loading "
        << "points rather than split from the centre (ISRM), so the peak is not a tensile strength\n";
  return r;
}

}  // namespace agglo
