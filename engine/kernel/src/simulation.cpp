#include "agglo/simulation.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <sstream>
#include <type_traits>

#include "agglo/contact_plane.hpp"
#include "agglo/strength.hpp"
#include "agglo/scalar3.hpp"

namespace agglo {

std::int64_t parallel_threshold() {
  static const std::int64_t threshold = [] {
    const char* v = std::getenv("AGGLO_PARALLEL_THRESHOLD");
    if (!v || !*v) return parallel_threshold_default;
    char* end = nullptr;
    const long long t = std::strtoll(v, &end, 10);
    return end && *end == '\0' && t >= 0 ? static_cast<std::int64_t>(t) : parallel_threshold_default;
  }();
  return threshold;
}

namespace {

// This thread's particles [first, last) of 0..n-1 in a pass over a half list (`start`, CSR by
// the smaller index of each pair), cut so that every thread gets as many pairs plus particles as
// the others. Equal counts of particles do not: in a packing's random order the first particles
// hold most of the pairs (a particle holds its partners of higher index), and one of two threads
// had 2.5 times the other's contacts, so two threads packed no faster than one. Each particle's
// arithmetic is the same whichever thread runs it: results stay bit-identical.
std::pair<std::size_t, std::size_t> thread_share(const std::vector<Index>& start, std::size_t n) {
#ifdef _OPENMP
  const auto t = static_cast<std::size_t>(omp_get_thread_num()), threads = static_cast<std::size_t>(omp_get_num_threads());
#else
  const std::size_t t = 0, threads = 1;
#endif
  if (threads == 1) return {0, n};
  // work before particle i: its predecessors' pairs plus one unit per particle
  const auto before = [&](std::size_t i) { return static_cast<double>(start[i]) + static_cast<double>(i); };
  const double total = before(n);
  const auto cut = [&](std::size_t k) {
    if (k == 0) return std::size_t{0};
    if (k >= threads) return n;
    const double at = total * static_cast<double>(k) / static_cast<double>(threads);
    std::size_t lo = 0, hi = n;  // the first i with before(i) >= at
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      (before(mid) < at ? lo = mid + 1 : hi = mid);
    }
    return lo;
  };
  return {cut(t), cut(t + 1)};
}

constexpr std::size_t wall_block = 1024;  // particles per fixed block of the wall-force sum

}  // namespace

// GCC 12 reports -Wfree-nonheap-object at the end of this function (the local vectors' destructors,
// "nonzero offset [8, ...]") once the kernel is built position-independent for the Python module: a
// false positive of its access analysis on inlined std::vector code; the vectors own heap blocks.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wfree-nonheap-object"
TimeStepEstimate Simulation::estimate_critical_step(const Particles& p, const Bonds& bonds,
                                                    const std::vector<Wall>& walls,
                                                    const Material& material,
                                                    double impact_speed) {
  const std::size_t n = p.size();
  std::vector<double> k_translation(n, 0.0), k_rotation(n, 0.0);
  // the bond dashpots' coefficients on each particle, N s/m and N m s (compute_bonds' c-bar)
  std::vector<double> c_translation(n, 0.0), c_rotation(n, 0.0);
  std::vector<int> contacts(n, 0);
  const ParallelBondLaw bond_law(material.bond);  // every law of the catalogue has the parallel bond's springs
  const BondParameters& bp = material.bond;
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    if (bonds.status[k] != BondStatus::intact) continue;
    const Index a = bonds.a[k], b = bonds.b[k];
    const BondSection s = bond_law.section(p.radius[a], p.radius[b]);
    const double m_eff = p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]);
    const double ia = 0.4 * p.mass[a] * p.radius[a] * p.radius[a], ib = 0.4 * p.mass[b] * p.radius[b] * p.radius[b];
    const double i_eff = ia * ib / (ia + ib);
    const double c_shear = 2.0 * bp.viscous_ratio_shear * std::sqrt(m_eff * s.ks_area);
    for (Index i : {a, b}) {
      k_translation[i] += s.kn_area;
      // bending and twist springs, plus the shear spring acting at the arm R_i
      k_rotation[i] += s.kn_inertia + s.ks_polar + s.ks_area * p.radius[i] * p.radius[i];
      if (bp.has_dashpots()) {
        c_translation[i] += std::max(2.0 * bp.viscous_ratio_normal * std::sqrt(m_eff * s.kn_area), c_shear);
        c_rotation[i] += 2.0 * bp.viscous_ratio_rotational *
                             (std::sqrt(i_eff * s.ks_polar) + std::sqrt(i_eff * s.kn_inertia)) +
                         c_shear * p.radius[i] * p.radius[i];
      }
    }
  }
  double speed = impact_speed;
  for (const auto& v : p.velocity) speed = std::max(speed, v.norm());
  for (const auto& w : walls) speed = std::max(speed, w.velocity.norm());

  // Contacts: every pair that touches or nearly touches now (gap below 10 % of the smaller
  // radius) may be loaded during the run; a rigid wall may touch every particle.
  const auto law = make_contact_law(material);
  const RollingResistanceLaw rolling{material.contact.rolling_friction};
  NeighbourList near(0.0);
  double mean_radius = 0.0;
  for (double r : p.radius) mean_radius += r;
  if (n > 0) mean_radius /= static_cast<double>(n);
  near.set_skin(0.1 * mean_radius);
  near.build(p);
  std::visit(
      [&](const auto& contact) {
        for (std::size_t i = 0; i < n; ++i) {
          for (Index q = near.start[i]; q < near.start[i + 1]; ++q) {
            const Index j = near.partner[q];
            ContactPoint c = pair_contact(p.radius[i], p.radius[j], p.mass[i], p.mass[j]);
            c.overlap = std::max(0.0, c.radius_sum() - (p.position[j] - p.position[i]).norm());
            const double kn = contact.normal_stiffness_bound(c, false, speed);
            const double ks = contact.shear_stiffness_bound(c, false, speed);
            const double kr = rolling.stiffness(kn, c.radius_eff());  // 0 without rolling resistance
            for (Index m : {static_cast<Index>(i), j}) {
              ++contacts[m];
              k_translation[m] += kn;
              k_rotation[m] += ks * p.radius[m] * p.radius[m] + kr;
            }
          }
        }
        for (std::size_t i = 0; i < n; ++i) {
          if (contacts[i] == 0 && walls.empty()) {
            // a lone particle with no wall may still meet a like one: count that contact
            // (with a wall, PHYSICS.md takes the wall bound alone)
            ContactPoint c = pair_contact(p.radius[i], p.radius[i], p.mass[i], p.mass[i]);
            c.overlap = 0.0;
            k_translation[i] += contact.normal_stiffness_bound(c, false, speed);
            k_rotation[i] += contact.shear_stiffness_bound(c, false, speed) * p.radius[i] * p.radius[i];
          }
          if (!walls.empty()) {
            ContactPoint c = wall_contact(p.radius[i], p.mass[i]);
            c.overlap = 0.0;
            const double kn = contact.normal_stiffness_bound(c, true, speed);
            k_translation[i] += kn;
            k_rotation[i] += contact.shear_stiffness_bound(c, true, speed) * p.radius[i] * p.radius[i] +
                             (material.contact.rolling_at_walls ? rolling.stiffness(kn, p.radius[i]) : 0.0);
          }
        }
      },
      law);

  TimeStepEstimate est;
  est.critical = std::numeric_limits<double>::infinity();
  // A dashpot lowers the explicit scheme's limit: for a damped oscillator of ratio zeta the
  // central difference is stable below (2 / omega)(sqrt(1 + zeta^2) - zeta), so sqrt(m / k)
  // shrinks by that factor, with zeta = c / (2 sqrt(m k)) of the particle's summed bond dashpots
  // (several bonds' dashpots on one sphere add up: zeta may pass 1). The contact dashpots are
  // not counted (their ratios, below 1, leave the default safety's margin).
  auto damped = [](double t, double c, double m, double k) {
    const double zeta = c / (2.0 * std::sqrt(m * k));
    return t * (std::sqrt(1.0 + zeta * zeta) - zeta);
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (k_translation[i] > 0.0) {
      const double t = damped(std::sqrt(p.mass[i] / k_translation[i]), c_translation[i], p.mass[i], k_translation[i]);
      if (t < est.critical) est = {t, static_cast<Index>(i), false};
    }
    if (k_rotation[i] > 0.0) {
      const double t = damped(std::sqrt(p.inertia[i] / k_rotation[i]), c_rotation[i], p.inertia[i], k_rotation[i]);
      if (t < est.critical) est = {t, static_cast<Index>(i), true};
    }
  }
  return est;
}
#pragma GCC diagnostic pop

double resolve_time_step(double requested, double safety, const TimeStepEstimate& est,
                         std::string* warning) {
  if (!std::isfinite(est.critical)) {
    if (requested > 0.0) return requested;
    throw InputError(
        "time step: no stiffness to estimate the critical step from (no bonds, contacts or "
        "walls that can load a particle); give [time] step in seconds");
  }
  if (requested <= 0.0) return safety * est.critical;
  if (requested > 2.0 * est.critical) {
    std::ostringstream s;
    s.precision(4);
    s << "time step: [time] step = " << requested
      << " s is beyond the stability limit 2 * critical = " << 2.0 * est.critical << " s";
    throw InputError(s.str());
  }
  if (requested > safety * est.critical && warning) {
    std::ostringstream s;
    s.precision(4);
    s << "time step " << requested << " s is above the recommended " << safety << " * "
      << est.critical << " = " << safety * est.critical << " s";
    *warning = s.str();
  }
  return requested;
}

