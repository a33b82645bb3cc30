#include "agglo/frame_files.hpp"

#include <cerrno>
#include <cstdlib>
#include <filesystem>

#include "agglo/output_error.hpp"

namespace agglo {

namespace fs = std::filesystem;

bool same_folder(const std::string& a, const std::string& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

void adopt_frame_files(const std::string& from_dir, const std::string& to_dir, const std::string& subfolder,
                       const std::string& prefix, const std::string& suffix, std::size_t frames) {
  const fs::path from = fs::path(from_dir) / subfolder, to = fs::path(to_dir) / subfolder;
  std::error_code ec;
  if (!fs::is_directory(from, ec)) return;
  // the frame number of a file named prefix + digits + suffix, or -1
  auto number = [&](const std::string& name) -> long long {
    if (name.size() <= prefix.size() + suffix.size() || name.rfind(prefix, 0) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
      return -1;
    const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (digits.find_first_not_of("0123456789") != std::string::npos) return -1;
    return std::atoll(digits.c_str());
  };
  if (same_folder(from_dir, to_dir)) {
    for (const auto& entry : fs::directory_iterator(from)) {
      const long long k = number(entry.path().filename().string());
      if (k >= 0 && static_cast<std::size_t>(k) >= frames) fs::remove(entry.path(), ec);
    }
    return;
  }
  fs::create_directories(to);
  for (const auto& entry : fs::directory_iterator(from)) {
    const long long k = number(entry.path().filename().string());
    if (k < 0 || static_cast<std::size_t>(k) >= frames) continue;
    errno = 0;
    fs::copy_file(entry.path(), to / entry.path().filename(), fs::copy_options::overwrite_existing, ec);
    if (ec) {
      errno = ec.value();
      throw_io_error("cannot copy the frame file", entry.path().string() + " to " + to.string());
    }
  }
}

}  // namespace agglo
