// Progress on stderr (pbrt's ProgressReporter idea): workers only add finished tiles to an
// atomic; a reporter thread redraws the bar every 250 ms, and only when asked to draw
// (stderr is a terminal and --quiet is off), and calls the caller's report, if any (the
// library's progress callback), at the same pace and once at the end.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

namespace ell {

class Progress {
 public:
  using Report = std::function<void(std::uint64_t done, std::uint64_t total)>;
  // total: units of work (rows of the frame). draw = false: counts but never prints.
  Progress(std::uint64_t total, std::uint64_t pixels, bool draw, Report report = {});
  ~Progress();  // stops the reporter and finishes the bar's line
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Add(std::uint64_t units) { done_.fetch_add(units, std::memory_order_relaxed); }
  std::uint64_t done() const { return done_.load(std::memory_order_relaxed); }

 private:
  void Run();
  void Draw(double elapsed_s) const;

  std::uint64_t total_, pixels_;
  std::atomic<std::uint64_t> done_{0};
  bool draw_;
  Report report_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread reporter_;
};

// Whether stderr is a terminal (the default for drawing a bar).
bool StderrIsTerminal();

}  // namespace ell