Simulation::Simulation(Particles particles, Bonds bonds, std::vector<Wall> walls,
                       const Material& material, const SimulationOptions& options)
    : p_(std::move(particles)),
      bonds_(std::move(bonds)),
      walls_(std::move(walls)),
      material_(material),
      contact_law_(make_contact_law(material)),
      bond_law_(make_bond_law(material)) {
  validate(material_);
  const std::size_t n = p_.size();
  if (bonds_.start.size() != n + 1) finalize_bonds(bonds_, n);
  for (auto& w : walls_) {
    const double len = w.normal.norm();
    if (!(len > 0.0) || !std::isfinite(len))
      throw InputError("wall: normal must be a non-zero finite vector");
    w.normal /= len;
    if (w.jaw_radius != 0.0) {
      const double axis = w.jaw_axis.norm();
      if (!(w.jaw_radius > 0.0) || !std::isfinite(w.jaw_radius))
        throw InputError("wall: jaw_radius must be a positive finite length (0 for a plane)");
      if (!(axis > 0.0) || !std::isfinite(axis)) throw InputError("wall: jaw_axis must be a non-zero finite vector");
      w.jaw_axis /= axis;
      if (std::abs(w.jaw_axis.dot(w.normal)) > 1e-9) throw InputError("wall: jaw_axis must be perpendicular to the normal");
      if (!(w.jaw_half_angle > 0.0 && w.jaw_half_angle < 0.5 * pi))
        throw InputError("wall: jaw_half_angle must lie in (0, pi/2) rad");
    }
  }
  p_.force.resize(n, Vec3::Zero());
  p_.torque.resize(n, Vec3::Zero());
  std::visit([&](const auto& law) { law.prepare(bonds_, p_); }, bond_law_);

  critical_ = estimate_critical_step(p_, bonds_, walls_, material_, options.impact_speed);
  dt_ = resolve_time_step(options.time_step, options.safety, critical_, &time_step_warning_);

  double mean_radius = 0.0;
  for (double r : p_.radius) mean_radius += r;
  if (n > 0) mean_radius /= static_cast<double>(n);
  neighbours_.set_skin(options.neighbour_skin > 0.0 ? options.neighbour_skin : 0.2 * mean_radius);

  runaway_speed_ = options.runaway_speed;
  if (runaway_speed_ <= 0.0) {
    double v = 1.0;
    for (const auto& x : p_.velocity) v = std::max(v, x.norm());
    for (const auto& w : walls_) v = std::max(v, w.velocity.norm());
    runaway_speed_ = 100.0 * v;
  }

  broken_ = bonds_.broken_count();
  track_energy_ = options.track_energy;
  if (track_energy_) {
    damp_force_.assign(n, Vec3::Zero());
    damp_torque_.assign(n, Vec3::Zero());
    bond_damp_force_.assign(bonds_.size(), Vec3::Zero());
    bond_damp_moment_.assign(bonds_.size(), Vec3::Zero());
    damp_power_.assign(n, 0.0);
    damped_.assign(n, 0.0);
    friction_.assign(n, 0.0);
    bond_broken_energy_.assign(n, 0.0);
    bond_strain_.assign(n, 0.0);
    contact_strain_.assign(n, 0.0);
  }
  wall_shear_.assign(n * walls_.size(), Vec3::Zero());
  wall_rolling_.assign(n * walls_.size(), Vec3::Zero());
  wall_force_.assign(walls_.size(), Vec3::Zero());
  wall_block_force_.assign(((n + wall_block - 1) / wall_block) * walls_.size(), Vec3::Zero());

  rebuild_neighbours();
  // Forces at t = 0 for the first half kick: the same passes as a step with dt = 0, so no
  // increment is taken and no velocity changes.
  const double saved_dt = dt_;
  dt_ = 0.0;
  compute_forces();
  integrate();
  dt_ = saved_dt;
  // the energy the budget starts from (a bond that broke under the t = 0 loads counts as released)
  if (track_energy_) initial_energy_ = energy().total() + energy_budget().bond_broken;
}

void Simulation::resize_energy_slots() {
  pair_damp_force_j_.resize(neighbours_.pair_count());
  pair_damp_torque_j_.resize(neighbours_.pair_count());
}

void Simulation::rebuild_neighbours() {
  neighbours_.build(p_);
  if (track_energy_) resize_energy_slots();
  // Map each intact bond to its pair (both lists sorted by partner) and mark the pair, so the
  // bond kernel computes that pair's contact and the contact pass skips it.
  auto& nl = neighbours_;
  auto& B = bonds_;
  const auto ni = static_cast<std::int64_t>(p_.size());
#pragma omp parallel for schedule(static) if (ni > parallel_threshold())
  for (std::int64_t ii = 0; ii < ni; ++ii) {
    const auto a = static_cast<std::size_t>(ii);
    Index q = nl.start[a];
    const Index q_end = nl.start[a + 1];
    for (Index k = B.start[a]; k < B.start[a + 1]; ++k) {
      B.pair[k] = Bonds::no_pair;
      if (!B.acts(k)) continue;
      while (q < q_end && nl.partner[q] < B.b[k]) ++q;
      if (q < q_end && nl.partner[q] == B.b[k]) {
        B.pair[k] = q;
        nl.state[q] = pair_bonded;
      }
    }
  }
}

void Simulation::compute_forces() {
  {
    ScopedPhase timer(timers_, Phase::contacts);
    std::visit([&](const auto& law) {
      using Law = std::decay_t<decltype(law)>;
      track_energy_ ? compute_contacts<Law, true>(law) : compute_contacts<Law, false>(law);
    }, contact_law_);
  }
  {
    ScopedPhase timer(timers_, Phase::bonds);
    std::visit([&](const auto& contact, const auto& bond) {
      using Contact = std::decay_t<decltype(contact)>;
      using Bond = std::decay_t<decltype(bond)>;
      track_energy_ ? compute_bonds<Contact, Bond, true>(contact, bond) : compute_bonds<Contact, Bond, false>(contact, bond);
    }, contact_law_, bond_law_);
  }
  {
    ScopedPhase timer(timers_, Phase::walls);
    std::visit([&](const auto& law) {
      using Law = std::decay_t<decltype(law)>;
      track_energy_ ? compute_walls<Law, true>(law) : compute_walls<Law, false>(law);
    }, contact_law_);
    apply_loads();
  }
}

double Simulation::damage_ratio() const {
  return bonds_.initial_count > 0
             ? static_cast<double>(broken_) / static_cast<double>(bonds_.initial_count)
             : 0.0;
}

void Simulation::run(std::uint64_t steps) {
  for (std::uint64_t s = 0; s < steps; ++s) step();
}

void Simulation::step() {
  const std::size_t n = p_.size();
  const auto ni = static_cast<std::int64_t>(n);
  const double dt = dt_;
  const double half_dt = 0.5 * dt;
  auto& x = p_.position;
  auto& v = p_.velocity;
  auto& w = p_.angular_velocity;
  const auto& m = p_.mass;
  const auto& inertia = p_.inertia;

  // Velocity Verlet (kick-drift-kick), the synchronised form of PFC's central difference: the
  // first half kick completes v(t) -> v(t + dt/2); positions move with it.
  double max_move2 = 0.0;
  bool finite = true;
  {
    ScopedPhase timer(timers_, Phase::integration);
    const auto& x0 = neighbours_.positions_at_build();
#pragma omp parallel for schedule(static) if (ni > parallel_threshold()) reduction(max : max_move2) reduction(&& : finite)
    for (std::int64_t ii = 0; ii < ni; ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      v[i] += (half_dt / m[i]) * p_.force[i];
      w[i] += (half_dt / inertia[i]) * p_.torque[i];
      x[i] += dt * v[i];
      const double d2 = (x[i] - x0[i]).squaredNorm();
      max_move2 = std::max(max_move2, d2);
      finite = finite && std::isfinite(d2) && std::isfinite(w[i].squaredNorm());
    }
  }
  ++step_;
  // a blow-up is caught within 64 steps (cheap) or at once when a value stops being finite
  if (!finite || step_ % 64 == 0) check_runaway();

  {
    ScopedPhase timer(timers_, Phase::neighbours);
    const double half_skin = 0.5 * neighbours_.skin();
    if (max_move2 > half_skin * half_skin) rebuild_neighbours();
  }
  compute_forces();
  {
    ScopedPhase timer(timers_, Phase::integration);
    integrate();
  }
}

void Simulation::add_load(Index particle, const Vec3& force) {
  if (particle >= p_.size()) throw InputError("load on particle " + std::to_string(particle) + ": no such particle");
  loads_.emplace_back(particle, force);
  load_origin_.push_back(p_.position[particle]);
  p_.force[particle] += force;  // the current force feeds the next half kick
}

