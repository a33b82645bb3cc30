#include "agglo/particles.hpp"

namespace agglo {

void Particles::add(const Vec3& x, double r, double density, const Vec3& v, const Vec3& w) {
  const double m = 4.0 / 3.0 * pi * density * r * r * r;
  position.push_back(x);
  velocity.push_back(v);
  angular_velocity.push_back(w);
  force.push_back(Vec3::Zero());
  torque.push_back(Vec3::Zero());
  radius.push_back(r);
  mass.push_back(m);
  inertia.push_back(0.4 * m * r * r);
}

}  // namespace agglo
