#include "agglo/impact_case.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <ostream>
#include <sstream>
#include <utility>

#include <Eigen/Geometry>

#include "agglo/agglomerate_file.hpp"
#include "agglo/json.hpp"
#include "agglo/particles_csv.hpp"
#include "agglo/provenance.hpp"
#include "agglo/series_h5.hpp"
#include "agglo/series_reader.hpp"

namespace agglo {

namespace {
SpecimenOptions specimen_options(const CaseConfig& c) {
  SpecimenOptions o;
  o.radius_min = c.specimen.radius_min;
  o.radius_max = c.specimen.radius_max;
  o.porosity = c.specimen.porosity;
  o.density = c.material.density;
  o.modulus = contact_stiffness_modulus(c.material);
  o.installation_gap = c.material.bond.installation_gap;
  o.installation_gap_ratio = c.material.bond.installation_gap_ratio;
  o.genesis = c.specimen.genesis == "isotropic_stress" ? Genesis::isotropic_stress : Genesis::relaxed;
  o.isotropic_stress = c.specimen.isotropic_stress;
  o.min_solid_fraction = c.specimen.min_solid_fraction;
  o.min_coordination = c.specimen.min_coordination;
  o.min_neighbours = static_cast<int>(c.specimen.min_neighbours);
  o.locked_in_overlap = c.specimen.locked_in_overlap;
  o.seed = static_cast<std::uint64_t>(c.specimen.seed);
  return o;
}

// Everything the packed agglomerate depends on, exactly, for the cache check.
std::string describe(const Shape& shape, const SpecimenOptions& o) {
  std::ostringstream s;
  s << "agglo agglomerate v1; shape " << shape.name;
  if (shape.cylinder)
    s << "; diameter " << format_double(shape.diameter) << "; length " << format_double(shape.length) << "; axis "
      << shape.axis;
  else
    s << "; equivalent_diameter " << format_double(shape.equivalent_diameter);
  s
    << "; radius_min " << format_double(o.radius_min) << "; radius_max " << format_double(o.radius_max)
    << "; porosity " << format_double(o.porosity) << "; density " << format_double(o.density) << "; modulus "
    << format_double(o.modulus) << "; installation_gap " << format_double(o.installation_gap)
    << "; min_neighbours " << o.min_neighbours << "; seed " << o.seed;
  // only when set, so the caches of earlier specimens stay valid
  if (o.locked_in_overlap > 0.0) s << "; locked_in_overlap " << format_double(o.locked_in_overlap);
  if (o.installation_gap_ratio > 0.0) s << "; installation_gap_ratio " << format_double(o.installation_gap_ratio);
  if (o.genesis != Genesis::relaxed)
    s << "; genesis " << to_string(o.genesis) << "; isotropic_stress " << format_double(o.isotropic_stress);
  return s.str();
}
}  // namespace

Shape case_shape(const CaseConfig& c) {
  const auto& sp = c.specimen;
  // the cylinder stands along z (the uniaxial platens' axis); the disc lies with its axis along
  // y, so platens along z press it across a diameter (the Brazilian test)
  if (sp.shape == "cylinder") return make_cylinder("cylinder", sp.diameter, sp.height, 2);
  if (sp.shape == "disc") return make_cylinder("disc", sp.diameter, sp.thickness, 1);
  return make_shape(sp.shape, sp.equivalent_diameter);
}

Specimen case_specimen(const CaseConfig& c, bool* from_cache, std::ostream* log) {
  if (from_cache) *from_cache = false;
  Specimen sp;
  if (c.specimen.shape == "particles") {
    sp.particles = load_agglomerate(c.specimen.file, c.material.density);
    check_overlaps(sp.particles, c.specimen.overlap_tolerance, "particle file " + c.specimen.file);
    sp.report.shape = "particles";
    sp.report.particles = sp.particles.size();
    return sp;
  }
  const Shape shape = case_shape(c);
  SpecimenOptions o = specimen_options(c);
  const std::string description = describe(shape, o);
  if (log)
    o.progress = [log](const std::string& what) {
      *log << "agglo: packing: " << what << "\n";
      log->flush();
    };
  const std::string& cache = c.specimen.cache;
  if (!cache.empty() && std::filesystem::exists(cache) && agglomerate_description(cache) == description) {
    sp.shape = shape;
    sp.particles = load_agglomerate(cache, c.material.density);
    sp.report.shape = shape.name;
    sp.report.genesis = to_string(o.genesis);
    measure_specimen(sp.report, sp.particles, shape, o);
    check_dense(sp.report, o);
    if (from_cache) *from_cache = true;
    return sp;
  }
  sp = build_specimen(shape, o);
  if (!cache.empty()) {
    if (!std::filesystem::path(cache).parent_path().empty())
      std::filesystem::create_directories(std::filesystem::path(cache).parent_path());
    save_agglomerate(cache, sp.particles, description);
  }
  return sp;
}

CostEstimate check_run_cost(const CaseConfig& c) {
  CostEstimate e;
  const bool lab = c.test.kind != TestKind::impact;
  const double duration = lab ? c.test.max_strain / c.test.strain_rate : c.impact.duration;
  e.duration = duration;
  const std::string duration_key = lab ? "test.max_strain / test.strain_rate" : "impact.duration";
  auto refuse = [](const std::string& what, double estimate, const char* limit_key, double limit) {
    std::ostringstream s;
    s.precision(4);
    s << what << " gives about " << estimate << ", beyond " << limit_key << " = " << limit
      << " (set " << limit_key << " higher to run it anyway)";
    throw InputError(s.str());
  };
  if (c.specimen.shape != "particles") {
    const Shape shape = case_shape(c);
    const double r = 0.5 * (c.specimen.radius_min + c.specimen.radius_max);
    const double particles = shape.volume * (1.0 - c.specimen.porosity) / (4.0 / 3.0 * pi * r * r * r);
    e.particles = particles;
    if (!(particles <= c.limits.particles))
      refuse("specimen.radius_min = " + format_double(c.specimen.radius_min) + " m and radius_max = " +
                 format_double(c.specimen.radius_max) + " m in a " + shape.name + " of " +
                 format_double(shape.volume) + " m^3: the particle count",
             particles, "limits.particles", c.limits.particles);
  }
  const double frames = duration / c.output.frame_interval + 1.0;
  e.frames = frames;
  if (!(frames <= c.limits.frames))
    refuse("output.frame_interval = " + format_double(c.output.frame_interval) + " s over " + duration_key + " = " +
               format_double(duration) + " s: the frame count",
           frames, "limits.frames", c.limits.frames);
  if (c.output.render && c.output.image_interval > 0.0) {
    const double images = duration / c.output.image_interval + 1.0;
    if (!(images <= c.limits.frames))
      refuse("output.image_interval = " + format_double(c.output.image_interval) + " s over " + duration_key +
                 " = " + format_double(duration) + " s: the image count",
             images, "limits.frames", c.limits.frames);
  }
  if (c.time.step > 0.0) {
    e.time_step = c.time.step;
    e.steps = static_cast<double>(checked_step_count(duration, c.time.step, duration_key, c.limits));
  } else if (c.specimen.shape != "particles") {
    // the auto step before packing: the smallest sphere's sqrt(m / k), k ~ E r (about 3 times the
    // critical step the packed specimen gets, so only an absurd case is refused here)
    const double modulus = contact_stiffness_modulus(c.material);
    const double step = c.time.safety * c.specimen.radius_min * std::sqrt(c.material.density / modulus);
    const double steps = duration / step;
    e.time_step = step;
    e.steps = steps;
    e.auto_step = true;
    if (!(steps <= c.limits.steps))
      refuse("specimen.radius_min = " + format_double(c.specimen.radius_min) + " m gives a time step near " +
                 format_double(step) + " s: " + duration_key + " = " + format_double(duration) + " s, the step count",
             steps, "limits.steps", c.limits.steps);
  }
  return e;
}

namespace {
void require_finite_step(double dt) {
  if (std::isfinite(dt) && dt > 0.0) return;
  std::ostringstream s;
  s.precision(6);
  s << "time step " << dt << " s is not a positive finite step (a stiffness or density parameter out of scale?)";
  throw InputError(s.str());
}
}  // namespace

std::uint64_t checked_step_count(double duration, double dt, const std::string& duration_key,
                                 const LimitsConfig& limits) {
  require_finite_step(dt);
  std::ostringstream s;
  s.precision(6);
  const double steps = std::ceil(duration / dt - 1e-9);
  if (!(steps >= 1.0)) {
    s << duration_key << " = " << duration << " s is shorter than one time step (" << dt << " s)";
    throw InputError(s.str());
  }
  if (!(steps <= limits.steps)) {
    s << duration_key << " = " << duration << " s at a time step of " << dt << " s is " << steps
      << " steps, beyond limits.steps = " << limits.steps << " (set limits.steps higher to run it anyway)";
    throw InputError(s.str());
  }
  return static_cast<std::uint64_t>(steps);
}

void log_specimen(std::ostream& log, const SpecimenReport& sr, bool from_cache, const std::string& cache) {
  if (from_cache)
    log << "agglo: " << sr.shape << " reloaded from " << cache << "\n";
  else
    log << "agglo: packed " << sr.packed << " particles (porosity " << sr.packing_porosity << "), carved a "
        << sr.shape << " of " << sr.carved << ", removed " << sr.floaters_removed << " floaters; mean overlap "
        << sr.mean_overlap << (sr.locked_in_radius_factor < 1.0 ? " after shrinking the radii by a factor " : "")
        << (sr.locked_in_radius_factor < 1.0 ? format_double(sr.locked_in_radius_factor) : std::string()) << "\n";
}

SettleReport settle_agglomerate(Particles& particles, Bonds& bonds, const Material& material,
                                const SimulationOptions& options, double ratio, std::uint64_t max_steps) {
  SettleReport r;
  r.requested = true;
  Material m = material;
  m.damping.local = 0.7;  // PFC's default for quasi-static cycling (P&C 2004, sec. 2.1)
  for (std::size_t i = 0; i < particles.size(); ++i) {
    particles.velocity[i].setZero();
    particles.angular_velocity[i].setZero();
  }
  SimulationOptions so = options;
  so.track_energy = false;
  const std::size_t broken_before = bonds.broken_count();
  Simulation sim(std::move(particles), std::move(bonds), {}, m, so);
  // the impact's own check of its step, before the step is used here (a step that underflowed
  // is an input error, not a settling that blows up)
  require_finite_step(sim.time_step());
  auto force_ratio = [&] {
    const Particles& p = sim.particles();
    const Bonds& b = sim.bonds();
    double unbalanced = 0.0, load = 0.0;
    std::size_t intact = 0;
    for (std::size_t i = 0; i < p.size(); ++i) unbalanced += p.force[i].norm();
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.status[k] == BondStatus::intact) {
        load += std::abs(b.normal_force[k]) + b.shear_force[k].norm();
        ++intact;
      }
    unbalanced /= static_cast<double>(std::max<std::size_t>(1, p.size()));
    load /= static_cast<double>(std::max<std::size_t>(1, intact));
    return load > 0.0 ? unbalanced / load : (unbalanced > 0.0 ? std::numeric_limits<double>::infinity() : 0.0);
  };
  const std::uint64_t chunk = 50;
  while (r.steps < max_steps) {
    const std::uint64_t n = std::min(chunk, max_steps - r.steps);
    sim.run(n);
    r.steps += n;
    r.force_ratio = force_ratio();
    if (r.force_ratio < ratio) {
      r.settled = true;
      break;
    }
  }
  r.kinetic_energy = sim.kinetic_energy();
  particles = sim.particles();
  bonds = sim.bonds();
  r.bonds_broken = bonds.broken_count() - broken_before;
  for (std::size_t i = 0; i < particles.size(); ++i) {
    particles.velocity[i].setZero();
    particles.angular_velocity[i].setZero();
  }
  return r;
}