namespace {
Vec3 mass_moment(const Particles& p) {
  Vec3 s = Vec3::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) s += p.mass[i] * p.position[i];
  return s;
}
}  // namespace

void Simulation::set_gravity(const Vec3& g) {
  if (!driven_members_.empty() && g.squaredNorm() > 0.0)
    throw InputError("set_gravity: driven particles and gravity cannot be combined");
  for (std::size_t i = 0; i < p_.size(); ++i) p_.force[i] += p_.mass[i] * (g - gravity_);
  // bank the work of the gravity in force so far, and start the new one from here
  const Vec3 moment = mass_moment(p_);
  external_banked_ += gravity_.dot(moment - gravity_origin_);
  gravity_origin_ = moment;
  gravity_ = g;
}

EnergyBudget Simulation::energy_budget() const {
  EnergyBudget b;
  if (!track_energy_) return b;
  b.tracked = true;
  b.initial = initial_energy_;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    b.damping += damped_[i];
    b.friction += friction_[i];
    b.bond_broken += bond_broken_energy_[i];
    b.bond_strain += bond_strain_[i];
    b.contact_strain += contact_strain_[i];
  }
  b.wall_work = wall_work_;
  // A constant force F kicks half a step at the step it is applied from and at the current one
  // and a full step in between, with the synchronised velocities: its work is F . sum of
  // dt (v_k + v_{k+1}) / 2 = F . (x_now - x_start), exactly.
  b.external_work = external_banked_;
  if (gravity_.squaredNorm() > 0.0) b.external_work += gravity_.dot(mass_moment(p_) - gravity_origin_);
  for (std::size_t l = 0; l < loads_.size(); ++l)
    b.external_work += loads_[l].second.dot(p_.position[loads_[l].first] - load_origin_[l]);
  return b;
}

void Simulation::apply_loads() {
  for (const auto& [i, f] : loads_) p_.force[i] += f;
}

template <class Law, bool Track>
void Simulation::compute_contacts(const Law& law) {
  const std::size_t n = p_.size();
  const auto ni = static_cast<std::int64_t>(n);
  const double dt = dt_;
  const auto& x = p_.position;
  const auto& v = p_.velocity;
  const auto& w = p_.angular_velocity;
  const auto& r = p_.radius;
  const auto& m = p_.mass;
  auto& nl = neighbours_;
  const RollingResistanceLaw rolling{material_.contact.rolling_friction};
  constexpr bool track = Track;
  const bool damped = track && law.has_damping();  // else the dashpot parts are all zero
#pragma omp parallel if (ni > parallel_threshold())
  {
  const auto [first, last] = thread_share(nl.start, n);
  for (std::size_t i = first; i < last; ++i) {
    Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
    Vec3 fdi = Vec3::Zero(), tdi = Vec3::Zero();  // dashpot part (energy budget)
    double lost = 0.0;                            // J, slip and reset shear springs (energy budget)
    double strain = 0.0;                          // J, the contacts' springs (energy budget)
    const Vec3 xi = x[i], vi = v[i], wi = w[i];
    const double ri = r[i];
    for (Index k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      if (nl.state[k] == pair_bonded) continue;  // the bond kernel computes this contact
      const Index j = nl.partner[k];
      const Vec3 d = x[j] - xi;
      const double dist2 = d.squaredNorm();
      const double rsum = ri + r[j];
      if (dist2 >= rsum * rsum) {
        if (nl.state[k]) {
          // separated: the shear spring's energy is lost with its history
          if (track) {
            const ContactPoint cs = pair_contact(ri, r[j], m[i], m[j]);
            lost += law.separation_energy(cs, false, nl.shear[k]) +
                    rolling.energy(nl.rolling[k], law.separation_normal_stiffness(cs, false), cs.radius_eff());
          }
          nl.state[k] = 0;
          nl.shear[k].setZero();
          nl.rolling[k].setZero();
        }
        continue;
      }
      const double dist = std::sqrt(dist2);
      const Vec3 nrm = d * (1.0 / dist);
      ContactPoint c = pair_contact(ri, r[j], m[i], m[j]);
      c.normal = nrm;
      c.overlap = rsum - dist;
      // arms to the contact point, taken in the middle of the overlap so that rigid-body
      // motion produces no relative velocity; the increments about the mid-step normal
      // (contact_plane.hpp), the shear one moved into the end-of-step plane
      const double ca = ri - 0.5 * c.overlap, cb = r[j] - 0.5 * c.overlap;
      const Vec3 dv = v[j] - vi;
      const Vec3 n_mid = mid_step_normal(d, dv, dt);
      const Vec3 vrel = dv - (cb * w[j] + ca * wi).cross(n_mid);
      c.normal_velocity = vrel.dot(n_mid);
      c.shear_velocity = in_plane(vrel - c.normal_velocity * n_mid, nrm);
      c.overlap_previous = rsum - (d - dt * dv).norm();  // the last step's (the leapfrog's x - v dt)
      const double spin = 0.5 * (wi + w[j]).dot(n_mid) * dt;
      rotate_with_contact_plane(nl.shear[k], nrm, spin);
      ContactWork work;
      const Vec3 f = law.force(c, false, nl.shear[k], dt, track ? &work : nullptr);
      const Vec3 nf = nrm.cross(f);
      Vec3 mr = Vec3::Zero();  // rolling resistance (rolling_resistance.hpp), on i
      if (rolling.active()) {
        rotate_with_contact_plane(nl.rolling[k], nrm, spin);
        // k_n the secant of the elastic normal force (constant for the linear law)
        const double kn = law.secant_normal_stiffness(c, false), fn = kn * c.overlap;
        mr = rolling.update(nl.rolling[k], nrm, dt * (wi - w[j]), kn, c.radius_eff(), fn, track ? &lost : nullptr);
        if (track) strain += rolling.energy(mr, kn, c.radius_eff());
      }
      fi += f;
      ti += ca * nf + mr;
      nl.slot_force_j[k] = -f;
      nl.slot_torque_j[k] = cb * nf - mr;
      nl.state[k] = pair_in_contact;
      if (track) {
        lost += work.slip;
        strain += work.strain;
      }
      if (damped) {
        const Vec3 nfd = nrm.cross(work.damping);
        fdi += work.damping;
        tdi += ca * nfd;
        pair_damp_force_j_[k] = -work.damping;
        pair_damp_torque_j_[k] = cb * nfd;
      }
    }
    p_.force[i] = fi;
    p_.torque[i] = ti;
    if (damped) {
      damp_force_[i] = fdi;
      damp_torque_[i] = tdi;
    }
    if (track) {
      friction_[i] += lost;
      contact_strain_[i] = strain;
    }
  }
  }
}

// The bond kernel in its parts: the kinematics of two bonds at once, the parallel contact, the
// law's update (bond_law.hpp), the breakage bookkeeping and the gather. Each part is inlined into
// the one loop over particles (the parts are for reading; the loop is what runs).

