#include "movie.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "process.hpp"

namespace fs = std::filesystem;

namespace agglo {

bool make_movie(const std::string& images_dir, const std::string& movie_path, double frames_per_second,
                std::string* why) {
  // find ffmpeg on PATH ourselves: posix_spawnp would too, but we want a clear "not installed"
  std::string ffmpeg;
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  for (std::size_t start = 0; start <= dirs.size();) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(start, end - start)) / "ffmpeg";
    if (access(candidate.c_str(), X_OK) == 0) {
      ffmpeg = candidate.string();
      break;
    }
    start = end + 1;
  }
  if (ffmpeg.empty()) {
    if (why) *why = "ffmpeg is not installed (Debian package ffmpeg)";
    return false;
  }
  const std::string tmp = movie_path + ".tmp.mp4";
  char rate[32];
  std::snprintf(rate, sizeof rate, "%g", frames_per_second);
  const std::string pattern = (fs::path(images_dir) / "frame_*.png").string();
  const std::vector<std::string> args = {ffmpeg, "-y", "-loglevel", "error", "-framerate", rate, "-pattern_type", "glob",
                                         "-i", pattern, "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
                                         "-c:v", "libx264", tmp};
  const int code = run_process(args);
  if (code < 0) {
    if (why) *why = "could not start (or wait for) " + ffmpeg;
    return false;
  }
  if (code != 0 || !fs::exists(tmp)) {
    std::error_code ec;
    fs::remove(tmp, ec);
    if (why) *why = "ffmpeg failed on " + pattern;
    return false;
  }
  fs::rename(tmp, movie_path);
  return true;
}

}  // namespace agglo
