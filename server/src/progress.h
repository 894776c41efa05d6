// Progress on stderr for long CLI runs: a redrawn bar with ETA when stderr is a terminal,
// plain lines otherwise (logs, CI), at most one every `interval`.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace herdlab::cli {

class Progress {
 public:
  Progress(std::string label, long total);
  ~Progress();  // stops the bar and ends its line
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Thread-safe: one more unit done.
  void tick() { done_.fetch_add(1, std::memory_order_relaxed); }
  // Set the note shown after the bar (e.g. "run 2/30 gen 14: best 1.2e9").
  void note(const std::string& text);
  // A plain line now (non-terminal mode), with the current counts.
  void line();

  static std::string formatDuration(double seconds);

 private:
  void drawLoop();
  std::string status() const;

  const std::string label_;
  const long total_;
  std::atomic<long> done_{0};
  const bool tty_;
  const std::chrono::steady_clock::time_point start_;
  mutable std::mutex mutex_;
  std::string note_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread drawer_;
};

}  // namespace herdlab::cli
