#include "src/render/fill_policy.h"

namespace ell {

bool FillPolicy::Stream() {
  const std::lock_guard<std::mutex> lock(mutex_);
  ++calls_;
  if (samples_[0] < kProbes || samples_[1] < kProbes)
    return samples_[1] <= samples_[0];  // each way in turn, streamed first
  const bool stream_faster = ns_per_byte_[1] <= ns_per_byte_[0];
  return calls_ % kTryEvery == 0 ? !stream_faster : stream_faster;
}

void FillPolicy::Record(bool streamed, std::uint64_t bytes, std::int64_t ns) {
  if (bytes == 0) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  const int k = streamed ? 1 : 0;
  const double rate = double(ns > 0 ? ns : 0) / double(bytes);
  ns_per_byte_[k] = samples_[k] == 0 ? rate : 0.75 * ns_per_byte_[k] + 0.25 * rate;
  ++samples_[k];
  bytes_[k] += bytes;
}

std::uint64_t FillPolicy::streamed_bytes() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return bytes_[1];
}

std::uint64_t FillPolicy::plain_bytes() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return bytes_[0];
}

}  // namespace ell