void set_run_cost(JsonObject& summary, const RunCost& cost) {
  JsonObject timers;
  for (std::size_t k = 0; k < phase_names.size(); ++k)
    timers.set(std::string(phase_names[k]), cost.timers.seconds(static_cast<Phase>(k)));
  summary.set("steps", cost.steps)
      .set("time_step", cost.time_step)
      .set("critical_time_step", cost.critical_time_step)
      .set("simulated_time", cost.simulated_time)
      .set("threads", cost.threads)
      .set("wall_clock_seconds", cost.wall_clock_seconds)
      .set("loop_seconds", cost.loop_seconds)
      .set("particle_steps_per_second", cost.loop_seconds > 0 ? static_cast<double>(cost.particles) *
                                                                    static_cast<double>(cost.steps) / cost.loop_seconds
                                                              : 0.0)
      .set("phase_seconds", timers)
      .set("peak_rss_bytes", peak_rss_bytes());
}

JsonObject specimen_json(const SpecimenReport& sr, bool from_cache) {
  JsonObject o;
  o.set("genesis", sr.genesis)
      .set("packed_particles", static_cast<std::uint64_t>(sr.packed))
      .set("packing_porosity", sr.packing_porosity)
      .set("isotropic_stress", sr.isotropic_stress)
      .set("floaters_grown", static_cast<std::uint64_t>(sr.floaters_grown))
      .set("carved_particles", static_cast<std::uint64_t>(sr.carved))
      .set("floaters_removed", static_cast<std::uint64_t>(sr.floaters_removed))
      .set("particles_lost", static_cast<std::uint64_t>(sr.particles_lost))
      .set("mean_overlap", sr.mean_overlap)
      .set("locked_in_radius_factor", sr.locked_in_radius_factor)
      .set("porosity", sr.porosity)
      .set("solid_fraction", sr.solid_fraction)
      .set("contact_coordination", sr.contact_coordination)
      .set("bonded_coordination", sr.bonded_coordination)
      .set("from_cache", from_cache);
  return o;
}

