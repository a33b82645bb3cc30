#pragma once
// Small builders shared by the tests.
#include <algorithm>
#include <cmath>
#include <variant>

#include <gtest/gtest.h>

#include "agglo/simulation.hpp"

namespace agglo::test {

// The alternatives of a std::variant as GoogleTest's type list: a typed test over a catalogue of
// laws (BondLaw, ContactLaw) runs for every entry.
template <class V>
struct AlternativesOf;
template <class... T>
struct AlternativesOf<std::variant<T...>> {
  using type = ::testing::Types<T...>;
};

inline Material elastic_linear(double modulus = 1e9, double density = 2500.0) {
  Material m;
  m.density = density;
  m.contact.model = ContactModel::linear;
  m.contact.effective_modulus = modulus;
  m.contact.stiffness_ratio = 2.0;
  m.contact.friction = 0.5;
  m.bond.effective_modulus = modulus;
  m.bond.stiffness_ratio = 2.0;
  m.bond.tensile_strength = 1e15;  // unbreakable unless a test says otherwise
  m.bond.cohesion = 1e15;
  m.bond.installation_gap = 1e-6;
  m.damping = {};
  return m;
}

inline Material hertz(double e, double nu, double density) {
  Material m = elastic_linear();
  m.density = density;
  m.contact.model = ContactModel::hertz_mindlin;
  m.contact.youngs_modulus = e;
  m.contact.poisson_ratio = nu;
  m.contact.restitution = 1.0;
  return m;
}

// The published PFC3D coal set (configs/materials/coal_published.toml: linear contacts, zeta
// 0.75, mu 0.3, bonds of 7.9 / 3.95 MPa), spelled out so that new defaults do not move the tests.
inline Material published_coal() {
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
  m.bond.installation_gap = 1e-4;
  m.damping.viscous_ratio = 0.75;
  return m;
}

inline std::vector<Wall> floor_wall() { return {Wall{Vec3::Zero(), Vec3::UnitZ(), Vec3::Zero()}}; }

// One sphere on the floor at its equilibrium overlap under gravity g (linear contact: k_n
// delta = m g, k_n = pi R E_c at a wall), moving at `velocity`.
inline Particles sphere_on_floor(const Material& m, double radius, double g, const Vec3& velocity) {
  const double mass = 4.0 / 3.0 * M_PI * m.density * radius * radius * radius;
  const double overlap = mass * g / (M_PI * radius * m.contact.effective_modulus);
  Particles p;
  p.add({0, 0, radius - overlap}, radius, m.density, velocity);
  return p;
}

// Lifts (or lowers) `p` so its lowest surface is 10 um above the floor, every particle moving at `velocity`.
inline void place_above_floor(Particles& p, const Vec3& velocity) {
  double lowest = 1e9;
  for (std::size_t i = 0; i < p.size(); ++i) lowest = std::min(lowest, p.position[i].z() - p.radius[i]);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.position[i].z() += 1e-5 - lowest;
    p.velocity[i] = velocity;
  }
}

// Contact duration and peak force of a sphere dropped on the floor at `speed`.
struct ImpactRecord {
  double peak_force = 0.0;
  double contact_time = 0.0;
  double rebound_speed = 0.0;
};

inline ImpactRecord drop_on_wall(const Material& m, double radius, double speed, double dt) {
  Particles p;
  p.add({0, 0, radius + 1e-9}, radius, m.density, {0, 0, -speed});
  SimulationOptions o;
  o.time_step = dt;
  o.impact_speed = speed;
  Simulation sim(std::move(p), Bonds{}, floor_wall(), m, o);
  ImpactRecord r;
  std::uint64_t in_contact_steps = 0;
  bool touched = false;
  for (int s = 0; s < 10'000'000; ++s) {
    sim.step();
    const double f = sim.wall_force(0);
    if (f > 0.0) {
      touched = true;
      ++in_contact_steps;
      r.peak_force = std::max(r.peak_force, f);
    } else if (touched) {
      break;
    }
  }
  r.contact_time = static_cast<double>(in_contact_steps) * dt;
  r.rebound_speed = sim.particles().velocity[0].z();
  return r;
}

}  // namespace agglo::test

#include "agglo/lattice.hpp"
#include "agglo/strength.hpp"

namespace agglo::test {

// Pseudo-random in [-1, 1) from a key (no global state).
inline double signed_unit(std::uint64_t key) { return 2.0 * uniform_open01(key) - 1.0; }

// Random velocities and spins of magnitude about `speed` (and speed / R).
inline void shake(Particles& p, double speed, std::uint64_t seed) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      p.velocity[i][c] = speed * signed_unit(seed + 6 * i + c);
      p.angular_velocity[i][c] = speed / p.radius[i] * signed_unit(seed + 6 * i + 3 + c);
    }
  }
}

}  // namespace agglo::test
