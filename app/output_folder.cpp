#include "output_folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "agglo/types.hpp"

namespace agglo {

namespace fs = std::filesystem;

const std::vector<std::string>& run_outputs() {
  static const std::vector<std::string> names = {
      "summary.json", "case.resolved.toml", "series.h5",  "particles.pvd", "bonds.pvd", "frames",
      "images",       "figures",            "fragments.csv", "fragments_series.csv", "fragments_history.csv", "size_distribution.csv", "stress_strain.csv", "impacts", "impacts.csv", "checkpoints",
      // the tables' unit sidecars (csv_units.hpp)
      "fragments.units.json", "fragments_series.units.json", "fragments_history.units.json",
      "size_distribution.units.json", "stress_strain.units.json", "impacts.units.json"};
  return names;
}

OutputFolder::OutputFolder(const std::string& dir, const std::vector<std::string>& outputs, bool overwrite,
                           const std::string& option, bool shared) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw InputError(option + " " + dir + ": cannot create the output folder (" +
                     (ec ? ec.message() : std::string("a file of that name exists")) + ")");
  const std::string lock = (fs::path(dir) / ".agglo.lock").string();
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0)
    throw InputError(option + " " + dir + ": the output folder is not writable (" + std::strerror(errno) + ")");
  if (::flock(lock_fd_, (shared ? LOCK_SH : LOCK_EX) | LOCK_NB) != 0) {
    std::ifstream in(lock);
    std::string pid;
    std::getline(in, pid);
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw InputError(option + " " + dir + ": the output folder is in use by another agglo run" +
                     (pid.empty() ? std::string() : " (pid " + pid + ")") + "; wait for it or choose another folder");
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  // (a shared holder leaves the pid of whoever wrote it: several hold the folder at once)
  if (!shared && (::ftruncate(lock_fd_, 0) != 0 || ::write(lock_fd_, pid.data(), pid.size()) < 0)) {
    // the lock holds without the pid; the pid only names the holder in the message above
  }
  std::vector<fs::path> earlier;
  for (const auto& name : outputs) {
    const fs::path p = fs::path(dir) / name;
    if (fs::exists(fs::symlink_status(p))) earlier.push_back(p);
  }
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.ends_with(".tmp")) earlier.push_back(entry.path());
  }
  if (earlier.empty()) return;
  if (!overwrite) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw InputError(option + " " + dir + ": the folder holds an earlier run (" + earlier.front().filename().string() +
                     (earlier.size() > 1 ? " and " + std::to_string(earlier.size() - 1) + " more" : std::string()) +
                     "); choose an empty folder, or pass --overwrite to remove the earlier run's files first");
  }
  for (const auto& p : earlier) {
    fs::remove_all(p, ec);
    if (ec) throw InputError(option + " " + dir + ": cannot remove " + p.string() + " (" + ec.message() + ")");
  }
}

OutputFolder::~OutputFolder() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // closing releases the lock
}

}  // namespace agglo
