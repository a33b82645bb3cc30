#pragma once
// Where an output came from: the build (version, git commit, build type) and the run (the full
// command line, the start time, the host, the thread count). Every output records it, so a
// file found later says what made it (summary.json, series.h5, case.resolved.toml, campaign
// and validation reports).
#include <cstdint>
#include <string>
#include <vector>

#include "agglo/json.hpp"

namespace agglo {

struct Provenance {
  std::string version, commit, build_type;
  std::string date;          // start of the process, UTC, ISO 8601 (2026-12-17T13:45:00Z)
  std::string host;
  int threads = 1;           // OpenMP threads of the process
};

// Records argv for every later provenance(); main() calls it first.
void set_command_line(int argc, const char* const* argv);
const Provenance& provenance();

// "agglo 0.1.0 (commit 1234abcd5678, Release)"
std::string version_line();
// The provenance as a JSON object (summary.json's "provenance").
JsonObject provenance_json();
// The provenance as TOML comment lines ("# agglo ...\n# command: ...\n..."), for file headers.
std::string provenance_comment();
// The process's peak resident memory so far, in bytes (getrusage's ru_maxrss; 0 where unknown):
// summary.json's peak_rss_bytes, the memory a run needed (in process, the whole process's).
std::uint64_t peak_rss_bytes();
// (key, value) pairs, for HDF5 root attributes.
std::vector<std::pair<std::string, std::string>> provenance_attributes();

}  // namespace agglo
