#pragma once
// The Coulomb cap of an incremental elastic history (a shear force or a rolling moment) and the
// energy it loses, shared by the laws that slip (rolling_resistance.hpp, flat_joint.hpp; the
// contacts' shear spring in contact_law.hpp does the same inline with its dashpot).
#include <cmath>

#include "agglo/types.hpp"

namespace agglo {

// Caps `force` (the trial history after this step's increment, which started from `previous`)
// at |force| <= limit and returns the energy lost: the spring took 1/2 (F_prev + F_new) . du and
// stores |F|^2 / (2 k), so with F_new = lambda F_trial
//   D = (1 - lambda) F_trial . (F_prev + F_new) / (2 k),   0 while it sticks (or for k = 0).
inline double cap_with_slip(Vec3& force, const Vec3& previous, double limit, double stiffness) {
  const double f2 = force.squaredNorm();
  if (!(f2 > limit * limit)) return 0.0;
  const double lambda = limit / std::sqrt(f2);
  const Vec3 trial = force;
  force *= lambda;
  return stiffness > 0.0 ? (1.0 - lambda) * trial.dot(previous + force) / (2.0 * stiffness) : 0.0;
}

}  // namespace agglo
