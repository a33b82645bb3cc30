#pragma once
// Measured data for `agglo validate`: a CSV file, one row per measurement (format in
// docs/validation.md). Each row holds the conditions of the test and the measured quantities;
// rows with equal conditions are repeats of one condition.
#include <map>
#include <string>
#include <vector>

namespace agglo {

// The quantities a measurement may hold, with the summary.json field of the simulation that
// answers it.
struct QuantityInfo {
  std::string column;       // CSV column
  std::string summary_key;  // summary.json field of `agglo run`
  std::string unit;
  std::string test;         // the test kinds that produce it, | between alternatives: uniaxial, brazilian, tension, impact
  // Compared by its difference (fractions, a 0/1 outcome), not by ln(measured / simulated): a
  // quantity compared by its log ratio must be measured > 0.
  bool absolute = false;
  double max = 1e300;       // largest measured value that is physical (1 for fractions, 0.5 for nu)
};
const std::vector<QuantityInfo>& measured_quantities();
// Whether a test of kind `test` produces q.
bool measured_by(const QuantityInfo& q, const std::string& test);
const QuantityInfo* find_quantity(const std::string& column);

struct Conditions {
  std::string test;          // uniaxial | brazilian | impact
  std::string shape;         // "" = the base case's
  std::string mode;          // impact mode, "" = the base case's
  double velocity = 0.0;     // m/s (impact), 0 = the base case's
  double size = 0.0;         // m: cylinder or disc diameter, or equivalent diameter (impact); 0 = base
  double strain_rate = 0.0;  // 1/s (lab tests), 0 = the base case's
  [[nodiscard]] std::string key() const;  // a readable id, equal for equal conditions
  bool operator<(const Conditions& o) const { return key() < o.key(); }
};

struct Measurement {
  Conditions conditions;
  long repeat = 0;
  int line = 0;                           // line in the file
  std::map<std::string, double> values;   // quantity column -> value (SI); missing = not measured
};

struct MeasurementSet {
  std::string file;
  std::vector<Measurement> rows;
  std::vector<std::string> quantities;  // columns present, in file order
};

// Reads and checks a measurement file; throws InputError "FILE:LINE:COLUMN: what" for any
// departure from the format (unknown column, missing test column, a value that is not a
// number, an unknown test kind, a quantity the row's test does not produce, a negative size).
MeasurementSet read_measurements(const std::string& path);
MeasurementSet parse_measurements(const std::string& text, const std::string& name);

// One condition: its repeats grouped.
struct ConditionGroup {
  Conditions conditions;
  std::vector<const Measurement*> rows;
  // per quantity: the measured values of the repeats
  std::map<std::string, std::vector<double>> values;
};
std::vector<ConditionGroup> group_conditions(const MeasurementSet& m);

}  // namespace agglo
