// Progress on stderr for long CLI runs. On a terminal: a bar redrawn four times a second.
// Otherwise (a Slurm log, nohup, CI): a plain line every 30 s or whenever another 5 % of
// the trials is done, whichever comes first, and one at the end. Each says trials done and
// total, committed, throughput and ETA.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <utility>

namespace herdlab::cli {

class Progress {
 public:
  // already: units done before this process started (a resumed run); they count towards
  // the percentage but not the throughput.
  Progress(std::string label, long total, long already = 0);
  ~Progress();  // stops the bar or the lines, and writes the last one
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Thread-safe: one more unit done.
  void tick() { done_.fetch_add(1, std::memory_order_relaxed); }
  // Thread-safe: units stored durably so far (shown as "N committed").
  void committed(long n) { committed_.store(n, std::memory_order_relaxed); }
  // Thread-safe: the total changed (an evolution whose run stopped early runs fewer).
  void total(long n) { total_.store(n, std::memory_order_relaxed); }
  // Set the note shown after the counts (e.g. "run 2/30 gen 14: best 1.2e9").
  void note(const std::string& text);
  // A plain line now (non-terminal mode), with the current counts.
  void line();

  static std::string formatDuration(double seconds);
  // How often a plain line is written at the latest, and the share of the total that
  // brings one on sooner.
  static constexpr std::chrono::seconds kLineEvery{30};
  static constexpr double kLineStep = 0.05;

 private:
  void drawLoop();
  void lineLoop();
  // done and committed, each read once: a line shows the counts it was decided on (read
  // again, the commits could run ahead of the done it had shown: "32/400, 64 committed")
  using Counts = std::pair<long, long>;
  std::string status() const;
  std::string statusAt(Counts counts) const;
  Counts shown() const;
  long percentOf(long done) const;  // whole percent of the total, rounded down

  const std::string label_;
  std::atomic<long> total_;
  const long already_;
  std::atomic<long> done_;
  std::atomic<long> committed_{-1};
  const bool tty_;
  const std::chrono::steady_clock::time_point start_;
  mutable std::mutex mutex_;
  std::string note_;
  std::pair<long, long> printed_{-1, -1};  // under mutex_: done and committed of the last plain line
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread drawer_;
};

}  // namespace herdlab::cli
