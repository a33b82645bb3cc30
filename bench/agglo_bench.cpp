// The engine benchmark: throughput of the time-stepping loop on the standard cases, split by
// phase, on 1 and 2 threads (or those asked for), and its scaling with particle count.
//
//   agglo_bench                 standard cases: a coal ball of ~5,000 spheres on a simple cubic
//                               lattice (coordination ~6) and the FCC peer case of
//                               ../shared/bench (coordination ~11), both at 10 m/s on the wall
//   agglo_bench --scaling       cost per particle-step and memory from 1e3 to 1e6 particles
//   agglo_bench --peer FILE     the peer case read from its CSV (as LAMMPS reads it)
//   agglo_bench --fragments     time to label the fragments of a 1,000,000-particle frame
//   agglo_bench --pack          time to pack, carve and bond a ~5,000-particle agglomerate of
//                               each shape (R 0.4-0.6 mm)
//   agglo_bench --render        frames per second of off-screen images (1280x720, oblique
//                               camera, fragment colours) at 5,000 and 50,000 particles
//   agglo_bench --frames        bytes and seconds per ParaView frame (particles + bonds .vtu and
//                               the .pvd rewrites) of a ~5,000-sphere ball, best of 5 batches
//   --threads 1,2  --steps N  --energy (with the energy budget's accumulation, as impact runs)
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "agglo/fragments.hpp"
#include "agglo/vtk_frames.hpp"
#include "agglo/lattice.hpp"
#include "agglo/particles_csv.hpp"
#include "agglo/render.hpp"
#include "agglo/simulation.hpp"
#include "agglo/specimen.hpp"
#include "agglo/strength.hpp"

using namespace agglo;

