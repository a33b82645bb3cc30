#pragma once
// The breakage parameters comminution models take (issue 19): the JK drop-weight relation
// t10 = A (1 - exp(-b Ecs)) (Napier-Munn, Morrell, Morrison & Kojovic 1996, eq. 4.6), with t10
// and A in percent and Ecs the mass-specific impact energy in kWh/t (v^2 / 2 in J/kg over 3,600).
#include <cstddef>
#include <vector>

namespace agglo {

// kWh/t of an impact at `velocity` (m/s): v^2 / 2 J/kg, 1 kWh/t = 3,600 J/kg.
double specific_impact_energy_kwh_per_t(double velocity);

// Least squares over the points (Ecs in kWh/t, t10 in percent) and 95 % profile-likelihood
// intervals: the values of a parameter whose best fit over the other keeps the residual sum of
// squares below S_min (1 + t^2_{0.975, n-2} / (n - 2)) (Bates & Watts 1988, sec. 6.1; for a
// linear model this is the t interval). A bound is NaN (null in JSON) where the data do not bound
// it: with t10 far below its plateau only the initial slope A b is identifiable, and A (above) and
// b (below) run off to infinity along the ridge A b = const; the fit says so (`identifiable`).
struct JkFit {
  std::size_t n = 0;           // points used (finite, Ecs > 0)
  double A, b, Ab;             // %, t/kWh, % t/kWh
  double A_low, A_high, b_low, b_high, Ab_low, Ab_high;
  double residual_std;         // %, sqrt(S_min / (n - 2))
  bool identifiable = false;   // A and b are both bounded on both sides
};
// Needs three points at two energies or more, and some t10 above 0; otherwise every value is NaN.
JkFit fit_jk_drop_weight(const std::vector<double>& ecs, const std::vector<double>& t10);

}  // namespace agglo
