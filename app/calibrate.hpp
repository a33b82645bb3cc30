#pragma once
#include <iosfwd>
#include <string>

namespace agglo {

// `agglo calibrate`: reads the cases, calibrates, runs the Brazilian case with the result and
// writes material.toml, calibration.json, iterations.csv and the final stress-strain records
// into the calibration folder (`out_override` replaces [calibration] out). Returns 0.
int run_calibration(const std::string& path, const std::string& out_override, std::ostream& log);

}  // namespace agglo
