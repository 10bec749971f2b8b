#include "http_pool.h"

#include <chrono>

namespace rcnav::server {

ElasticPool::ElasticPool(std::size_t max_threads, double idle_s)
    : max_threads_(max_threads < 1 ? 1 : max_threads), idle_s_(idle_s) {}

ElasticPool::~ElasticPool() { shutdown(); }

void ElasticPool::enqueue(std::function<void()> fn) {
  std::lock_guard<std::mutex> lock(mu_);
  if (stop_) return;
  tasks_.push_back(std::move(fn));
  reap_locked();
  if (idle_ >= tasks_.size() || threads_.size() - exited_.size() >= max_threads_) {
    cv_.notify_one();
    return;
  }
  // every thread is busy: one more
  threads_.emplace_back();
  auto it = std::prev(threads_.end());
  *it = std::thread([this, it] { run(it); });
  peak_ = std::max(peak_, threads_.size() - exited_.size());
}

void ElasticPool::run(std::list<std::thread>::iterator self) {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    ++idle_;
    bool woke = cv_.wait_for(lock, std::chrono::duration<double>(idle_s_), [&] { return stop_ || !tasks_.empty(); });
    --idle_;
    if (!woke || (stop_ && tasks_.empty())) break;  // idle too long, or shut down with nothing left
    auto fn = std::move(tasks_.front());
    tasks_.pop_front();
    ++busy_;
    lock.unlock();
    try {
      fn();
    } catch (...) {
      // a connection's task never ends the thread (the server's handlers catch everything)
    }
    lock.lock();
    --busy_;
  }
  exited_.push_back(self);
  cv_.notify_all();  // shutdown() waits for the last one
}

void ElasticPool::reap_locked() {
  for (auto it : exited_) {
    if (it->joinable()) it->join();
    threads_.erase(it);
  }
  exited_.clear();
}

void ElasticPool::shutdown() {
  std::unique_lock<std::mutex> lock(mu_);
  stop_ = true;
  cv_.notify_all();
  cv_.wait(lock, [&] { return exited_.size() == threads_.size(); });
  std::list<std::thread> all;
  all.swap(threads_);
  exited_.clear();
  lock.unlock();
  for (auto& t : all)
    if (t.joinable()) t.join();
}

ElasticPool::Counts ElasticPool::counts() {
  std::lock_guard<std::mutex> lock(mu_);
  return {threads_.size() - exited_.size(), busy_, tasks_.size(), peak_};
}

}  // namespace rcnav::server
