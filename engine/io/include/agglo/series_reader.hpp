#pragma once
// Reads a dataset of /series back from series.h5 (reports and figures after a run).
#include <string>
#include <vector>

namespace agglo {

// The values of /series/<name>; throws InputError naming the file and dataset when either is
// missing or the dataset is not a 1-D array of numbers.
std::vector<double> read_series(const std::string& path, const std::string& name);

}  // namespace agglo
