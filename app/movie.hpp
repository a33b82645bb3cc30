#pragma once
// Movies of a case's images: ffmpeg as a child process, which is the CLI's business (the render
// room makes images and starts no program).
#include <string>

namespace agglo {

// An MP4 of images/frame_*.png with ffmpeg when it is installed (run without a shell).
// Returns false, with the reason in `why`, when there is no ffmpeg or it failed.
bool make_movie(const std::string& images_dir, const std::string& movie_path, double frames_per_second,
                std::string* why);

}  // namespace agglo