namespace {

// What one particle's bonds add up to in a step: its own side of every force and torque (the b
// sides go through per-bond slots, gathered in integrate()), and its energy terms.
struct BondGather {
  S3 force{0, 0, 0}, torque{0, 0, 0};
  S3 damp_force{0, 0, 0}, damp_torque{0, 0, 0};  // dashpot force of a bond that broke this step
  double lost = 0.0, released = 0.0;      // J, slip and reset shear springs; broken bonds
  double dissipated = 0.0;                // J, the parallel contacts' dashpots
  double strain_bonds = 0.0, strain_contacts = 0.0;  // J, stored after the step
  std::size_t newly_broken = 0;
};

// Particle a, the side every bond of its range shares, splat into both lanes.
struct BondOwner {
  std::size_t a;
  S3 x, v, w;
  double r;
  V3<double2> x2, v2, w2;
  double2 r2;
};

BondOwner bond_owner(const Particles& p, std::size_t a) {
  const auto splat = [](const S3& u) { return V3<double2>{double2{u.x, u.x}, double2{u.y, u.y}, double2{u.z, u.z}}; };
  BondOwner o{a, load(p.position[a]), load(p.velocity[a]), load(p.angular_velocity[a]), p.radius[a], {}, {}, {}, {}};
  o.x2 = splat(o.x);
  o.v2 = splat(o.v);
  o.w2 = splat(o.w);
  o.r2 = double2{o.r, o.r};
  return o;
}

// Two bonds of a (lanes 0 and 1): their geometry, relative motion and springs updated as if
// whole (P&C 2004 eqs. 8-11 in increments).
struct BondPairKinematics {
  Index b0, b1;
  V3<double2> nrm, vrel, vs;  // end-of-step normal; relative velocity, its shear part (in the end plane)
  double2 vn;                 // m/s, normal velocity (along the mid-step normal)
  V3<double2> dw;             // rad/s, w_b - w_a
  double2 gap, ca, cb, spin;
  BondSectionOf<double2> section;
  double2 inverse_kn_area{0.0, 0.0};  // with energy tracking only
  double2 fn, mt;
  V3<double2> fs, mb;
};

template <bool Track>
[[gnu::always_inline]] inline BondPairKinematics bond_kinematics(const ParallelBondLaw& law, const Bonds& B,
                                                                 const Particles& p, const BondOwner& o, Index k0,
                                                                 Index k1, double dt) {
  const auto& x = p.position;
  const auto& v = p.velocity;
  const auto& w = p.angular_velocity;
  const auto& r = p.radius;
  BondPairKinematics q{};
  q.b0 = B.b[k0];
  q.b1 = B.b[k1];
  const double2 rb = {r[q.b0], r[q.b1]};
  const V3<double2> wb = load2(w[q.b0], w[q.b1]);
  const V3<double2> d = load2(x[q.b0], x[q.b1]) - o.x2;
  const double2 dist = vsqrt(norm2(d));
  const double2 rbar_length = law.bond_radius(o.r2, rb) * (o.r2 + rb);
  const double2 inverse = 1.0 / (dist * rbar_length);  // one division for n and the section
  q.nrm = (inverse * rbar_length) * d;
  q.gap = dist - o.r2 - rb;
  // contact point in the middle of the gap: rigid-body motion gives no relative velocity;
  // (v_b - c_b w_b x n) - (v_a + c_a w_a x n) = (v_b - v_a) - (c_b w_b + c_a w_a) x n
  // The increments are taken about the mid-step normal (contact_plane.hpp) and moved into the
  // end-of-step plane where the springs live.
  q.ca = o.r2 + 0.5 * q.gap;
  q.cb = rb + 0.5 * q.gap;
  const V3<double2> dv = load2(v[q.b0], v[q.b1]) - o.v2;
  const V3<double2> n_mid = mid_step_normal(d, dv, dt);
  q.vrel = dv - cross(q.cb * wb + q.ca * o.w2, n_mid);
  q.vn = dot(q.vrel, n_mid);
  q.vs = in_plane(q.vrel - q.vn * n_mid, q.nrm);
  q.dw = wb - o.w2;
  const V3<double2> dtheta = dt * q.dw;
  const double2 dtheta_twist = dot(dtheta, n_mid);
  const V3<double2> dtheta_bend = in_plane(dtheta - dtheta_twist * n_mid, q.nrm);
  q.section = law.section(o.r2, rb, inverse * dist);
  const BondSectionOf<double2>& s = q.section;
  // the bond's strain energy (energy budget): 1 / (k-bar_n A), and the other springs from it
  if constexpr (Track) q.inverse_kn_area = 1.0 / s.kn_area;

  // The normal force uses the total stretch, which equals the sum of the normal increments
  // (v_rel . n) dt exactly and keeps the spring conservative.
  q.fn = s.kn_area * (dist - double2{B.rest_length[k0], B.rest_length[k1]});
  q.spin = 0.5 * dt * dot(o.w2 + wb, n_mid);
  q.fs = load2(B.shear_force[k0], B.shear_force[k1]);
  q.mb = load2(B.bending_moment[k0], B.bending_moment[k1]);
  rotate_with_contact_plane(q.fs, q.nrm, q.spin);
  rotate_with_contact_plane(q.mb, q.nrm, q.spin);
  q.fs += (s.ks_area * dt) * q.vs;
  q.mb += s.kn_inertia * dtheta_bend;
  q.mt = double2{B.twist_moment[k0], B.twist_moment[k1]} + s.ks_polar * dtheta_twist;
  return q;
}

// The contact acting in parallel with the bond while the bonded surfaces overlap (PFC's linear
// parallel-bond model): same geometry, history kept in the pair's slot of the neighbour list.
struct ParallelContactLoads {
  S3 force{0, 0, 0}, damping{0, 0, 0}, rolling{0, 0, 0};  // on a: contact force, its dashpot part, rolling moment
};

template <class Contact, bool Track>
[[gnu::always_inline]] inline ParallelContactLoads parallel_contact(const Contact& contact, const RollingResistanceLaw& rolling,
                                                                    NeighbourList& nl, const Particles& p, const BondOwner& o,
                                                                    Index b, Index q, const BondPairKinematics& kin, int l,
                                                                    double dt, BondGather& g) {
  ParallelContactLoads out;
  if (q == Bonds::no_pair) return out;
  const auto& m = p.mass;
  const auto& r = p.radius;
  Vec3& history = nl.shear[q];
  if (kin.gap[l] < 0.0) {
    const S3 nrm_l = lane(kin.nrm, l), vs_l = lane(kin.vs, l);
    ContactPoint c = pair_contact(o.r, r[b], m[o.a], m[b]);
    c.normal = Vec3(nrm_l.x, nrm_l.y, nrm_l.z);
    c.overlap = -kin.gap[l];
    // the last step's overlap (the leapfrog's x - v dt), for a law whose springs follow it
    const Vec3 d_prev = (p.position[b] - dt * p.velocity[b]) - (p.position[o.a] - dt * p.velocity[o.a]);
    c.overlap_previous = o.r + r[b] - d_prev.norm();
    c.normal_velocity = kin.vn[l];
    c.shear_velocity = Vec3(vs_l.x, vs_l.y, vs_l.z);
    rotate_with_contact_plane(history, c.normal, kin.spin[l]);
    ContactWork work;
    out.force = load(contact.force(c, false, history, dt, Track ? &work : nullptr));
    if (Track) {
      out.damping = load(work.damping);
      g.lost += work.slip;
      g.strain_contacts += work.strain;
    }
    if (rolling.active()) {  // the contact's rolling resistance, in parallel with the bond too
      Vec3& rolling_history = nl.rolling[q];
      rotate_with_contact_plane(rolling_history, c.normal, kin.spin[l]);
      const double kn_c = contact.secant_normal_stiffness(c, false), fn_c = kn_c * c.overlap;  // as above
      const Vec3 mr_v = rolling.update(rolling_history, c.normal, dt * (Vec3(o.w.x, o.w.y, o.w.z) - p.angular_velocity[b]),
                                       kn_c, c.radius_eff(), fn_c, Track ? &g.lost : nullptr);
      out.rolling = load(mr_v);
      if (Track) g.strain_contacts += rolling.energy(mr_v, kn_c, c.radius_eff());
    }
  } else {
    if (Track && (history.squaredNorm() > 0.0 || nl.rolling[q].squaredNorm() > 0.0)) {
      const ContactPoint cs = pair_contact(o.r, r[b], m[o.a], m[b]);
      g.lost += contact.separation_energy(cs, false, history) +
                rolling.energy(nl.rolling[q], contact.separation_normal_stiffness(cs, false), cs.radius_eff());
    }
    history.setZero();
    nl.rolling[q].setZero();
  }
  return out;
}

// Lane l of the kinematics as the law takes it, with the strengths at the bond's strain rate.
[[gnu::always_inline]] inline BondStep bond_step(const ParallelBondLaw& law, Bonds& B, Index k, const BondPairKinematics& kin,
                                                 int l, double dt) {
  BondStep in;
  in.normal = lane(kin.nrm, l);
  in.shear_velocity = lane(kin.vs, l);
  in.spin = kin.spin[l];
  in.dt = dt;
  in.normal_force = kin.fn[l];
  in.shear_force = lane(kin.fs, l);
  in.twist_moment = kin.mt[l];
  in.bending_moment = lane(kin.mb, l);
  in.section = lane(kin.section, l);
  in.inverse_kn_area = kin.inverse_kn_area[l];
  in.tensile_strength = B.tensile_strength[k];
  in.cohesion = B.cohesion[k];
  if (law.rate_dependent()) {
    // the bond's own normal strain rate d delta_n / dt / L (L the rest length), filtered
    const double rate = law.filtered_rate(B.strain_rate[k], kin.vn[l] / B.rest_length[k], dt);
    B.strain_rate[k] = rate;
    const double factor = law.strength_factor(std::abs(rate));
    in.tensile_strength *= factor;
    in.cohesion *= factor;
  }
  return in;
}

// Strain energy a breaking parallel bond releases: per spring F_prev F_fail / (2 k), the
// geometric mean of the energies of the last intact step (whose force acted) and the failing one
// (whose did not). It is what the spring took from the particles, as the leapfrog applied its
// forces, and did not give back: the last force F_prev acted through half the failing step's
// increment, U_prev + F_prev du / 2 = F_prev (F_prev + k du) / (2 k). It differs from
// U_fail = F_fail^2 / (2 k) by F_fail du / 2 (du/u of U_fail). The vectors' previous values are
// taken before the contact-plane rotation of this step (a rotation of order dt, second order in
// the dot product).
[[gnu::always_inline]] inline double released_at_break(const Bonds& B, Index k, const BondStep& in) {
  const BondSection& s = in.section;
  return 0.5 * (B.normal_force[k] * in.normal_force / s.kn_area + dot(load(B.shear_force[k]), in.shear_force) / s.ks_area +
                B.twist_moment[k] * in.twist_moment / s.ks_polar + dot(load(B.bending_moment[k]), in.bending_moment) / s.kn_inertia);
}

// The springs' loads kept for the next step (and for output: a broken bond keeps the loads it
// failed under).
[[gnu::always_inline]] inline void store_springs(Bonds& B, Index k, const BondStep& in) {
  store(B.shear_force[k], in.shear_force);
  store(B.bending_moment[k], in.bending_moment);
  B.twist_moment[k] = in.twist_moment;
  B.normal_force[k] = in.normal_force;
}

}  // namespace