JsonObject flat_joint_json(const FlatJointDamage& d) {
  JsonObject o;
  o.set("initial", static_cast<std::uint64_t>(d.initial))
      .set("broken_tensile", static_cast<std::uint64_t>(d.broken_tensile))
      .set("broken_shear", static_cast<std::uint64_t>(d.broken_shear))
      .set("damage_ratio", d.ratio());
  return o;
}

namespace {
// Places the specimen's lowest particle surface at z = gap above the wall, gives it the impact
// velocity (added to the particles' own) and puts the wall there.
void launch(ImpactSetup& s, const CaseConfig& c) {
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    lowest = std::min(lowest, s.particles.position[i].z() - s.particles.radius[i]);
  const Vec3 shift(0.0, 0.0, c.impact.gap - lowest);
  const double angle = c.impact.angle * pi / 180.0;
  const Vec3 impact_velocity = c.impact.velocity * Vec3(std::sin(angle), 0.0, -std::cos(angle));
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    s.particles.position[i] += shift;
    s.particles.velocity[i] += impact_velocity;  // the file's own velocities are kept
  }
  if (c.impact.wall) s.walls.push_back(Wall{Vec3::Zero(), Vec3::UnitZ(), Vec3::Zero()});
  s.options.impact_speed = c.impact.velocity;
  s.options.track_energy = true;  // the energy budget of series.h5
}
}  // namespace

ImpactSetup prepare_impact(const CaseConfig& c, std::ostream* log) {
  ImpactSetup s;
  Specimen sp = case_specimen(c, &s.from_cache, log);
  s.packed = c.specimen.shape != "particles";
  s.specimen = sp.report;
  s.sphericity = s.packed ? sp.shape.sphericity : 1.0;
  if (s.packed) {
    const auto& im = c.impact;
    Eigen::Matrix3d rotation = im.random_orientation ? random_rotation(static_cast<std::uint64_t>(c.specimen.seed))
                                                     : impact_orientation(sp.shape, im.mode);
    // stableNormalized: an axis of 1e-200 or 1e308 underflows or overflows the plain norm, and a
    // non-unit axis makes a rotation that squashes the specimen
    const Vec3 axis = Vec3(im.rotation_axis[0], im.rotation_axis[1], im.rotation_axis[2]).stableNormalized();
    if (!axis.allFinite() || axis.isZero(0.0))
      throw InputError(c.source + ": [impact] rotation_axis must be a finite, non-zero vector");
    rotation = Eigen::AngleAxisd(im.rotation_angle * pi / 180.0, axis).toRotationMatrix() * rotation;
    rotate_particles(sp.particles, rotation);
    check_particles_in_bounds(sp.particles, c.source + ": the oriented specimen");
  } else if (c.impact.mode != "face" || c.impact.random_orientation || c.impact.rotation_angle != 0.0) {
    throw InputError(c.source + ": [impact] mode, rotation and random_orientation apply to packed shapes; a "
                     "particle file is taken as it is");
  }
  s.particles = std::move(sp.particles);
  s.bonds = install_bonds(s.particles, c.material.bond, static_cast<std::uint64_t>(c.specimen.seed));
  s.options.time_step = c.time.step;
  s.options.safety = c.time.safety;
  s.options.runaway_speed = c.time.runaway_speed;
  // settled at rest before the launch, so no relaxation transient of the packing's locked-in
  // overlaps rings through the bonds during the impact (the summary records the settled state)
  if (c.impact.settle)
    s.settle = settle_agglomerate(s.particles, s.bonds, c.material, s.options, c.impact.settle_ratio,
                                  static_cast<std::uint64_t>(c.impact.settle_steps));

  launch(s, c);
  return s;
}

