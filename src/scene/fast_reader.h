// A hand-written reader for the class format (a top-level array of ellipsoid objects), for
// million-ellipsoid files, where nlohmann's DOM costs seconds and gigabytes. It accepts
// only plain, valid input -- ASCII keys without escapes, each of the ten keys once, numbers,
// arrays of three numbers, every value in range -- and says no to anything else, so the
// caller can fall back to the reader that explains what is wrong. Numbers convert exactly as
// nlohmann converts them (integers through int64/uint64, the rest correctly rounded).
#pragma once

#include <cstddef>

#include "src/scene/scene.h"

namespace ell {

// Parses [begin, end) as a class-format scene into `out`, splitting the work over
// `threads` (>= 1) at element boundaries. Returns false, with `out` unspecified, for
// anything it does not accept.
bool ReadClassFormatFast(const char* begin, const char* end, Ellipsoids& out, int threads);

}  // namespace ell