template <class Contact, class Bond, bool Track>
void Simulation::compute_bonds(const Contact& contact, const Bond& bond) {
  const std::size_t n = p_.size();
  const auto ni = static_cast<std::int64_t>(n);
  const double dt = dt_;
  const double now = time();
  auto& B = bonds_;
  auto& nl = neighbours_;
  const ParallelBondLaw& law = bond.springs;
  const RollingResistanceLaw rolling{material_.contact.rolling_friction};
  constexpr bool track = Track;
  // the bond's own dashpots (material.bond.viscous_ratio_*), on intact bonds
  const BondParameters& bp = material_.bond;
  const bool bond_dashpots = bp.has_dashpots();
  const double two_zn = 2.0 * bp.viscous_ratio_normal, two_zs = 2.0 * bp.viscous_ratio_shear,
               two_zr = 2.0 * bp.viscous_ratio_rotational;
  // else the dashpot parts are all zero
  const bool damped = track && (contact.has_damping() || bond_dashpots);
  std::size_t newly_broken = 0;
#pragma omp parallel if (ni > parallel_threshold()) reduction(+ : newly_broken)
  {
  const auto [first, last] = thread_share(B.start, n);
  for (std::size_t a = first; a < last; ++a) {
    if (B.start[a] == B.start[a + 1]) {
      if (track) bond_strain_[a] = 0.0;
      continue;
    }
    BondGather g;
    const BondOwner o = bond_owner(p_, a);

    // Two bonds of `a` at once (lanes 0 and 1; with one bond left, lane 1 repeats it and is
    // discarded), then each lane finished on its own: the parallel contact, the law, the
    // bookkeeping of a break and the forces.
    const auto two_bonds = [&](Index k0, Index k1, int count) {
      const BondPairKinematics kin = bond_kinematics<Track>(law, B, p_, o, k0, k1, dt);
      for (int l = 0; l < count; ++l) {
        const Index k = l == 0 ? k0 : k1;
        const Index b = l == 0 ? kin.b0 : kin.b1;
        const Index q = B.pair[k];
        const S3 nrm_l = lane(kin.nrm, l);
        const double gap_l = kin.gap[l], ca_l = kin.ca[l], cb_l = kin.cb[l];
        const ParallelContactLoads pc = parallel_contact<Contact, Track>(contact, rolling, nl, p_, o, b, q, kin, l, dt, g);

        // The parallel contact's dashpot: its force F_d,k acts through the synchronised
        // velocity, (v_rel(k-1/2) + v_rel(k+1/2)) / 2, for a step, which is the trapezoid over
        // the force evaluations with the mid-step velocity: dt (F_d,k-1 + F_d,k) / 2 . v_rel(k-1/2),
        // paid here (the last force's half first, as the bond may break). v_rel(k-1/2) is taken
        // with this step's normal and arms, not the last step's (a difference of the order of
        // the rotation per step, omega dt, in the spin part of v_rel, and of either sign).
        // (Branch-free: the slot holds zero where there was no dashpot force.)
        const S3 vrel_l = lane(kin.vrel, l);
        const S3 dw_l = lane(kin.dw, l);
        if (damped) g.dissipated += 0.5 * dt * (dot(load(bond_damp_force_[k]), vrel_l) + dot(load(bond_damp_moment_[k]), dw_l));

        // the law: whether the bond holds, the loads it applies, its energy terms
        const BondStep in = bond_step(law, B, k, kin, l, dt);
        const BondResponse out = bond.template update<Track>(B, k, in);
        if constexpr (Track) {
          g.lost += out.slip;
          g.released += out.released;
        }

        // breakage bookkeeping
        const BondStatus st = out.status;
        const bool newly = st != BondStatus::intact && B.status[k] == BondStatus::intact;
        if (newly) {
          B.status[k] = st;
          B.break_time[k] = now;
          ++g.newly_broken;
        }
        if (st != BondStatus::intact && !out.still_acting) {
          // retired: it keeps the loads it failed under (for output) and no longer acts; a broken
          // bond that still acts (a flat joint still pressed) goes on below instead
          if (!B.acting.empty()) B.acting[k] = 0;
          if (Bond::releases_springs_at_break && track && newly) g.released += released_at_break(B, k, in);
          if (damped) {  // this step's dashpot force goes with the contact
            bond_damp_force_[k].setZero();
            bond_damp_moment_[k].setZero();
          }
          store_springs(B, k, in);
          if (q != Bonds::no_pair) {
            // the pair becomes an ordinary contact; this step's contact force goes through its slot
            const S3 nfc = cross(nrm_l, pc.force);
            g.force += pc.force;
            g.torque += ca_l * nfc + pc.rolling;
            store(nl.slot_force_j[q], -pc.force);
            store(nl.slot_torque_j[q], cb_l * nfc - pc.rolling);
            nl.state[q] = gap_l < 0.0 ? pair_in_contact : 0;
            B.pair[k] = Bonds::no_pair;
            if (damped) {
              const S3 nfd = cross(nrm_l, pc.damping);
              g.damp_force += pc.damping;
              g.damp_torque += ca_l * nfd;
              store(pair_damp_force_j_[q], -pc.damping);
              store(pair_damp_torque_j_[q], cb_l * nfd);
            }
          }
          continue;
        }

        // the gather: a's side here, b's through the bond's slot
        store_springs(B, k, in);
        if (track) g.strain_bonds += out.strain;
        // The bond's dashpots (intact bonds only: a broken flat joint that still acts is a contact),
        // on the pair's reduced mass and moment of inertia (I = 2/5 m R^2 of each sphere).
        S3 bond_damping{0, 0, 0}, damping_moment{0, 0, 0};
        if (bond_dashpots && st == BondStatus::intact) {
          const BondSection& sec = in.section;
          const double ma = p_.mass[a], mb = p_.mass[b], rb = p_.radius[b];
          const double m_eff = ma * mb / (ma + mb);
          const double ia = 0.4 * ma * o.r * o.r, ib = 0.4 * mb * rb * rb, i_eff = ia * ib / (ia + ib);
          const double twist = dot(dw_l, nrm_l);
          bond_damping = (two_zn * std::sqrt(m_eff * sec.kn_area) * kin.vn[l]) * nrm_l +
                         (two_zs * std::sqrt(m_eff * sec.ks_area)) * in.shear_velocity;
          damping_moment = (two_zr * std::sqrt(i_eff * sec.ks_polar) * twist) * nrm_l +
                           (two_zr * std::sqrt(i_eff * sec.kn_inertia)) * (dw_l - twist * nrm_l);
        }
        const S3 f = out.normal * nrm_l + out.shear + pc.force + bond_damping;
        const S3 moment = out.twist * nrm_l + out.bending + damping_moment;
        const S3 nf = cross(nrm_l, f);
        g.force += f;
        g.torque += ca_l * nf + moment + pc.rolling;
        store(B.slot_force_b[k], -f);
        store(B.slot_torque_b[k], cb_l * nf - moment - pc.rolling);
        if (damped) {
          const S3 damping = pc.damping + bond_damping;
          g.dissipated += 0.5 * dt * (dot(damping, vrel_l) + dot(damping_moment, dw_l));
          store(bond_damp_force_[k], damping);
          store(bond_damp_moment_[k], damping_moment);
        }
      }
    };

    Index pending = 0;
    bool have_pending = false;
    for (Index k = B.start[a]; k < B.start[a + 1]; ++k) {
      if (!B.acts(k)) continue;
      if (have_pending) {
        two_bonds(pending, k, 2);
        have_pending = false;
      } else {
        pending = k;
        have_pending = true;
      }
    }
    if (have_pending) two_bonds(pending, pending, 1);
    p_.force[a] += Vec3(g.force.x, g.force.y, g.force.z);
    p_.torque[a] += Vec3(g.torque.x, g.torque.y, g.torque.z);
    if (damped) {
      damp_force_[a] += Vec3(g.damp_force.x, g.damp_force.y, g.damp_force.z);
      damp_torque_[a] += Vec3(g.damp_torque.x, g.damp_torque.y, g.damp_torque.z);
      damped_[a] += g.dissipated;
    }
    if (track) {
      friction_[a] += g.lost;
      bond_broken_energy_[a] += g.released;
      bond_strain_[a] = g.strain_bonds;
      contact_strain_[a] += g.strain_contacts;
    }
    newly_broken += g.newly_broken;
  }
  }
  broken_ += newly_broken;
}