ImpactSetup prepare_relaunch(const CaseConfig& c, const Particles& particles, const Bonds& bonds,
                             const std::vector<Index>& members, std::uint64_t orientation_seed) {
  ImpactSetup s;
  std::vector<Index> new_index(particles.size(), Bonds::no_pair);
  Particles& p = s.particles;
  double mass = 0.0;
  Vec3 centre = Vec3::Zero();
  for (std::size_t k = 0; k < members.size(); ++k) {
    const Index i = members[k];
    if (i >= particles.size() || (k > 0 && i <= members[k - 1]))
      throw std::invalid_argument("prepare_relaunch: members must be ascending indices of the particles");
    new_index[i] = static_cast<Index>(k);
    p.position.push_back(particles.position[i]);
    p.radius.push_back(particles.radius[i]);
    p.mass.push_back(particles.mass[i]);
    p.inertia.push_back(particles.inertia[i]);
    mass += particles.mass[i];
    centre += particles.mass[i] * particles.position[i];
  }
  // at rest, about its centre of mass
  centre /= mass > 0.0 ? mass : 1.0;
  for (auto& x : p.position) x -= centre;
  p.velocity.assign(p.size(), Vec3::Zero());
  p.angular_velocity.assign(p.size(), Vec3::Zero());
  p.force.assign(p.size(), Vec3::Zero());
  p.torque.assign(p.size(), Vec3::Zero());
  s.bonds = bonds_among(bonds, new_index, p.size());
  s.relaunch = true;
  s.options.time_step = c.time.step;
  s.options.safety = c.time.safety;
  s.options.runaway_speed = c.time.runaway_speed;
  if (c.impact.relaunch_orientation == "random") {
    const Eigen::Matrix3d rotation = random_rotation(orientation_seed);
    rotate_particles(p, rotation);
    rotate_bonds(s.bonds, rotation);
  }
  s.settle = settle_agglomerate(p, s.bonds, c.material, s.options, c.impact.settle_ratio,
                                static_cast<std::uint64_t>(c.impact.settle_steps));
  for (auto st : s.bonds.status) s.bonds_intact_at_launch += st == BondStatus::intact;
  launch(s, c);
  return s;
}

RunSummary run_impact_case(const CaseConfig& c, const std::string& out_dir, std::ostream& log,
                           const std::vector<FrameSink*>& sinks,
                           const std::function<void(double, const Simulation&)>& progress,
                           const std::vector<SeriesColumn>& extra_series, const RunControl& control) {
  namespace fs = std::filesystem;
  fs::create_directories(out_dir);
  check_run_cost(c);
  write_file_atomically((fs::path(out_dir) / "case.resolved.toml").string(), provenance_comment() + resolved_toml(c));
  // a continued run does not pack: its specimen is in the checkpoint
  return run_prepared_impact(c, control.restart ? ImpactSetup{} : prepare_impact(c, &log), out_dir, log, sinks,
                             progress, extra_series, control);
}

namespace {

// How the specimen was made and settled, for the summary of a continued run: one field list
// saves and restores them (state_archive.hpp).
template <class Io, class R> void specimen_fields(const Io& io, R& r) {
  io("setup/specimen/packed", r.packed);
  io("setup/specimen/carved", r.carved);
  io("setup/specimen/floaters_removed", r.floaters_removed);
  io("setup/specimen/particles", r.particles);
  io("setup/specimen/floaters_grown", r.floaters_grown);
  io("setup/specimen/particles_lost", r.particles_lost);
  io("setup/specimen/packing_porosity", r.packing_porosity);
  io("setup/specimen/packing_mean_overlap", r.packing_mean_overlap);
  io("setup/specimen/porosity", r.porosity);
  io("setup/specimen/locked_in_radius_factor", r.locked_in_radius_factor);
  io("setup/specimen/mean_overlap", r.mean_overlap);
  io("setup/specimen/isotropic_stress", r.isotropic_stress);
  io("setup/specimen/solid_fraction", r.solid_fraction);
  io("setup/specimen/contact_coordination", r.contact_coordination);
  io("setup/specimen/bonded_coordination", r.bonded_coordination);
}

// the rest of the setup (the specimen's report and from_cache: save_specimen_report)
template <class Io, class S> void setup_fields(const Io& io, S& s) {
  io("setup/packed", s.packed);
  io("setup/relaunch", s.relaunch);
  io("setup/bonds_intact_at_launch", s.bonds_intact_at_launch);
  io("setup/sphericity", s.sphericity);
  auto& st = s.settle;
  io("setup/settle/requested", st.requested);
  io("setup/settle/settled", st.settled);
  io("setup/settle/steps", st.steps);
  io("setup/settle/bonds_broken", st.bonds_broken);
  io("setup/settle/force_ratio", st.force_ratio);
  io("setup/settle/kinetic_energy", st.kinetic_energy);
}

}  // namespace

