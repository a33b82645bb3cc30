#pragma once
// A run owns its output folder: it holds a lock on DIR/.agglo.lock for as long as it runs (a
// second run into the same folder is refused), and it never writes beside an earlier run's
// files (refused, or, with overwrite, those files are removed first), so every file in a
// finished folder belongs to the run that finished there.
#include <string>
#include <vector>

namespace agglo {

class OutputFolder {
 public:
  // Creates `dir` if needed and locks it. `outputs` are the names (files or folders) this kind
  // of run writes; when any is present, the folder holds an earlier run: refused with an
  // InputError unless `overwrite`, which removes them. Every failure is an InputError naming the
  // folder and the reason (the CLI exits 2).
  // `shared`: a lock that other shared holders may hold too, but no exclusive one (the shards of
  // a campaign run side by side in its folder; a whole campaign excludes them, and they it).
  OutputFolder(const std::string& dir, const std::vector<std::string>& outputs, bool overwrite,
               const std::string& option = "--out", bool shared = false);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

 private:
  int lock_fd_ = -1;
};

// What `agglo run` writes into its folder (impact and laboratory cases).
const std::vector<std::string>& run_outputs();

}  // namespace agglo
