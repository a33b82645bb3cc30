#pragma once
// The error of an output that could not be written (disk full, a file-size limit, an I/O error).
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace agglo {

// Writing an output failed: the message names the file and the system's reason. The CLI exits 5;
// what was written before stays readable.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws OutputError "WHAT PATH: <strerror(errno)>", errno read first, before anything resets it.
[[noreturn]] inline void throw_io_error(const std::string& what, const std::string& path) {
  const int code = errno;
  throw OutputError(what + " " + path + ": " + (code != 0 ? std::strerror(code) : "I/O error"));
}

}  // namespace agglo
