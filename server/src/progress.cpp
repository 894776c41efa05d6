#include "progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>

namespace herdlab::cli {

Progress::Progress(std::string label, long total, long already)
    : label_(std::move(label)),
      total_(total),
      already_(already),
      done_(already),
      tty_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()) {
  drawer_ = std::thread([this] { tty_ ? drawLoop() : lineLoop(); });
}

Progress::~Progress() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  drawer_.join();
  if (tty_) std::fprintf(stderr, "\r%s\n", status().c_str());
}

// trials are counted by polling, commits by events: never show fewer done than committed
Progress::Counts Progress::shown() const {
  const long committed = committed_.load();
  return {std::max(done_.load(), committed), committed};
}

void Progress::note(const std::string& text) {
  std::lock_guard<std::mutex> lock(mutex_);
  note_ = text;
}

std::string Progress::formatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  std::ostringstream o;
  if (t >= 3600) o << t / 3600 << "h" << (t % 3600) / 60 << "m";
  else if (t >= 60) o << t / 60 << "m" << t % 60 << "s";
  else o << t << "s";
  return o.str();
}

std::string Progress::status() const { return statusAt(shown()); }

long Progress::percentOf(long done) const {
  const long total = total_.load();
  return total > 0 ? done * 100 / total : 100;
}

std::string Progress::statusAt(Counts counts) const {
  const auto [done, committed] = counts;
  const long total = total_.load();
  const double frac = total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 1.0;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  // throughput and ETA from what this process did
  const double rate = elapsed > 0 ? static_cast<double>(done - already_) / elapsed : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total - done) / rate : NAN;
  std::ostringstream o;
  if (tty_) {
    const int width = 24, filled = static_cast<int>(frac * width);
    o << label_ << " [" << std::string(filled, '#') << std::string(width - filled, '-') << "] ";
  } else {
    o << label_ << ": ";
  }
  o << percentOf(done) << "% " << done << "/" << total << " trials";
  if (committed >= 0) o << ", " << committed << " committed";
  o << ", " << std::setprecision(3) << rate << " trials/s, elapsed " << formatDuration(elapsed) << ", ETA "
    << (done >= total ? "0s" : formatDuration(eta));
  std::lock_guard<std::mutex> lock(mutex_);
  if (!note_.empty()) o << " | " << note_;
  return o.str();
}

void Progress::line() {
  if (tty_) return;
  const Counts counts = shown();
  {
    // not the same counts again (the 100 % line may be written already, with another rate)
    std::lock_guard<std::mutex> lock(mutex_);
    if (printed_ == counts) return;
    printed_ = counts;
  }
  std::fprintf(stderr, "%s\n", statusAt(counts).c_str());
}

void Progress::drawLoop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    lock.unlock();
    std::fprintf(stderr, "\r%s\x1b[K", status().c_str());
    std::fflush(stderr);
    lock.lock();
    cv_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stop_; });
  }
}

void Progress::lineLoop() {
  // the step (of kLineStep of the total) of a count: a line when it changes
  // in whole percent, as the line shows it (floating point once put 280 of 400 in the step
  // of 14 % but 288 in the same 14 % step a line later)
  const long every = std::lround(kLineStep * 100);
  auto step = [this, every](long done) { return percentOf(done) / every; };
  long last_step = step(shown().first);
  auto last_line = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  while (!cv_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_; })) {
    const auto now = std::chrono::steady_clock::now();
    const Counts counts = shown();  // the line shows the counts it was decided on
    const long s = step(counts.first);
    if (s == last_step && now - last_line < kLineEvery) continue;
    last_step = s;
    last_line = now;
    if (printed_ == counts) continue;  // line() wrote these counts already (the last line, written at the end)
    printed_ = counts;
    lock.unlock();
    std::fprintf(stderr, "%s\n", statusAt(counts).c_str());
    lock.lock();
  }
}

}  // namespace herdlab::cli
