#pragma once
// Checkpoint files: a run's StateArchive (state_archive.hpp) in one HDF5 file, each array a
// dataset at its own path (/simulation/particles/position, /fragments/labels, ...; deflated), with
// string attributes on the root group that say what made it (version, commit, config hash, step,
// time). Written under a temporary name and renamed, so a checkpoint on disk is always whole.
#include <map>
#include <string>
#include <vector>

#include "agglo/state_archive.hpp"

namespace agglo {

struct Checkpoint {
  StateArchive archive;
  std::map<std::string, std::string> attributes;
};

// Throws OutputError naming the file and the system's reason when a write fails; nothing is left
// under `path` then (the temporary is removed).
void write_checkpoint(const std::string& path, const StateArchive& archive,
                      const std::vector<std::pair<std::string, std::string>>& attributes);

// Throws InputError naming the file when it is not a readable checkpoint.
Checkpoint read_checkpoint(const std::string& path);
// Its root attributes alone (what made it), without reading the arrays.
std::map<std::string, std::string> read_checkpoint_attributes(const std::string& path);

}  // namespace agglo