namespace {

bool track_energy = false;  // --energy: with the energy budget's accumulation (as impact runs)

// Resident memory of this process in bytes (Linux).
double resident_bytes() {
  std::ifstream f("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  f >> pages_total >> pages_resident;
  return static_cast<double>(pages_resident) * 4096.0;
}

Particles lattice_ball(bool fcc, double radius, double ball, double density) {
  return fcc ? fcc_ball(radius, ball, density) : cubic_ball(radius, ball, density);
}

// The peer case's material (../shared/bench/README.md): k_n = 2e6 N/m for bonds and contacts,
// E = k_n 2R / (pi R^2), kappa 2, strength 5 MPa, cohesion 5 MPa, phi 0, mu 0.5, undamped.
Material peer_material(double radius) {
  Material m;
  m.density = 1400.0;
  const double modulus = 2e6 * 2.0 * radius / (pi * radius * radius);
  m.contact.model = ContactModel::linear;
  m.contact.effective_modulus = modulus;
  m.contact.stiffness_ratio = 2.0;
  m.contact.friction = 0.5;
  m.bond.effective_modulus = modulus;
  m.bond.stiffness_ratio = 2.0;
  m.bond.radius_multiplier = 1.0;
  m.bond.tensile_strength = 5e6;
  m.bond.cohesion = 5e6;
  m.bond.friction_angle = 0.0;
  m.bond.installation_gap = 0.05 * radius;
  m.damping = {};
  return m;
}

struct Measurement {
  std::size_t particles = 0, bonds = 0;
  double seconds = 0, particle_steps = 0, bond_steps = 0, broken_fraction = 0;
  PhaseTimers timers;
  double memory_per_particle = 0;
};

// `wall`: the impact of the standard and peer cases. Without it, the ball flies at the same
// speed while vibrating (random velocities of 1 % of the speed): a workload that is the same at
// every size (all bonds loaded, neighbour lists rebuilt at the same rate), for the scaling runs.
Measurement measure(const Particles& source, const Material& m, int threads, std::uint64_t steps,
                    bool wall = true, double speed = 10.0) {
  omp_set_num_threads(threads);
  const double before = resident_bytes();
  Particles p = source;
  double lowest = 1e300;
  for (std::size_t i = 0; i < p.size(); ++i) lowest = std::min(lowest, p.position[i].z() - p.radius[i]);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.position[i].z() += 1e-5 - lowest;  // 10 micron above the wall
    p.velocity[i] = Vec3(0, 0, -speed);
    if (!wall)
      for (int c = 0; c < 3; ++c) p.velocity[i][c] += 0.01 * speed * (2.0 * uniform_open01(3 * i + c) - 1.0);
  }
  Bonds b = install_bonds(p, m.bond, 1);
  SimulationOptions o;
  o.time_step = 1e-7;
  o.track_energy = track_energy;
  std::vector<Wall> walls;
  if (wall) walls.push_back(Wall{});
  Simulation sim(std::move(p), std::move(b), walls, m, o);
  Measurement r;
  r.memory_per_particle = (resident_bytes() - before) / static_cast<double>(sim.particles().size());
  sim.run(std::min<std::uint64_t>(steps / 10, 100));  // warm up
  sim.reset_timers();
  const auto t0 = std::chrono::steady_clock::now();
  sim.run(steps);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.particles = sim.particles().size();
  r.bonds = sim.bonds().initial_count;
  r.particle_steps = static_cast<double>(r.particles) * static_cast<double>(steps) / r.seconds;
  r.bond_steps = static_cast<double>(r.bonds) * static_cast<double>(steps) / r.seconds;
  r.broken_fraction = sim.damage_ratio();
  r.timers = sim.timers();
  return r;
}

// The coal of configs/materials/coal.toml (Complexity 2019 PFC3D set), bonds at touching
// neighbours: the standard case of the engine issue.
Material coal_material() {
  Material m;
  m.density = 1540.0;
  m.contact.model = ContactModel::linear;
  m.contact.effective_modulus = 2.3e9;
  m.contact.stiffness_ratio = 2.17;
  m.contact.friction = 0.3;
  m.bond.effective_modulus = 2.3e9;
  m.bond.stiffness_ratio = 2.17;
  m.bond.tensile_strength = 7.9e6;
  m.bond.cohesion = 3.95e6;
  m.bond.friction_angle = 28.0;
  m.bond.installation_gap = 1e-6;
  m.damping.viscous_ratio = 0.75;
  return m;
}

void print_header() {
  std::printf("%-26s %8s %8s %6s %7s %12s %12s %10s %7s", "case", "particles", "bonds", "coord", "threads",
              "p-steps/s", "b-steps/s", "p-s/s/core", "damage");
  for (auto name : phase_names) std::printf(" %11.*s", static_cast<int>(name.size()), name.data());
  std::printf("\n");
}

void print_row(const char* name, const Measurement& r, int threads) {
  std::printf("%-26s %8zu %8zu %6.2f %7d %12.4g %12.4g %10.4g %7.3f", name, r.particles, r.bonds,
              2.0 * static_cast<double>(r.bonds) / static_cast<double>(r.particles), threads, r.particle_steps,
              r.bond_steps, r.particle_steps / threads, r.broken_fraction);
  const double total = r.timers.total();
  for (int k = 0; k < static_cast<int>(Phase::count); ++k)
    std::printf(" %10.1f%%", 100.0 * r.timers.seconds(static_cast<Phase>(k)) / total);
  std::printf("\n");
}

std::vector<int> parse_threads(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::stoi(item));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  bool scaling = false, packing = false, fragments = false, rendering = false, frame_output = false;
  std::string peer_file;
  std::vector<int> threads = {1, 2};
  std::uint64_t steps = 2000;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--scaling") scaling = true;
    else if (arg == "--pack") packing = true;
    else if (arg == "--fragments") fragments = true;
    else if (arg == "--render") rendering = true;
    else if (arg == "--frames") frame_output = true;
    else if (arg == "--peer" && a + 1 < argc) peer_file = argv[++a];
    else if (arg == "--threads" && a + 1 < argc) threads = parse_threads(argv[++a]);
    else if (arg == "--steps" && a + 1 < argc) steps = std::stoull(argv[++a]);
    else if (arg == "--energy") track_energy = true;
    else {
      std::fprintf(stderr, "usage: agglo_bench [--scaling | --pack | --peer FILE.csv] [--threads 1,2] [--steps N] [--energy]\n");
      return 2;
    }
  }
  if (frame_output) {
    // what one saved frame costs a run: both .vtu files and both .pvd rewrites
    const Material m = coal_material();
    Particles p = fcc_ball(0.5e-3, 9.4e-3, m.density);
    Bonds b = install_bonds(p, m.bond, 1);
    SimulationOptions o;
    o.time_step = 1e-8;
    Simulation sim(std::move(p), std::move(b), {}, m, o);
    const std::string dir = "/tmp/agglo_bench_frames";
    std::filesystem::remove_all(dir);
    VtkFrameWriter writer(dir);
    const int batches = 5, per_batch = 10;
    double best = 1e300;
    std::size_t frame = 0;
    for (int k = 0; k < batches; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int f = 0; f < per_batch; ++f) writer.on_frame(sim, frame++);
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / per_batch);
    }
    const auto bytes = std::filesystem::file_size(dir + "/frames/particles_000000.vtu") +
                       std::filesystem::file_size(dir + "/frames/bonds_000000.vtu");
    std::printf("%zu particles, %zu bonds: %.0f bytes a frame (%.1f per particle), %.2f ms a frame (best of %d x %d)\n",
                sim.particles().size(), sim.bonds().size(), static_cast<double>(bytes),
                static_cast<double>(bytes) / static_cast<double>(sim.particles().size()), 1e3 * best, batches,
                per_batch);
    return 0;
  }
  if (rendering) {
    // FCC balls of about 5,000 and 50,000 spheres split into eight fragments by octant
    for (double ball : {9.4e-3, 20.3e-3}) {
      const Particles p = fcc_ball(0.5e-3, ball, 1540.0);
      std::vector<std::int64_t> fragment(p.size());
      for (std::size_t i = 0; i < p.size(); ++i)
        fragment[i] = (p.position[i].x() > 0) + 2 * (p.position[i].y() > 0) + 4 * (p.position[i].z() > 0);
      std::vector<Vec3> lifted(p.position);
      for (auto& x : lifted) x.z() += ball + 0.5e-3;
      render::FrameView v;
      v.position = lifted;
      v.radius = p.radius;
      v.fragment_id = fragment;
      render::ImageOptions o;
      auto t0 = std::chrono::steady_clock::now();
      render::FrameRenderer renderer(o, render::frame_scene(lifted, p.radius, 10.0));
      renderer.render(v);
      const double first = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const int frames = 10;
      const std::string png = "/tmp/agglo_bench_frame.png";
      t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < frames; ++k) {
        for (auto& x : lifted) x.z() -= 1e-5;  // the scene changes every frame, as in a run
        renderer.render_png(v, png);
      }
      const double each = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / frames;
      std::printf("%zu particles, 1280x720: first image %.3f s (context and shaders), then %.3f s a frame, PNG written = %.2f frames/s\n",
                  p.size(), first, each, 1.0 / each);
      std::remove(png.c_str());
    }
    return 0;
  }
  if (fragments) {
    // a bonded simple cubic ball of ~1.25 M particles with 30 % of its bonds broken at random
    Particles p = cubic_ball(0.5e-3, 66.8e-3, 1540.0);
    BondParameters bp;
    bp.installation_gap = 1e-6;
    Bonds b = install_bonds(p, bp, 1);
    for (std::size_t k = 0; k < b.size(); ++k)
      if (uniform_open01(k) < 0.3) b.status[k] = BondStatus::broken_tensile;
    FragmentLabeller labeller;
    auto t0 = std::chrono::steady_clock::now();
    labeller.label(p, b);
    const double first = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (std::size_t k = 0; k < b.size(); ++k)
      if (uniform_open01(k + 7777777) < 0.1) b.status[k] = BondStatus::broken_shear;
    t0 = std::chrono::steady_clock::now();
    const auto& labels = labeller.label(p, b);
    const double second = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t0 = std::chrono::steady_clock::now();
    const FragmentReport r = fragment_report(p, labels, 0.13);
    const double report = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%zu particles, %zu bonds: labelling %.3f s (first frame), %.3f s (a frame after more breaks, ids "
                "carried); report of %zu fragments and %zu debris %.3f s\n",
                p.size(), b.size(), first, second, r.fragment_count, r.debris_count, report);
    return 0;
  }
  if (packing) {
    // 20.5 mm equal-volume diameter holds about 5,000 spheres of R 0.4-0.6 mm at porosity 0.38
    std::printf("%-13s %9s %9s %8s %9s %8s %8s %9s %8s\n", "shape", "packed", "carved", "floaters", "particles",
                "porosity", "bonds", "coord", "seconds");
    for (const auto& name : shape_names()) {
      omp_set_num_threads(threads.back());
      SpecimenOptions o;
      o.installation_gap = 1e-4;
      const auto t0 = std::chrono::steady_clock::now();
      const Specimen s = build_specimen(make_shape(name, 20.5e-3), o);
      BondParameters bp = coal_material().bond;
      bp.installation_gap = o.installation_gap;
      const Bonds b = install_bonds(s.particles, bp, 1);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("%-13s %9zu %9zu %8zu %9zu %8.4f %8zu %9.3f %8.2f\n", name.c_str(), s.report.packed, s.report.carved,
                  s.report.floaters_removed, s.report.particles, s.report.porosity, b.size(),
                  mean_coordination(b, s.particles.size()), seconds);
    }
    std::printf("(%d threads)\n", threads.back());
    return 0;
  }
  const double radius = 0.5e-3;
  const Material m = peer_material(radius);
  print_header();
  if (!peer_file.empty()) {
    const Particles p = read_particles_csv(peer_file, m.density);
    for (int t : threads) print_row("peer (CSV)", measure(p, m, t, steps), t);
    return 0;
  }
  if (!scaling) {
    // coordination ~6: a simple cubic ball of ~5,000 coal spheres, bonds at touching neighbours
    const Material coal = coal_material();
    const Particles cubic = lattice_ball(false, radius, 10.6e-3, coal.density);
    for (int t : threads) print_row("coal ball, coordination 6", measure(cubic, coal, t, steps), t);
    // the FCC peer case: 5,089 spheres, 28,140 bonds
    const Particles fcc = lattice_ball(true, radius, 9.5e-3, m.density);
    for (int t : threads) print_row("FCC peer case", measure(fcc, m, t, steps), t);
    return 0;
  }
  const Material coal = coal_material();
  for (double ball : {6.7e-3, 14.4e-3, 31.0e-3, 66.8e-3}) {
    const Particles p = lattice_ball(false, radius, ball, m.density);
    const auto n = static_cast<double>(p.size());
    const auto s = static_cast<std::uint64_t>(std::max(100.0, 4e7 / n));
    for (int t : threads) {
      const Measurement r = measure(p, coal, t, s, false);
      char name[64];
      std::snprintf(name, sizeof name, "cubic ball n=%.0e", n);
      print_row(name, r, t);
      std::printf("%-26s ns per particle-step per core %.1f, memory %.0f B/particle\n", "", 1e9 * t / r.particle_steps,
                  r.memory_per_particle);
    }
  }
  return 0;
}
