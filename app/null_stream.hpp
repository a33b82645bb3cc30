#pragma once
// A stream buffer that drops what it is given: the info lines of a quiet run (-q), the logs of the
// calibration's in-process impact runs (one stream each: a stream's state is not shared between threads).
#include <streambuf>

namespace agglo {

struct NullBuffer final : std::streambuf {
  int overflow(int c) override { return c; }
};

}  // namespace agglo
