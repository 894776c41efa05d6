#include "progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace herdlab::cli {

Progress::Progress(std::string label, long total)
    : label_(std::move(label)), total_(total), tty_(isatty(STDERR_FILENO) == 1), start_(std::chrono::steady_clock::now()) {
  if (tty_) drawer_ = std::thread([this] { drawLoop(); });
}

Progress::~Progress() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (drawer_.joinable()) {
    drawer_.join();
    std::fprintf(stderr, "\r%s\n", status().c_str());
  }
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

std::string Progress::status() const {
  const long done = done_.load();
  const double frac = total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = done > 0 ? elapsed * static_cast<double>(total_ - done) / static_cast<double>(done) : NAN;
  std::ostringstream o;
  if (tty_) {
    const int width = 24, filled = static_cast<int>(frac * width);
    o << label_ << " [" << std::string(filled, '#') << std::string(width - filled, '-') << "] ";
  } else {
    o << label_ << ": ";
  }
  o << static_cast<int>(frac * 100) << "% " << done << "/" << total_ << " trials, elapsed "
    << formatDuration(elapsed) << ", ETA " << (done >= total_ ? "0s" : formatDuration(eta));
  std::lock_guard<std::mutex> lock(mutex_);
  if (!note_.empty()) o << " | " << note_;
  return o.str();
}

void Progress::line() {
  if (!tty_) std::fprintf(stderr, "%s\n", status().c_str());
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

}  // namespace herdlab::cli
