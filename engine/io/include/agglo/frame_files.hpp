#pragma once
// The per-frame files of a run (frames/particles_NNNNNN.vtu, images/frame_NNNNNN.png) when a run
// is continued from a checkpoint: the new folder must hold the whole run from t = 0, and a folder
// continued in place must not keep the files a stopped run wrote after its checkpoint.
#include <cstddef>
#include <string>

namespace agglo {

// The files `subfolder`/`prefix`NNNNNN`suffix` of frames 0 .. frames - 1 copied from `from_dir`
// into `to_dir` (those missing there skipped); when the two are the same folder, the files of
// frames >= `frames` removed instead. Throws OutputError naming the file when a copy fails.
void adopt_frame_files(const std::string& from_dir, const std::string& to_dir, const std::string& subfolder,
                       const std::string& prefix, const std::string& suffix, std::size_t frames);

// Whether two paths name the same folder (both existing).
bool same_folder(const std::string& a, const std::string& b);

}  // namespace agglo
