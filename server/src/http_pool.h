// Private to server/src: the task queue of the HTTP server. cpp-httplib serves each connection
// on one task for its whole life (its requests, and the keep-alive wait between them), so a
// fixed pool of a few threads is starved by a few slow or idle clients. This pool starts a
// thread when a connection arrives and every thread is busy, up to `max_threads` (then new
// connections wait in order), and lets a thread that has been idle for `idle_s` exit.
#pragma once

#include <httplib.h>

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <list>
#include <mutex>
#include <thread>

namespace rcnav::server {

class ElasticPool final : public httplib::TaskQueue {
 public:
  ElasticPool(std::size_t max_threads, double idle_s);
  ~ElasticPool() override;

  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

  struct Counts {
    std::size_t threads = 0, busy = 0, waiting = 0, peak_threads = 0;
  };
  Counts counts();

 private:
  void run(std::list<std::thread>::iterator self);
  void reap_locked();  // joins the threads that have exited

  const std::size_t max_threads_;
  const double idle_s_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  std::list<std::thread> threads_;
  std::list<std::list<std::thread>::iterator> exited_;
  std::size_t idle_ = 0, busy_ = 0, peak_ = 0;
  bool stop_ = false;
};

}  // namespace rcnav::server