template <class Law, bool Track>
void Simulation::compute_walls(const Law& law) {
  const std::size_t nw = walls_.size();
  if (nw == 0) return;
  const std::size_t n = p_.size();
  const double dt = dt_;
  const double now = time();
  constexpr bool track = Track;
  const bool damped = track && law.has_damping();
  const auto blocks = static_cast<std::int64_t>((n + wall_block - 1) / wall_block);
  const RollingResistanceLaw rolling{material_.contact.rolling_friction};
  const bool rolling_at_walls = rolling.active() && material_.contact.rolling_at_walls;
#pragma omp parallel for schedule(static) if (static_cast<std::int64_t>(n) > parallel_threshold())
  for (std::int64_t bb = 0; bb < blocks; ++bb) {
    const auto blk = static_cast<std::size_t>(bb);
    for (std::size_t wi = 0; wi < nw; ++wi) wall_block_force_[blk * nw + wi].setZero();
    const std::size_t end = std::min(n, (blk + 1) * wall_block);
    for (std::size_t i = blk * wall_block; i < end; ++i) {
      for (std::size_t wi = 0; wi < nw; ++wi) {
        const Wall& wall = walls_[wi];
        Vec3& shear = wall_shear_[i * nw + wi];
        const Wall::Gap g = wall.gap(p_.position[i], now);
        const double h = g.distance;
        const double overlap = p_.radius[i] - h;
        if (overlap <= 0.0) {
          Vec3& rolling_history = wall_rolling_[i * nw + wi];
          if (track && (shear.squaredNorm() > 0.0 || rolling_history.squaredNorm() > 0.0)) {
            const ContactPoint cs = wall_contact(p_.radius[i], p_.mass[i]);
            friction_[i] += law.separation_energy(cs, true, shear) +
                            rolling.energy(rolling_history, law.separation_normal_stiffness(cs, true), p_.radius[i]);
          }
          shear.setZero();
          rolling_history.setZero();
          continue;
        }
        ContactPoint c = wall_contact(p_.radius[i], p_.mass[i]);
        c.normal = -g.normal;  // from the particle towards the wall
        c.overlap = overlap;
        const double arm = h;     // the contact point lies on the surface
        // a jaw's normal turns as the particle moves along it: the increments about the
        // mid-step normal (contact_plane.hpp); a plane's is fixed
        const Vec3 n_mid = wall.jaw_radius > 0.0
                               ? Vec3(-wall.normal_at(p_.position[i] - 0.5 * dt * p_.velocity[i], now - 0.5 * dt))
                               : c.normal;
        const Vec3 vrel = wall.velocity - (p_.velocity[i] + arm * p_.angular_velocity[i].cross(n_mid));
        c.normal_velocity = vrel.dot(n_mid);
        c.shear_velocity = in_plane(vrel - c.normal_velocity * n_mid, c.normal);
        const double spin = p_.angular_velocity[i].dot(n_mid) * dt;
        // the last step's overlap (the leapfrog's x - v dt), for a law whose springs follow it
        c.overlap_previous = p_.radius[i] - wall.gap(p_.position[i] - dt * p_.velocity[i], now - dt).distance;
        rotate_with_contact_plane(shear, c.normal, spin);
        ContactWork work;
        const Vec3 f = law.force(c, true, shear, dt, track ? &work : nullptr);
        p_.force[i] += f;
        p_.torque[i] += arm * c.normal.cross(f);
        if (rolling_at_walls) {  // the wall does not rotate: the relative rotation is the particle's
          Vec3& mr = wall_rolling_[i * nw + wi];
          rotate_with_contact_plane(mr, c.normal, spin);
          const double kn = law.secant_normal_stiffness(c, true), fn = kn * overlap;  // as at particle contacts
          p_.torque[i] += rolling.update(mr, c.normal, dt * p_.angular_velocity[i], kn, p_.radius[i], fn,
                                         track ? &friction_[i] : nullptr);
          if (track) contact_strain_[i] += rolling.energy(mr, kn, p_.radius[i]);
        }
        wall_block_force_[blk * nw + wi] -= f;  // the particle pushes the wall the other way
        if (damped) {
          damp_force_[i] += work.damping;
          damp_torque_[i] += arm * c.normal.cross(work.damping);
        }
        if (track) {
          friction_[i] += work.slip;
          contact_strain_[i] += work.strain;
        }
      }
    }
  }
  for (std::size_t wi = 0; wi < nw; ++wi) {
    Vec3 total = Vec3::Zero();
    for (std::int64_t bb = 0; bb < blocks; ++bb) total += wall_block_force_[static_cast<std::size_t>(bb) * nw + wi];
    wall_force_[wi] = total;
  }
  if (track) {
    // The wall moves the contact's far end: it delivers -F_on_wall . v_wall (the whole contact
    // force: spring, dashpot and friction), integrated like the particles' forces (trapezoid
    // over the synchronised steps, see energy_budget()).
    double power = 0.0;
    for (std::size_t wi = 0; wi < nw; ++wi) power -= wall_force_[wi].dot(walls_[wi].velocity);
    wall_work_ += 0.5 * dt * (wall_power_ + power);
    wall_power_ = power;
  }
}

void Simulation::integrate() {
  track_energy_ ? integrate_with<true>() : integrate_with<false>();
  if (track_energy_ && !driven_members_.empty()) {
    // the grips hold their particles against the interaction force F: they deliver -F . v
    // (the same trapezoid over the synchronised steps as the walls)
    double power = 0.0;
    for (std::size_t g = 0; g < driven_members_.size(); ++g) power -= driven_force(g).dot(driven_velocity_[g]);
    wall_work_ += 0.5 * dt_ * (driven_power_ + power);
    driven_power_ = power;
  }
}

std::size_t Simulation::drive(const std::vector<Index>& particles, const Vec3& velocity) {
  const std::size_t n = p_.size();
  if (!std::isfinite(velocity.squaredNorm())) throw InputError("drive: the velocity must be finite");
  if (gravity_.squaredNorm() > 0.0) throw InputError("drive: driven particles and gravity cannot be combined");
  if (driven_group_.empty()) {
    driven_group_.assign(n, -1);
    driven_particle_force_.assign(n, Vec3::Zero());
  }
  const auto g = static_cast<std::int32_t>(driven_members_.size());
  std::vector<Index> members(particles);
  std::sort(members.begin(), members.end());
  for (std::size_t k = 0; k < members.size(); ++k) {
    const Index i = members[k];
    if (static_cast<std::size_t>(i) >= n) throw InputError("drive: particle index " + std::to_string(i) + " out of range");
    if (driven_group_[i] >= 0 || (k > 0 && members[k - 1] == i))
      throw InputError("drive: particle " + std::to_string(i) + " is already driven");
  }
  double kinetic_change = 0.0;  // the drive sets velocities: the budget's reference moves with them
  for (Index i : members) {
    kinetic_change += 0.5 * p_.mass[i] * (velocity.squaredNorm() - p_.velocity[i].squaredNorm()) -
                      0.5 * p_.inertia[i] * p_.angular_velocity[i].squaredNorm();
    driven_group_[i] = g;
    p_.velocity[i] = velocity;
    p_.angular_velocity[i].setZero();
    driven_particle_force_[i] = p_.force[i];
    p_.force[i].setZero();
    p_.torque[i].setZero();
  }
  driven_members_.push_back(std::move(members));
  driven_velocity_.push_back(velocity);
  if (track_energy_) initial_energy_ += kinetic_change;
  return static_cast<std::size_t>(g);
}

Vec3 Simulation::driven_force(std::size_t g) const {
  Vec3 total = Vec3::Zero();
  for (Index i : driven_members_.at(g)) total += driven_particle_force_[i];
  return total;
}

template <bool Track>
void Simulation::integrate_with() {
  const std::size_t n = p_.size();
  const auto ni = static_cast<std::int64_t>(n);
  const double half_dt = 0.5 * dt_;
  const double alpha = material_.damping.local;
  const Vec3 gravity = gravity_;
  constexpr bool track = Track;
  const bool damped = track && std::visit([](const auto& law) { return law.has_damping(); }, contact_law_);
  auto& nl = neighbours_;
  auto& B = bonds_;
#pragma omp parallel for schedule(static) if (ni > parallel_threshold())
  for (std::int64_t ii = 0; ii < ni; ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    Vec3 f = p_.force[i], t = p_.torque[i];
    Vec3 fd = Vec3::Zero(), td = Vec3::Zero();  // dashpot force and torque (energy budget)
    if (damped) {
      fd = damp_force_[i];
      td = damp_torque_[i];
    }
    for (Index q = nl.j_start[i]; q < nl.j_start[i + 1]; ++q) {
      const Index k = nl.j_list[q];
      if (nl.state[k] == pair_in_contact) {
        f += nl.slot_force_j[k];
        t += nl.slot_torque_j[k];
        if (damped) {
          fd += pair_damp_force_j_[k];
          td += pair_damp_torque_j_[k];
        }
      }
    }
    for (Index q = B.b_start[i]; q < B.b_start[i + 1]; ++q) {
      const Index k = B.b_list[q];
      if (B.acts(k)) {
        f += B.slot_force_b[k];
        t += B.slot_torque_b[k];
      }
    }
    if (!driven_group_.empty() && driven_group_[i] >= 0) {
      // a grip's particle: held at its velocity; what the others exert on it is the grip's load
      driven_particle_force_[i] = f;
      p_.force[i].setZero();
      p_.torque[i].setZero();
      p_.velocity[i] = driven_velocity_[static_cast<std::size_t>(driven_group_[i])];
      p_.angular_velocity[i].setZero();
      if (track) {  // the dashpots' share on this side is dissipated as at a free particle
        const double power = -fd.dot(p_.velocity[i]);
        damped_[i] += half_dt * (damp_power_[i] + power);
        damp_power_[i] = power;
      }
      continue;
    }
    f += p_.mass[i] * gravity;
    Vec3 fl = Vec3::Zero(), tl = Vec3::Zero();  // the local damping's change of f and t
    if (alpha > 0.0) {
      // PFC local damping: each component reduced by alpha |F_i| sign(v_i), with the
      // mid-step velocity (Potyondy & Cundall 2004, eq. 3)
      const Vec3& vi = p_.velocity[i];
      const Vec3& wi = p_.angular_velocity[i];
      for (int c = 0; c < 3; ++c) {
        if (vi[c] != 0.0) fl[c] = -alpha * std::abs(f[c]) * (vi[c] > 0.0 ? 1.0 : -1.0);
        if (wi[c] != 0.0) tl[c] = -alpha * std::abs(t[c]) * (wi[c] > 0.0 ? 1.0 : -1.0);
      }
      f += fl;
      t += tl;
    }
    p_.force[i] = f;
    p_.torque[i] = t;
    p_.velocity[i] += (half_dt / p_.mass[i]) * f;
    p_.angular_velocity[i] += (half_dt / p_.inertia[i]) * t;
    if (track) {
      // Power removed by the dashpots and the local damping, at the synchronised velocity
      // v_k = (v_{k-1/2} + v_{k+1/2}) / 2 (exact: the force evaluated at step k kicks half a
      // step on each side, so its work is dt F_k . v_k), integrated by the trapezoid over the
      // steps (the first and the current evaluation weigh half a step). For the local damping
      // the power is alpha |F_c| |v_c| where v_c keeps the sign of the mid-step velocity.
      const double power = -(fd + fl).dot(p_.velocity[i]) - (td + tl).dot(p_.angular_velocity[i]);
      damped_[i] += half_dt * (damp_power_[i] + power);
      damp_power_[i] = power;
    }
  }
}

