#include "src/render/progress.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <utility>

namespace ell {

bool StderrIsTerminal() { return isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::uint64_t total, std::uint64_t pixels, bool draw, Report report)
    : total_(total), pixels_(pixels), draw_(draw), report_(std::move(report)) {
  if (draw_ || report_) reporter_ = std::thread([this] { Run(); });
}

Progress::~Progress() {
  if (!reporter_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  reporter_.join();
}

void Progress::Run() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  bool drawn = false;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!wake_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stop_; })) {
    if (report_) {
      lock.unlock();  // the caller's code: the destructor may stop us meanwhile
      report_(done(), total_);
      lock.lock();
    }
    // Frames shorter than a second never show a bar.
    if (draw_ && elapsed() >= 1.0) Draw(elapsed()), drawn = true;
  }
  lock.unlock();
  if (report_) report_(done(), total_);
  if (drawn) {
    Draw(elapsed());
    std::fputc('\n', stderr);
  }
}

void Progress::Draw(double elapsed_s) const {
  const double fraction = total_ ? double(done()) / double(total_) : 1.0;
  constexpr int kWidth = 40;
  char bar[kWidth + 1];
  const int filled = static_cast<int>(fraction * kWidth);
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = '\0';
  const double rate = elapsed_s > 0 ? fraction * double(pixels_) / elapsed_s : 0.0;
  const double eta = fraction > 0 ? elapsed_s * (1.0 - fraction) / fraction : 0.0;
  std::fprintf(stderr, "\r[%s] %5.1f%%  %.1f Mpixel/s  ETA %.1f s ", bar, 100.0 * fraction,
               rate * 1e-6, eta);
  std::fflush(stderr);
}

}  // namespace ell
