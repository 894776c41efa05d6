// The threads that answer requests: as many as there is work for, up to a bound; one idle
// a minute ends (at least `keep` stay). What is posted beyond the bound waits its turn.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <list>
#include <mutex>
#include <thread>

namespace herdlab::server {

class TaskThreads {
 public:
  // `start`: run by each thread as it begins (e.g. to set its niceness)
  TaskThreads(int max_threads, int keep, std::function<void()> start = {});
  ~TaskThreads();  // join()
  TaskThreads(const TaskThreads&) = delete;
  TaskThreads& operator=(const TaskThreads&) = delete;

  // Queues the task; false if it will not run: after join(), or when no thread runs and
  // none can be made (the system refuses one). While one thread runs, a thread the system
  // refuses only means the task waits its turn.
  bool post(std::function<void()> task);
  // Runs what was posted, then ends every thread; post() does nothing afterwards.
  void join();
  int threads() const;  // for tests and /metrics

 private:
  void run();
  void reapLocked();  // joins the threads that have ended (under mutex_)

  const int max_threads_;
  const int keep_;
  const std::function<void()> start_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> tasks_;
  std::list<std::thread> threads_;
  std::list<std::thread::id> ended_;  // their threads end: join them
  int idle_ = 0;
  bool stopping_ = false;
  static constexpr std::chrono::seconds kIdleEnd{60};
};

}  // namespace herdlab::server