void save_specimen_report(StateArchive& a, const SpecimenReport& report, bool from_cache) {
  specimen_fields(StateWriter{a}, report);
  a.put_scalar("setup/from_cache", static_cast<std::uint8_t>(from_cache));
  a.put_string("setup/specimen/shape", report.shape);
  a.put_string("setup/specimen/genesis", report.genesis);
}

SpecimenReport specimen_report_of(const StateArchive& a, bool* from_cache) {
  SpecimenReport r;
  specimen_fields(StateReader{a}, r);
  if (from_cache) *from_cache = a.scalar<std::uint8_t>("setup/from_cache") != 0;
  r.shape = a.string("setup/specimen/shape");
  r.genesis = a.string("setup/specimen/genesis");
  return r;
}

namespace {

void save_setup(StateArchive& a, const ImpactSetup& s) {
  setup_fields(StateWriter{a}, s);
  save_specimen_report(a, s.specimen, s.from_cache);
}

ImpactSetup setup_of(const StateArchive& a) {
  ImpactSetup s;
  setup_fields(StateReader{a}, s);
  s.specimen = specimen_report_of(a, &s.from_cache);
  return s;
}

}  // namespace

namespace {

std::string checkpoint_name(std::uint64_t step) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "checkpoint_%012llu.h5", static_cast<unsigned long long>(step));
  return buf;
}

// The checkpoints of a folder, oldest first (names sort by step).
std::vector<std::filesystem::path> checkpoints_in(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<fs::path> out;
  std::error_code ec;
  const fs::path folder = fs::path(dir) / "checkpoints";
  if (!fs::is_directory(folder, ec)) return out;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("checkpoint_", 0) == 0 && e.path().extension() == ".h5" && e.is_regular_file()) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

std::string latest_checkpoint(const std::string& dir) {
  const auto all = checkpoints_in(dir);
  return all.empty() ? std::string() : all.back().string();
}

std::string write_run_checkpoint(const std::string& dir, const StateArchive& archive, const CaseConfig& c,
                                 std::uint64_t step, double time, bool final_state) {
  namespace fs = std::filesystem;
  std::vector<std::pair<std::string, std::string>> attributes = provenance_attributes();
  attributes.emplace_back("config_hash", config_hash(c));
  attributes.emplace_back("restart_hash", restart_hash(c));
  attributes.emplace_back("step", std::to_string(step));
  attributes.emplace_back("time", format_double(time));
  attributes.emplace_back("final", final_state ? "true" : "false");
  const fs::path folder = fs::path(dir) / "checkpoints";
  fs::create_directories(folder);
  const std::string path = (folder / checkpoint_name(step)).string();
  write_checkpoint(path, archive, attributes);
  // the newest output.checkpoint_keep stay; a temporary a killed run left is removed
  std::error_code tmp_ec;
  for (const auto& e : fs::directory_iterator(folder, tmp_ec))
    if (e.path().extension() == ".tmp") fs::remove(e.path(), tmp_ec);
  auto all = checkpoints_in(dir);
  const auto keep = static_cast<std::size_t>(c.output.checkpoint_keep);
  for (std::size_t k = 0; k + keep < all.size(); ++k) {
    std::error_code ec;
    fs::remove(all[k], ec);
  }
  return path;
}

bool written_by_this_build(const std::map<std::string, std::string>& attributes) {
  auto attribute = [&](const char* key) {
    const auto it = attributes.find(key);
    return it == attributes.end() ? std::string() : it->second;
  };
  const Provenance& here = provenance();
  return attribute("agglo_version") == here.version && attribute("agglo_commit") == here.commit &&
         attribute("build_type") == here.build_type;
}

void check_checkpoint(const Checkpoint& checkpoint, const std::string& path, const CaseConfig& c) {
  auto attribute = [&](const std::string& key) {
    const auto it = checkpoint.attributes.find(key);
    return it == checkpoint.attributes.end() ? std::string("(none)") : it->second;
  };
  if (!written_by_this_build(checkpoint.attributes))
    throw InputError("checkpoint " + path + " was written by agglo " + attribute("agglo_version") + " (commit " +
                     attribute("agglo_commit") + ", " + attribute("build_type") + "), not by this build (" + version_line() +
                     "): a continued run is bit-identical only on the build that started it; rerun the case from the "
                     "start, or continue it with that build");
  if (attribute("restart_hash") != restart_hash(c))
    throw InputError("checkpoint " + path + " belongs to another config (restart hash " + attribute("restart_hash") +
                     ", this config's " + restart_hash(c) + "): only impact.duration and [limits] may change when a "
                     "run is continued");
  const bool impact = c.test.kind == TestKind::impact;
  if (checkpoint.archive.has("lab/curve/time") == impact)
    throw InputError("checkpoint " + path + " is of " + (impact ? "a laboratory test" : "an impact run") +
                     ", this config's [test] kind is " + to_string(c.test.kind));
  const double dt = checkpoint.archive.scalar<double>("simulation/time_step");
  const std::uint64_t step = checkpoint.archive.scalar<std::uint64_t>("simulation/step");
  const std::uint64_t steps =
      impact ? checked_step_count(c.impact.duration, dt, "impact.duration", c.limits)
             : checked_step_count(c.test.max_strain / c.test.strain_rate, dt, "test.max_strain / test.strain_rate", c.limits);
  if (step > steps)
    throw InputError("checkpoint " + path + " is at step " + std::to_string(step) + ", beyond the " +
                     std::to_string(steps) + " steps of " +
                     (impact ? "impact.duration = " + format_double(c.impact.duration) + " s"
                             : "test.max_strain = " + format_double(c.test.max_strain)) +
                     ": continue to a longer duration, not a shorter one");
}

