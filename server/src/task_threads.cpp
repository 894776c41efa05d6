#include "task_threads.h"

#include <algorithm>
#include <system_error>

namespace herdlab::server {

TaskThreads::TaskThreads(int max_threads, int keep, std::function<void()> start)
    : max_threads_(std::max(1, max_threads)), keep_(std::clamp(keep, 0, std::max(1, max_threads))), start_(std::move(start)) {}

TaskThreads::~TaskThreads() { join(); }

bool TaskThreads::post(std::function<void()> task) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stopping_) return false;
  tasks_.push_back(std::move(task));
  reapLocked();
  if (idle_ >= static_cast<int>(tasks_.size()) || static_cast<int>(threads_.size()) >= max_threads_) {
    ready_.notify_one();
    return true;
  }
  try {
    threads_.emplace_back([this] { run(); });
  } catch (const std::system_error&) {
    // no thread now (a process or memory limit): the running ones take it in turn
    if (static_cast<int>(threads_.size() - ended_.size()) > 0) return true;
    tasks_.pop_back();
    return false;
  }
  return true;
}

void TaskThreads::run() {
  if (start_) start_();
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    ++idle_;
    const bool woken = ready_.wait_for(lock, kIdleEnd, [this] { return stopping_ || !tasks_.empty(); });
    --idle_;
    if (tasks_.empty() && (stopping_ || (!woken && static_cast<int>(threads_.size() - ended_.size()) > keep_))) break;
    if (tasks_.empty()) continue;
    std::function<void()> task = std::move(tasks_.front());
    tasks_.pop_front();
    lock.unlock();
    task();
    task = nullptr;  // what it captured goes before the next wait
    lock.lock();
  }
  ended_.push_back(std::this_thread::get_id());
}

void TaskThreads::reapLocked() {
  for (auto id = ended_.begin(); id != ended_.end();) {
    auto t = std::find_if(threads_.begin(), threads_.end(), [&](const std::thread& th) { return th.get_id() == *id; });
    if (t == threads_.end()) {
      ++id;
      continue;
    }
    t->join();  // it has left run(): at most the return is left
    threads_.erase(t);
    id = ended_.erase(id);
  }
}

void TaskThreads::join() {
  std::list<std::thread> all;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    ready_.notify_all();
    all.swap(threads_);
  }
  for (std::thread& t : all)
    if (t.joinable()) t.join();
  std::lock_guard<std::mutex> lock(mutex_);
  ended_.clear();
}

int TaskThreads::threads() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(threads_.size() - ended_.size());
}

}  // namespace herdlab::server
