// How the renderer writes the long runs of its plain tiles (background, unlit covers) into
// a frame beyond the caches: streamed (non-temporal stores, which never read a line) or
// with ordinary vector stores (which read each line first). Either is the same bytes; which
// is faster is the machine's to say, and on this project's VM it changes from one phase to
// the next (BM_FrameOverFloor's stream_ms and plain_ms: ordinary stores from 0.72 to 1.8
// times the streamed time, docs/benchmarks/latest.md). So the renderer times its runs and
// writes the next one the way that has been faster, trying the other now and then: two of
// each first, then one in kTryEvery. One policy serves a frame's threads (a lock a run: a
// run is rows of a band, 1.5 MB at 16384²) and its bands when it is streamed.
#pragma once

#include <cstdint>
#include <mutex>

namespace ell {

class FillPolicy {
 public:
  // Whether to stream the next run.
  bool Stream();
  // A run's bytes and nanoseconds, written as Stream() said (`streamed`).
  void Record(bool streamed, std::uint64_t bytes, std::int64_t ns);

  // Bytes written each way so far.
  std::uint64_t streamed_bytes() const;
  std::uint64_t plain_bytes() const;

  static constexpr int kProbes = 2;
  static constexpr std::uint64_t kTryEvery = 16;

 private:
  // Per way (0 ordinary stores, 1 streamed): nanoseconds a byte, a moving average that
  // follows the machine within a few runs (each new run a quarter of it).
  double ns_per_byte_[2] = {0.0, 0.0};
  int samples_[2] = {0, 0};
  std::uint64_t bytes_[2] = {0, 0};
  std::uint64_t calls_ = 0;
  mutable std::mutex mutex_;
};

}  // namespace ell