void Simulation::check_runaway() {
  const std::size_t n = p_.size();
  const double limit2 = runaway_speed_ * runaway_speed_;
  for (std::size_t i = 0; i < n; ++i) {
    const double v2 = p_.velocity[i].squaredNorm();
    const double w2 = p_.angular_velocity[i].squaredNorm() * p_.radius[i] * p_.radius[i];
    if (!std::isfinite(v2) || !std::isfinite(w2) || !std::isfinite(p_.position[i].squaredNorm()) ||
        v2 > limit2 || w2 > limit2) {
      std::ostringstream s;
      s.precision(4);
      s << "simulation blew up at step " << step_ << " (t = " << time() << " s): particle " << i
        << " has speed " << std::sqrt(v2) << " m/s and surface spin speed " << std::sqrt(w2)
        << " m/s (runaway limit " << runaway_speed_
        << " m/s); reduce [time] step or check the stiffnesses";
      throw SimulationError(s.str());
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(p_.force[i].squaredNorm()) || !std::isfinite(p_.torque[i].squaredNorm())) {
      std::ostringstream s;
      s << "simulation blew up at step " << step_ << ": particle " << i
        << " has a non-finite force or torque";
      throw SimulationError(s.str());
    }
  }
}

Energy Simulation::energy() const {
  Energy e;
  const std::size_t n = p_.size();
  for (std::size_t i = 0; i < n; ++i) {
    e.kinetic_translational += 0.5 * p_.mass[i] * p_.velocity[i].squaredNorm();
    e.kinetic_rotational += 0.5 * p_.inertia[i] * p_.angular_velocity[i].squaredNorm();
  }
  std::visit([&](const auto& law) {
    for (std::size_t k = 0; k < bonds_.size(); ++k) {
      if (!bonds_.acts(k)) continue;
      const BondSection s = law.springs.section(p_.radius[bonds_.a[k]], p_.radius[bonds_.b[k]]);
      e.bond_strain += law.stored_energy(bonds_, k, p_, s);
    }
  }, bond_law_);
  e.contact_strain = std::visit([&](const auto& law) { return contact_energy(law); }, contact_law_);
  return e;
}

template <class Law>
double Simulation::contact_energy(const Law& law) const {
  double total = 0.0;
  const RollingResistanceLaw rolling{material_.contact.rolling_friction};  // its springs' energy too
  const std::size_t n = p_.size();
  const auto& nl = neighbours_;
  for (std::size_t i = 0; i < n; ++i) {
    for (Index k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      if (nl.state[k] == 0) continue;
      const Index j = nl.partner[k];
      ContactPoint c = pair_contact(p_.radius[i], p_.radius[j], p_.mass[i], p_.mass[j]);
      c.overlap = c.radius_sum() - (p_.position[j] - p_.position[i]).norm();
      if (c.overlap <= 0.0) continue;
      const ContactEnergy ce = law.energy(c, false, nl.shear[k]);
      total += ce.normal + ce.shear + rolling.energy(nl.rolling[k], law.secant_normal_stiffness(c, false), c.radius_eff());
    }
    for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
      const Wall& wall = walls_[wi];
      const double overlap = p_.radius[i] - wall.gap(p_.position[i], time()).distance;
      if (overlap <= 0.0) continue;
      ContactPoint c = wall_contact(p_.radius[i], p_.mass[i]);
      c.overlap = overlap;
      const ContactEnergy ce = law.energy(c, true, wall_shear_[i * walls_.size() + wi]);
      total += ce.normal + ce.shear +
               rolling.energy(wall_rolling_[i * walls_.size() + wi], law.secant_normal_stiffness(c, true), p_.radius[i]);
    }
  }
  return total;
}

double Simulation::kinetic_energy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < p_.size(); ++i)
    e += 0.5 * (p_.mass[i] * p_.velocity[i].squaredNorm() + p_.inertia[i] * p_.angular_velocity[i].squaredNorm());
  return e;
}

Vec3 Simulation::linear_momentum() const {
  Vec3 total = Vec3::Zero();
  for (std::size_t i = 0; i < p_.size(); ++i) total += p_.mass[i] * p_.velocity[i];
  return total;
}

Vec3 Simulation::angular_momentum() const {
  Vec3 total = Vec3::Zero();
  for (std::size_t i = 0; i < p_.size(); ++i)
    total += p_.mass[i] * p_.position[i].cross(p_.velocity[i]) + p_.inertia[i] * p_.angular_velocity[i];
  return total;
}

// ---- restart ----------------------------------------------------------------------------

