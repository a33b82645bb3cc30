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
// Where the best fit is that limit itself (the line t10 = A b Ecs), A and b are NaN, their other
// bounds and A b still given; at the plateau's limit, b and A b are NaN.
struct JkFit {
  std::size_t n = 0;           // points used (finite, Ecs > 0)
  double A, b, Ab;             // %, t/kWh, % t/kWh
  double A_low, A_high, b_low, b_high, Ab_low, Ab_high;
  double residual_std;         // %, sqrt(S_min / (n - 2))
  bool identifiable = false;   // A and b are both bounded on both sides
};
// Needs three points at two energies or more, and some t10 above 0; otherwise every value is NaN.
JkFit fit_jk_drop_weight(const std::vector<double>& ecs, const std::vector<double>& t10);

// The Vogel & Peukert (2003, 2004) breakage probability S = 1 - exp(-f_Mat x k (W - W_min)) of a
// lump of size x after k impacts at the mass-specific kinetic energy W = v^2 / 2 (J/kg), 0 where
// W <= W_min; W_min scales as 1 / x, so x W_min is the material's constant beside f_Mat. Each
// trial is one lump after k impacts, broken or not (issue 19: its largest fragment holds less
// than 80 % of the original mass).
struct BreakageTrial {
  double size;    // m, x
  double energy;  // J/kg, W = v^2 / 2
  double impacts; // k
  bool broken;
};
// Maximum likelihood over the trials (binomial), with 95 % profile-likelihood intervals (the
// values whose best log-likelihood over the other parameter lies within chi^2_{1, 0.95} / 2 =
// 1.92 of the maximum). x W_min is at least 0 and below the smallest x W of a broken trial (where
// S would be 0). A bound is NaN where the data do not bound it: no trial left unbroken above
// the threshold leaves f_Mat unbounded above, and so on; `identifiable` when all four are bounded.
struct VogelPeukertFit {
  std::size_t trials = 0, broken = 0;
  double f_mat, f_mat_low, f_mat_high;          // kg / (J m)
  double x_w_min, x_w_min_low, x_w_min_high;    // J m / kg
  double log_likelihood;
  bool identifiable = false;
};
VogelPeukertFit fit_vogel_peukert(const std::vector<BreakageTrial>& trials);

}  // namespace agglo
