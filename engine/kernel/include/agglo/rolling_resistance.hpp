#pragma once
// Rolling resistance at unbonded contacts: the elastic-plastic spring of Ai, Chen, Rotter &
// Ooi 2011 (Powder Technology 206, 269-282, "Assessment of rolling resistance models in
// discrete element simulations", model type C without its dashpot; after Iwashita & Oda 1998).
// A relative rotation of the two surfaces about an axis in the contact plane loads a spring
//   k_r = 2.25 k_n mu_r^2 R*^2        (Ai et al. 2011, eq. 27; R* = R_a R_b / (R_a + R_b), R at a wall)
// whose moment is capped at the full-mobilisation moment
//   |M_r| <= mu_r R* F_n              (Ai et al. 2011, eq. 25; F_n the compressive normal force).
// Ding & Zhang 2014 (Int. J. Rock Mech. Min. Sci. 69, 111-119) add this resistance to the
// parallel-bond model, acting once a bond has broken, to raise the simulated ratio of UCS to
// tensile strength toward that of rock: the grains of a cracked specimen interlock instead of
// rolling freely. Twist (rotation about the normal) is not resisted.
#include <algorithm>
#include <cmath>

#include "agglo/coulomb_slip.hpp"
#include "agglo/types.hpp"

namespace agglo {

struct RollingResistanceLaw {
  double coefficient = 0.0;  // mu_r

  [[nodiscard]] bool active() const { return coefficient > 0.0; }

  [[nodiscard]] double stiffness(double normal_stiffness, double radius_eff) const {
    return 2.25 * normal_stiffness * coefficient * coefficient * radius_eff * radius_eff;
  }

  // Elastic energy of the spring holding `moment`: |M_r|^2 / (2 k_r); 0 for k_r = 0.
  [[nodiscard]] double energy(const Vec3& moment, double normal_stiffness, double radius_eff) const {
    const double kr = stiffness(normal_stiffness, radius_eff);
    return kr > 0.0 ? 0.5 * moment.squaredNorm() / kr : 0.0;
  }

  // Updates `moment` (the rolling moment acting on a, history of the contact) with the
  // increment of the relative rotation `dtheta` = (omega_a - omega_b) dt, for the unit normal n
  // (a to b), the normal stiffness k_n and the elastic compressive normal force f_n >= 0; the
  // history must already be rotated with the contact plane. Returns the moment on a (b gets
  // minus it). With `dissipated`, adds the energy lost in rolling slip this step (coulomb_slip.hpp:
  // the spring takes -1/2 (M_prev + M_new) . dtheta_roll and stores |M|^2 / (2 k_r)).
  Vec3 update(Vec3& moment, const Vec3& n, const Vec3& dtheta, double normal_stiffness, double radius_eff,
              double normal_force, double* dissipated = nullptr) const {
    const Vec3 previous = moment;
    const Vec3 rolling = dtheta - dtheta.dot(n) * n;
    const double kr = stiffness(normal_stiffness, radius_eff);
    moment -= kr * rolling;
    moment -= moment.dot(n) * n;
    const double limit = coefficient * radius_eff * std::max(0.0, normal_force);
    const double lost = cap_with_slip(moment, previous, limit, kr);
    if (dissipated) *dissipated += lost;
    return moment;
  }
};

}  // namespace agglo
