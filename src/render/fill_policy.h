// How the renderer writes the long runs of its plain tiles (background, unlit covers) into
// a frame beyond the caches: streamed (non-temporal stores, which never read a line) or
// with ordinary vector stores (which read each line first). Either is the same bytes; which
// is faster is the machine's to say, and on virtual machines it can change from one phase
// to the next (BM_FrameOverFloor's stream_ms and plain_ms). So the renderer times
// its runs and writes the way that has been faster, trying the other now and then.
//
// It decides per window of kWindowBytes, never per run: every run of a window is written
// one way, and the window's time over its bytes is that way's sample. Runs of one way timed
// among runs of the other mislead, and mixing them costs: ordinary stores leave their lines
// dirty in the caches, written back during the runs after them, so a run of them among
// streamed ones is timed without its own write-back and the streamed runs after it with it;
// and their reads (a line is read before it is written) among streamed writes slow all of
// them (BM_WriteFloorMixed: a frame's bands streamed but one in 16 with ordinary stores is
// about as slow as all of them ordinary). A window hundreds of megabytes long holds that
// carry-over to a small part of its time. Windows 0 and 1 stream; window 2 tries ordinary
// stores (so a single frame of up to ~512 MB of such runs is all streamed), and from then on
// each window takes the faster way but every kTryEvery-th (kTryEveryFar-th where the two are
// far apart), which takes the other.
//
// A way's speed is the best of its last kSamples windows, not their mean: what slows a
// window is mostly not its way (the write-backs a phase of ordinary stores left in the
// caches, the VM), and a mean that a slow streamed window or two had raised would hand most
// fills to ordinary stores at up to twice the time (tools/floor_ratio.py). And ordinary
// stores win only by more than kOrdinaryMargin: their window after streamed ones (every try
// of them) leaves its last lines' write-backs, up to the caches' size, to the window after
// it, so it times faster than they are.
//
// A policy is a value its owner passes to the renders it serves (RenderRows), so its
// windows span the frames it is kept across (a batch, a benchmark); a lock a run (a run is
// rows of a band, megabytes in a big frame).
#pragma once

#include <cstdint>
#include <mutex>

namespace ell {

class FillPolicy {
 public:
  static constexpr std::uint64_t kWindowBytes = std::uint64_t(256) << 20;
  static constexpr std::uint64_t kFirstTry = 2;  // the first window of ordinary stores
  static constexpr std::uint64_t kTryEvery = 16;
  // Where the slower way's best is more than kFarRatio times the faster's, a try costs most
  // and says least: one window in kTryEveryFar.
  // PERF: tools/floor_ratio.py (fills_ms, streamed_share)
  static constexpr double kFarRatio = 1.5;
  static constexpr std::uint64_t kTryEveryFar = 64;
  static constexpr int kSamples = 4;                // windows a way's speed is the best of
  static constexpr double kOrdinaryMargin = 0.85;  // ordinary stores' time must be below
                                                   // this times the streamed time

  explicit FillPolicy(std::uint64_t window_bytes = kWindowBytes) : window_bytes_(window_bytes) {}

  // Whether to stream the next run: the current window's way.
  bool Stream() const;
  // A run's bytes and nanoseconds, written as Stream() said (`streamed`).
  void Record(bool streamed, std::uint64_t bytes, std::int64_t ns);

  // Bytes written each way so far.
  std::uint64_t streamed_bytes() const;
  std::uint64_t plain_bytes() const;
  // Windows closed so far.
  std::uint64_t windows() const;

 private:
  const std::uint64_t window_bytes_;
  bool stream_ = true;  // the current window's way
  // The current window's runs of its own way (a run begun in the window before, of the
  // other way, counts only in bytes_).
  std::uint64_t window_filled_ = 0;
  std::int64_t window_ns_ = 0;
  std::uint64_t windows_ = 0;
  // Per way (0 ordinary stores, 1 streamed): nanoseconds a byte of its last kSamples
  // windows (a ring, written at samples_ % kSamples), and their best (samples_ > 0).
  double ns_per_byte_[2][kSamples] = {};
  std::uint64_t samples_[2] = {0, 0};
  double Best(int way) const;
  std::uint64_t bytes_[2] = {0, 0};
  mutable std::mutex mutex_;
};

}  // namespace ell
