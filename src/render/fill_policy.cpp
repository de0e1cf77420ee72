#include "src/render/fill_policy.h"

namespace ell {

FillPolicy& FillPolicy::Shared() {
  static FillPolicy policy;
  return policy;
}

bool FillPolicy::Stream() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return stream_;
}

void FillPolicy::Record(bool streamed, std::uint64_t bytes, std::int64_t ns) {
  if (bytes == 0) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  bytes_[streamed ? 1 : 0] += bytes;
  if (streamed != stream_) return;  // begun under the window before
  window_filled_ += bytes;
  window_ns_ += ns > 0 ? ns : 0;
  if (window_filled_ < window_bytes_) return;
  // The window is closed: its rate is its way's sample, and the next window's way follows.
  const int k = stream_ ? 1 : 0;
  const double rate = double(window_ns_) / double(window_filled_);
  ns_per_byte_[k] = ns_per_byte_[k] < 0.0 ? rate : 0.5 * (ns_per_byte_[k] + rate);
  window_filled_ = 0, window_ns_ = 0;
  ++windows_;
  if (windows_ < kFirstTry) {
    stream_ = true;
  } else if (ns_per_byte_[0] < 0.0) {
    stream_ = false;  // ordinary stores not yet tried
  } else {
    const bool stream_faster = ns_per_byte_[1] <= ns_per_byte_[0];
    stream_ = windows_ % kTryEvery == 0 ? !stream_faster : stream_faster;
  }
}

std::uint64_t FillPolicy::streamed_bytes() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return bytes_[1];
}

std::uint64_t FillPolicy::plain_bytes() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return bytes_[0];
}

std::uint64_t FillPolicy::windows() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return windows_;
}

}  // namespace ell