namespace {

// The fields of each part of the state, one list for saving and restoring (state_archive.hpp).
template <class Io, class P> void particle_fields(const Io& io, P& p) {
  const std::string k = "simulation/particles/";
  io(k + "position", p.position);
  io(k + "velocity", p.velocity);
  io(k + "angular_velocity", p.angular_velocity);
  io(k + "force", p.force);
  io(k + "torque", p.torque);
  io(k + "radius", p.radius);
  io(k + "mass", p.mass);
  io(k + "inertia", p.inertia);
}

template <class Io, class B> void bond_fields(const Io& io, B& b) {
  const std::string k = "simulation/bonds/";
  io(k + "a", b.a);
  io(k + "b", b.b);
  io(k + "rest_length", b.rest_length);
  io(k + "normal_force", b.normal_force);
  io(k + "shear_force", b.shear_force);
  io(k + "twist_moment", b.twist_moment);
  io(k + "bending_moment", b.bending_moment);
  io(k + "tensile_strength", b.tensile_strength);
  io(k + "cohesion", b.cohesion);
  io(k + "status", b.status);
  io(k + "break_time", b.break_time);
  io(k + "strain_rate", b.strain_rate);
  io(k + "pair", b.pair);
  io(k + "acting", b.acting);
  io(k + "flat_joint/axis", b.flat_joint.axis);
  io(k + "flat_joint/bonded", b.flat_joint.bonded);
  io(k + "flat_joint/shear", b.flat_joint.shear);
  io(k + "flat_joint/initial", b.flat_joint.initial);
  io(k + "flat_joint/broken_tensile", b.flat_joint.broken_tensile);
  io(k + "flat_joint/broken_shear", b.flat_joint.broken_shear);
  io(k + "start", b.start);
  io(k + "b_start", b.b_start);
  io(k + "b_list", b.b_list);
  io(k + "slot_force_b", b.slot_force_b);
  io(k + "slot_torque_b", b.slot_torque_b);
  io(k + "initial_count", b.initial_count);
}

template <class Io, class W> void wall_fields(const Io& io, W& w) {
  const std::string k = "simulation/walls/";
  io(k + "point", w.point);
  io(k + "normal", w.normal);
  io(k + "velocity", w.velocity);
  io(k + "jaw_axis", w.jaw_axis);
  io(k + "jaw_radius", w.jaw_radius);
  io(k + "jaw_half_angle", w.jaw_half_angle);
}

// the walls as arrays of their fields (a wall is a few numbers; a run has one or two)
struct WallArrays {
  std::vector<Vec3> point, normal, velocity, jaw_axis;
  std::vector<double> jaw_radius, jaw_half_angle;
};

Particles particles_of(const StateArchive& a) {
  Particles p;
  particle_fields(StateReader{a}, p);
  const std::size_t n = p.radius.size();
  if (p.position.size() != n || p.velocity.size() != n || p.angular_velocity.size() != n || p.force.size() != n ||
      p.torque.size() != n || p.mass.size() != n || p.inertia.size() != n)
    throw InputError("checkpoint: the particle arrays disagree in length");
  return p;
}

Bonds bonds_of(const StateArchive& a, std::size_t particles) {
  Bonds b;
  bond_fields(StateReader{a}, b);
  const std::size_t m = b.a.size();
  bool ok = b.b.size() == m && b.rest_length.size() == m && b.normal_force.size() == m && b.shear_force.size() == m &&
            b.twist_moment.size() == m && b.bending_moment.size() == m && b.tensile_strength.size() == m &&
            b.cohesion.size() == m && b.status.size() == m && b.break_time.size() == m && b.strain_rate.size() == m &&
            b.pair.size() == m && b.start.size() == particles + 1 && b.b_start.size() == particles + 1 &&
            b.b_list.size() == m && b.slot_force_b.size() == m && b.slot_torque_b.size() == m;
  for (std::size_t i = 0; ok && i < m; ++i)
    ok = b.a[i] < b.b[i] && b.b[i] < particles && static_cast<std::uint8_t>(b.status[i]) <= 2;
  if (!ok)
    throw InputError("checkpoint: the bond arrays disagree in length, name particles that do not exist or hold an "
                     "unknown status");
  return b;
}

void save_walls(StateArchive& a, const std::vector<Wall>& walls) {
  WallArrays w;
  for (const auto& x : walls) {
    w.point.push_back(x.point);
    w.normal.push_back(x.normal);
    w.velocity.push_back(x.velocity);
    w.jaw_axis.push_back(x.jaw_axis);
    w.jaw_radius.push_back(x.jaw_radius);
    w.jaw_half_angle.push_back(x.jaw_half_angle);
  }
  wall_fields(StateWriter{a}, w);
}

std::vector<Wall> walls_of(const StateArchive& a) {
  WallArrays w;
  wall_fields(StateReader{a}, w);
  const std::size_t n = w.point.size();
  if (w.normal.size() != n || w.velocity.size() != n || w.jaw_axis.size() != n || w.jaw_radius.size() != n ||
      w.jaw_half_angle.size() != n)
    throw InputError("checkpoint: the wall arrays disagree in length");
  std::vector<Wall> walls(n);
  for (std::size_t i = 0; i < n; ++i) {
    walls[i].point = w.point[i];
    walls[i].normal = w.normal[i];
    walls[i].velocity = w.velocity[i];
    walls[i].jaw_axis = w.jaw_axis[i];
    walls[i].jaw_radius = w.jaw_radius[i];
    walls[i].jaw_half_angle = w.jaw_half_angle[i];
  }
  return walls;
}

template <class T> void require_size(const std::vector<T>& v, std::size_t n, const char* what) {
  if (v.size() != n) throw InputError(std::string("checkpoint: ") + what + " has the wrong length");
}

}  // namespace

template <class Io, class Self> void Simulation::state_fields(const Io& io, Self& s) {
  const std::string k = "simulation/";
  io(k + "step", s.step_);
  io(k + "time_step", s.dt_);
  io(k + "critical_time_step", s.critical_.critical);
  io(k + "critical_particle", s.critical_.particle);
  io(k + "critical_rotational", s.critical_.rotational);
  io(k + "bonds_broken", s.broken_);
  io(k + "runaway_speed", s.runaway_speed_);
  io(k + "wall_shear", s.wall_shear_);
  io(k + "wall_rolling", s.wall_rolling_);
  io(k + "wall_force", s.wall_force_);
  io(k + "wall_block_force", s.wall_block_force_);
  io(k + "loads/origin", s.load_origin_);
  io(k + "gravity", s.gravity_);
  io(k + "gravity_origin", s.gravity_origin_);
  io(k + "external_banked", s.external_banked_);
  const std::string e = "simulation/energy/";
  io(e + "tracked", s.track_energy_);
  io(e + "damp_force", s.damp_force_);
  io(e + "damp_torque", s.damp_torque_);
  io(e + "pair_damp_force_j", s.pair_damp_force_j_);
  io(e + "pair_damp_torque_j", s.pair_damp_torque_j_);
  io(e + "bond_damp_force", s.bond_damp_force_);
  io(e + "bond_damp_moment", s.bond_damp_moment_);
  io(e + "damp_power", s.damp_power_);
  io(e + "damped", s.damped_);
  io(e + "friction", s.friction_);
  io(e + "bond_broken", s.bond_broken_energy_);
  io(e + "bond_strain", s.bond_strain_);
  io(e + "contact_strain", s.contact_strain_);
  io(e + "wall_power", s.wall_power_);
  io(e + "wall_work", s.wall_work_);
  io(e + "initial", s.initial_energy_);
  const std::string d = "simulation/driven/";
  io(d + "group", s.driven_group_);
  io(d + "velocity", s.driven_velocity_);
  io(d + "particle_force", s.driven_particle_force_);
  io(d + "power", s.driven_power_);
}

void Simulation::save_state(StateArchive& a) const {
  particle_fields(StateWriter{a}, p_);
  bond_fields(StateWriter{a}, bonds_);
  save_walls(a, walls_);
  neighbours_.save_state(a, "simulation/neighbours/");
  state_fields(StateWriter{a}, *this);
  // the two fields that are not arrays of numbers: loads (particle, force) and the grips' members
  std::vector<Index> load_particle;
  std::vector<Vec3> load_force;
  for (const auto& [i, f] : loads_) {
    load_particle.push_back(i);
    load_force.push_back(f);
  }
  a.put("simulation/loads/particle", load_particle);
  a.put("simulation/loads/force", load_force);
  std::vector<Index> member_start{0}, members;
  for (const auto& g : driven_members_) {
    members.insert(members.end(), g.begin(), g.end());
    member_start.push_back(static_cast<Index>(members.size()));
  }
  a.put("simulation/driven/member_start", member_start);
  a.put("simulation/driven/members", members);
}

void Simulation::restore_state(const StateArchive& a) {
  p_ = particles_of(a);
  const std::size_t n = p_.size();
  bonds_ = bonds_of(a, n);
  walls_ = walls_of(a);
  neighbours_.restore_state(a, "simulation/neighbours/");
  require_size(neighbours_.start, n + 1, "the neighbour list");
  state_fields(StateReader{a}, *this);
  require_size(wall_shear_, n * walls_.size(), "simulation/wall_shear");
  require_size(wall_rolling_, n * walls_.size(), "simulation/wall_rolling");
  require_size(wall_force_, walls_.size(), "simulation/wall_force");
  std::vector<Index> load_particle;
  std::vector<Vec3> load_force;
  a.get("simulation/loads/particle", load_particle);
  a.get("simulation/loads/force", load_force);
  require_size(load_force, load_particle.size(), "simulation/loads/force");
  require_size(load_origin_, load_particle.size(), "simulation/loads/origin");
  loads_.clear();
  for (std::size_t l = 0; l < load_particle.size(); ++l) {
    if (load_particle[l] >= n) throw InputError("checkpoint: a load acts on a particle that does not exist");
    loads_.emplace_back(load_particle[l], load_force[l]);
  }
  if (track_energy_) {
    for (const auto* v : {&damp_power_, &damped_, &friction_, &bond_broken_energy_, &bond_strain_, &contact_strain_})
      require_size(*v, n, "simulation/energy");
    require_size(damp_force_, n, "simulation/energy/damp_force");
    require_size(damp_torque_, n, "simulation/energy/damp_torque");
    require_size(pair_damp_force_j_, neighbours_.pair_count(), "simulation/energy/pair_damp_force_j");
    require_size(pair_damp_torque_j_, neighbours_.pair_count(), "simulation/energy/pair_damp_torque_j");
    require_size(bond_damp_force_, bonds_.size(), "simulation/energy/bond_damp_force");
    require_size(bond_damp_moment_, bonds_.size(), "simulation/energy/bond_damp_moment");
  }
  std::vector<Index> member_start, members;
  a.get("simulation/driven/member_start", member_start);
  a.get("simulation/driven/members", members);
  if (member_start.empty() || member_start.size() != driven_velocity_.size() + 1 || member_start.back() != members.size())
    throw InputError("checkpoint: the driven groups disagree in length");
  driven_members_.clear();
  for (std::size_t g = 0; g + 1 < member_start.size(); ++g)
    driven_members_.emplace_back(members.begin() + member_start[g], members.begin() + member_start[g + 1]);
}

std::unique_ptr<Simulation> restore_simulation(const StateArchive& archive, const Material& material,
                                               const SimulationOptions& options) {
  Particles p = particles_of(archive);
  const std::size_t n = p.size();
  SimulationOptions o = options;
  // an automatic step here (never refused), replaced by the archive's own in restore_state: the
  // run goes on at its step, whatever the critical step of the partly broken specimen is now
  o.time_step = 0.0;
  o.track_energy = archive.scalar<std::uint8_t>("simulation/energy/tracked") != 0;
  auto sim = std::make_unique<Simulation>(std::move(p), bonds_of(archive, n), walls_of(archive), material, o);
  sim->restore_state(archive);
  return sim;
}

}  // namespace agglo
