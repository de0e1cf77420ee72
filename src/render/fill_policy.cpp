#include "src/render/fill_policy.h"

#include <algorithm>

namespace ell {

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
  ns_per_byte_[k][samples_[k] % kSamples] = double(window_ns_) / double(window_filled_);
  ++samples_[k];
  window_filled_ = 0, window_ns_ = 0;
  ++windows_;
  if (windows_ < kFirstTry) {
    stream_ = true;
  } else if (samples_[0] == 0) {
    stream_ = false;  // ordinary stores not yet tried
  } else {
    const double ordinary = Best(0), streamed = Best(1);
    const bool stream_faster = ordinary >= kOrdinaryMargin * streamed;
    const bool far = std::max(ordinary, streamed) > kFarRatio * std::min(ordinary, streamed);
    stream_ = windows_ % (far ? kTryEveryFar : kTryEvery) == 0 ? !stream_faster : stream_faster;
  }
}

double FillPolicy::Best(int way) const {
  const int n = int(std::min<std::uint64_t>(samples_[way], kSamples));
  return *std::min_element(ns_per_byte_[way], ns_per_byte_[way] + n);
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