RunSummary run_prepared_impact(const CaseConfig& c, ImpactSetup setup, const std::string& out_dir, std::ostream& log,
                               const std::vector<FrameSink*>& sinks,
                               const std::function<void(double, const Simulation&)>& progress,
                               const std::vector<SeriesColumn>& extra_series, const RunControl& control) {
  namespace fs = std::filesystem;
  const StateArchive* restart = control.restart ? &control.restart->archive : nullptr;
  if (restart) setup = setup_of(*restart);
  fs::create_directories(out_dir);
  setup.options.time_step = c.time.step;  // the Simulation estimates the critical step and resolves it
  log.precision(4);
  if (setup.packed) {
    const SpecimenReport& sr = setup.specimen;
    log_specimen(log, sr, setup.from_cache, c.specimen.cache);
    if (!restart)
      log << "agglo: specimen porosity " << sr.porosity << ", mean bonded coordination "
          << mean_coordination(setup.bonds, setup.particles.size()) << "\n";
  }
  if (!restart) log << "agglo: " << setup.particles.size() << " particles, " << setup.bonds.size() << " bonds\n";
  const SettleReport& settle = setup.settle;
  std::vector<std::string> settle_warnings;
  if (settle.requested) {
    log << "agglo: settled in " << settle.steps << " steps (unbalanced force ratio " << settle.force_ratio
        << ", kinetic energy " << settle.kinetic_energy << " J, " << settle.bonds_broken << " bonds broken)\n";
    if (!settle.settled) {
      std::ostringstream m;
      m << "the agglomerate did not settle within impact.settle_steps = " << c.impact.settle_steps
        << " (unbalanced force ratio " << settle.force_ratio << " > impact.settle_ratio = " << c.impact.settle_ratio
        << ")";
      settle_warnings.push_back(m.str());
    }
    if (settle.bonds_broken > 0 && !setup.relaunch)
      settle_warnings.push_back(std::to_string(settle.bonds_broken) +
                                " bonds broke while the agglomerate settled: the packing's locked-in overlaps load "
                                "them beyond their strength (lower specimen.locked_in_overlap)");
    for (const auto& w : settle_warnings) log << "agglo: warning: " << w << "\n";
  }

  // the run's own simulation, or the checkpoint's continued: built on its particles, bonds and
  // walls, every array of its state then restored
  std::unique_ptr<Simulation> simulation =
      restart ? restore_simulation(*restart, c.material, setup.options)
              : std::make_unique<Simulation>(std::move(setup.particles), std::move(setup.bonds), std::move(setup.walls),
                                             c.material, setup.options);
  Simulation& sim = *simulation;
  const double dt = sim.time_step();
  const TimeStepEstimate& est = sim.critical_step();
  log << "agglo: critical time step " << est.critical << " s (" << (est.rotational ? "rotational" : "translational")
      << ", particle " << est.particle << "); time step " << dt << " s";
  if (c.time.step <= 0.0) log << " (auto, safety " << c.time.safety << ")";
  log << "\n";
  if (!sim.time_step_warning().empty()) log << "agglo: warning: " << sim.time_step_warning() << "\n";
  {
    const BondParameters& bp = c.material.bond;
    const double effective = bp.effective_tensile_strength();
    log << "agglo: effective bond tensile strength " << effective / 1e6 << " MPa";
    if (effective < bp.tensile_strength)
      log << " (c-bar / tan phi-bar, below sigma-bar_c = " << bp.tensile_strength / 1e6 << " MPa; tension cut-off "
          << (bp.tension_cutoff ? "on" : "off: such failures are labelled shear") << ")";
    log << "\n";
  }
  const std::uint64_t steps = checked_step_count(c.impact.duration, dt, "impact.duration", c.limits);
  const auto series_every = c.output.series_interval > 0.0
                                ? std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(c.output.series_interval / dt)))
                                : 1;
  const auto frame_every =
      std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(c.output.frame_interval / dt)));

  std::vector<std::string> columns = {"time",
                                     "wall_force",
                                     "bonds_broken",
                                     "damage_ratio",
                                     "kinetic_energy",
                                     "elastic_energy_bonds",
                                     "elastic_energy_contacts",
                                     "damping_dissipated",
                                     "friction_dissipated",
                                     "bond_broken_energy",
                                     "wall_work",
                                     "input_energy",
                                     "energy_error",
                                     "wall_force_tangential"};
  const std::size_t first_extra = columns.size();
  for (const auto& e : extra_series) columns.push_back(e.name);
  // a continued run's series starts with the rows of the run it continues, up to its checkpoint
  std::vector<std::vector<double>> initial_rows;
  std::size_t frame = 0;
  if (restart) {
    const auto rows = static_cast<std::size_t>(restart->scalar<std::uint64_t>("run/series_rows"));
    frame = static_cast<std::size_t>(restart->scalar<std::uint64_t>("run/frames"));
    const std::string from = (fs::path(control.restart_dir) / "series.h5").string();
    for (const auto& name : columns) {
      std::vector<double> v = read_series(from, name);
      if (v.size() < rows)
        throw InputError(from + ": /series/" + name + " holds " + std::to_string(v.size()) + " rows, fewer than the " +
                         std::to_string(rows) + " its checkpoint counts");
      v.resize(rows);
      initial_rows.push_back(std::move(v));
    }
    log << "agglo: continuing from " << control.restart_dir << " at step " << sim.step_count() << " (t = " << sim.time()
        << " s, " << rows << " series rows, " << frame << " frames)\n";
  }
  SeriesWriter series((fs::path(out_dir) / "series.h5").string(), columns, 4096, initial_rows);
  for (const auto& e : extra_series) {
    series.set_attribute(e.name, "units", e.units);
    series.set_attribute(e.name, "description", e.description);
  }
  series.set_attribute("time", "units", "s");
  series.set_attribute("wall_force", "units", "N");
  series.set_attribute("wall_force", "description",
                       "normal force of the particles on the wall z = 0, compressive positive; with a sampling "
                       "interval, the largest over the interval");
  series.set_attribute("wall_force_tangential", "units", "N");
  series.set_attribute("wall_force_tangential", "description",
                       "magnitude of the in-plane force of the particles on the wall z = 0 at the sample's step; "
                       "Coulomb's limit holds it below friction x wall_force");
  series.set_attribute("kinetic_energy", "units", "J");
  series.set_attribute("kinetic_energy", "description", "translational plus rotational kinetic energy");
  series.set_attribute("bonds_broken", "units", "1");
  series.set_attribute("damage_ratio", "units", "1");
  // the energy budget: instantaneous at the sample time (with a sampling interval too)
  const std::pair<const char*, const char*> energy_columns[] = {
      {"elastic_energy_bonds", "strain energy of the intact parallel bonds (normal, shear, twist, bending)"},
      {"elastic_energy_contacts", "strain energy of the contact springs, particle-particle and particle-wall"},
      {"damping_dissipated", "cumulative work removed by the viscous contact dashpots and the local damping"},
      {"friction_dissipated",
       "cumulative energy lost in Coulomb slip at contacts, with the shear-spring energy lost when a contact "
       "separates"},
      {"bond_broken_energy", "cumulative strain energy the bonds held when they broke"},
      {"wall_work", "cumulative work of the moving walls (and external loads) on the particles"},
      {"input_energy", "total energy at t = 0 plus wall_work"},
      {"energy_error",
       "kinetic + elastic energies + damping, friction and bond_broken_energy - input_energy: the balance "
       "error, an O((omega dt)^2) oscillation of the integrator"},
  };
  for (const auto& [name, description] : energy_columns) {
    series.set_attribute(name, "units", "J");
    series.set_attribute(name, "description", description);
  }
  for (const auto& [key, value] : provenance_attributes()) series.set_root_attribute(key, value);
  series.set_root_attribute("config_hash", config_hash(c));
  series.set_group_attribute("particles", static_cast<std::int64_t>(sim.particles().size()));
  series.set_group_attribute("bonds_initial", static_cast<std::int64_t>(sim.bonds().initial_count));
  series.flush();  // the attributes on disk before the first step: a kill then leaves them readable
  const bool has_wall = !sim.walls().empty();
  double interval_peak = 0.0;  // wall force peak since the last sample
  std::vector<double> row(columns.size());
  RunSummary r;
  double max_energy_error = 0.0, max_input_energy = 0.0;
  auto sample = [&] {
    // the strain energies as the kernels summed them (O(N), not a pass over every bond and pair)
    const EnergyBudget budget = sim.energy_budget();
    const double kinetic = sim.kinetic_energy();
    row[0] = sim.time();
    row[1] = interval_peak;
    row[2] = static_cast<double>(sim.bonds_broken());
    row[3] = sim.damage_ratio();
    row[4] = kinetic;
    row[5] = budget.bond_strain;
    row[6] = budget.contact_strain;
    row[7] = budget.damping;
    row[8] = budget.friction;
    row[9] = budget.bond_broken;
    row[10] = budget.wall_work + budget.external_work;
    row[11] = budget.input();
    row[12] = budget.error(kinetic);
    if (has_wall) {
      const Vec3 f = sim.wall_force_vector(0);
      const Vec3 n = sim.walls()[0].normal;
      row[13] = (f - f.dot(n) * n).norm();
    } else {
      row[13] = 0.0;
    }
    for (std::size_t k = 1; k < first_extra; ++k)
      if (!std::isfinite(row[k])) {
        std::ostringstream m;
        m << "non-finite " << columns[k] << " at t = " << row[0] << " s (step " << sim.step_count()
          << "): the run blew up (a time step too large for the stiffest spring, or a law out of its range)";
        throw SimulationError(m.str());
      }
    max_energy_error = std::max(max_energy_error, std::abs(row[12]));
    max_input_energy = std::max(max_input_energy, std::abs(row[11]));
    for (std::size_t k = 0; k < extra_series.size(); ++k) row[first_extra + k] = extra_series[k].value(sim);
    series.append(row.data());
    interval_peak = 0.0;
  };

  // Checkpoints: the simulation, the sinks, this loop's peaks and counters and the setup, after the
  // regular outputs of a step (series flushed first, so the rows it counts are on disk).
  const bool checkpoints = control.checkpoints;
  std::string last_checkpoint;
  auto write_checkpoint_now = [&](bool final_state) {
    series.flush();
    StateArchive a;
    sim.save_state(a);
    for (auto* sink : sinks) sink->save_state(a);
    save_setup(a, setup);
    a.put_scalar("run/series_rows", static_cast<std::uint64_t>(series.rows()));
    a.put_scalar("run/frames", static_cast<std::uint64_t>(frame));
    a.put("run/peaks", std::vector<double>{interval_peak, r.max_wall_force, r.time_of_max_wall_force,
                                           r.max_wall_force_tangential, max_energy_error, max_input_energy});
    last_checkpoint = write_run_checkpoint(out_dir, a, c, sim.step_count(), sim.time(), final_state);
  };

  // every sink's frame, numbered in order
  auto save_frame = [&] {
    for (auto* sink : sinks) sink->on_frame(sim, frame);
    ++frame;
  };

  std::uint64_t first_step = 1;
  if (restart) {
    std::vector<double> peaks;
    restart->get("run/peaks", peaks);
    if (peaks.size() != 6) throw InputError("checkpoint: run/peaks has the wrong length");
    interval_peak = peaks[0], r.max_wall_force = peaks[1], r.time_of_max_wall_force = peaks[2],
    r.max_wall_force_tangential = peaks[3], max_energy_error = peaks[4], max_input_energy = peaks[5];
    for (auto* sink : sinks) sink->restore_state(*restart, control.restart_dir, frame);
    first_step = sim.step_count() + 1;
  } else {
    interval_peak = has_wall ? sim.wall_force(0) : 0.0;
    sample();
    save_frame();
  }
  const auto loop_start = std::chrono::steady_clock::now();
  auto last_checkpoint_time = loop_start;
  const std::uint64_t progress_every = std::max<std::uint64_t>(1, steps / 200);
  const bool stop_at_end = first_step > steps;  // a finished run continued at its own duration
  for (std::uint64_t s = first_step; s <= std::max(steps, first_step); ++s) {
    if (!stop_at_end) {
      sim.step();
      // the peak is taken every step, whatever the sampling interval
      if (has_wall) {
        const double f = sim.wall_force(0);
        interval_peak = std::max(interval_peak, f);
        if (f > r.max_wall_force) {
          r.max_wall_force = f;
          r.time_of_max_wall_force = sim.time();
        }
        const Vec3 fv = sim.wall_force_vector(0);
        const Vec3& n = sim.walls()[0].normal;
        r.max_wall_force_tangential = std::max(r.max_wall_force_tangential, (fv - fv.dot(n) * n).norm());
      }
    }
    const std::uint64_t at = sim.step_count();
    const bool regular_sample = at % series_every == 0, regular_frame = at % frame_every == 0;
    if (!stop_at_end && regular_sample) sample();
    if (!stop_at_end && !sinks.empty() && regular_frame) save_frame();
    const bool last = at >= steps;
    if (checkpoints) {
      // the final state before the last step's extra sample and frame, so that a run continued to
      // a longer duration (agglo resume --set impact.duration=T) is the longer run itself
      if (last && c.output.final_checkpoint) {
        write_checkpoint_now(true);
      } else if (!last && control.stop && *control.stop) {
        write_checkpoint_now(false);
        throw RunInterrupted("stopped by a signal at step " + std::to_string(at) + " (t = " + format_double(sim.time()) +
                                 " s); continue with: agglo resume " +
                                 (control.resume_dir.empty() ? out_dir : control.resume_dir),
                             last_checkpoint);
      } else if (!last && c.output.checkpoint_interval > 0.0 && at % 16 == 0 &&
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint_time).count() >=
                     c.output.checkpoint_interval) {
        write_checkpoint_now(false);
        last_checkpoint_time = std::chrono::steady_clock::now();
      }
    }
    if (last) {
      if (!regular_sample) sample();
      if (!sinks.empty() && !regular_frame) save_frame();
    }
    if (progress && (at % progress_every == 0 || last)) progress(static_cast<double>(at) / static_cast<double>(steps), sim);
  }
  r.loop_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - loop_start).count();
  series.flush();
  for (auto* sink : sinks) sink->finish(sim);

  const Bonds& b = sim.bonds();
  r.particles = sim.particles().size();
  r.bonds_initial = b.initial_count;
  r.bonds_broken = sim.bonds_broken();
  r.bonds_broken_tensile = b.broken_count(BondStatus::broken_tensile);
  r.bonds_broken_shear = b.broken_count(BondStatus::broken_shear);
  r.flat_joint = flat_joint_damage(b.flat_joint);
  r.damage_ratio = sim.damage_ratio();
  r.steps = sim.step_count();
  r.time_step = dt;
  r.critical_time_step = sim.critical_step().critical;
  r.simulated_time = sim.time();
  r.timers = sim.timers();
  r.packed = setup.packed;
  r.sphericity = setup.sphericity;
  r.specimen = setup.specimen;
  r.coordination = mean_coordination(sim.bonds(), sim.particles().size());
  r.settle = settle;
  r.from_cache = setup.from_cache;
  r.warnings.insert(r.warnings.end(), settle_warnings.begin(), settle_warnings.end());
  r.energy_balance_error = max_input_energy > 0.0 ? max_energy_error / max_input_energy : 0.0;
  if (r.energy_balance_error > energy_balance_bound) {
    std::ostringstream m;
    m << "the energy balance error " << r.energy_balance_error << " of the input energy exceeds "
      << energy_balance_bound << ": the time step may be too large (lower [time] safety) or a law leaks energy";
    r.warnings.push_back(m.str());
    log << "agglo: warning: " << m.str() << "\n";
  }
  return r;
}

}  // namespace agglo
