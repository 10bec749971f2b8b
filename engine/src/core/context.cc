#include "rcnav/core/context.h"

#include <cblas.h>

#include <Eigen/Core>
#include <algorithm>

#include "rcnav/core/error.h"

// OpenBLAS extensions (declared in its cblas.h on Debian, repeated here for other layouts)
extern "C" {
void openblas_set_num_threads(int);
char* openblas_get_corename(void);
char* openblas_get_config(void);
}

namespace rcnav {

namespace {
thread_local bool t_inside_item = false;
}

ExecutionContext::ExecutionContext(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads_ = threads;
  openblas_set_num_threads(1);
  Eigen::setNbThreads(1);
  workers_.reserve(threads_ - 1);
  for (int w = 1; w < threads_; ++w) workers_.emplace_back([this, w] { worker_loop(w); });
}

ExecutionContext::~ExecutionContext() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

ExecutionContext& ExecutionContext::default_context() {
  static ExecutionContext ctx(0);
  return ctx;
}

void ExecutionContext::run_items(int worker) {
  t_inside_item = true;
  for (;;) {
    std::size_t i;
    {
      std::lock_guard<std::mutex> lk(mu_);
      if (next_ >= job_n_) break;
      i = next_++;
    }
    try {
      (*job_)(i, worker);
    } catch (...) {
      std::lock_guard<std::mutex> lk(mu_);
      if (!error_) error_ = std::current_exception();
    }
  }
  t_inside_item = false;
}

void ExecutionContext::worker_loop(int worker) {
  std::size_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lk(mu_);
      wake_.wait(lk, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      ++active_;
    }
    run_items(worker);
    {
      std::lock_guard<std::mutex> lk(mu_);
      --active_;
    }
    done_.notify_all();
  }
}

void ExecutionContext::parallel_for(std::size_t n,
                                    const std::function<void(std::size_t, int)>& fn) {
  if (n == 0) return;
  if (t_inside_item || threads_ == 1 || n == 1) {
    // serial: nested call, single thread, or nothing to share
    bool was_inside = t_inside_item;
    t_inside_item = true;
    try {
      for (std::size_t i = 0; i < n; ++i) fn(i, 0);
    } catch (...) {
      t_inside_item = was_inside;
      throw;
    }
    t_inside_item = was_inside;
    return;
  }
  std::lock_guard<std::mutex> submit(submit_mu_);  // one job at a time per context
  {
    std::lock_guard<std::mutex> lk(mu_);
    job_ = &fn;
    job_n_ = n;
    next_ = 0;
    error_ = nullptr;
    ++generation_;
  }
  wake_.notify_all();
  run_items(0);
  std::exception_ptr err;
  {
    std::unique_lock<std::mutex> lk(mu_);
    done_.wait(lk, [&] { return active_ == 0 && next_ >= job_n_; });
    job_ = nullptr;
    job_n_ = 0;
    err = error_;
    error_ = nullptr;
  }
  if (err) std::rethrow_exception(err);
}

BlasThreads::BlasThreads(int n) { openblas_set_num_threads(std::max(1, n)); }
BlasThreads::~BlasThreads() { openblas_set_num_threads(1); }

std::string openblas_core_name() {
  const char* s = openblas_get_corename();
  return s ? s : "unknown";
}
std::string openblas_config() {
  const char* s = openblas_get_config();
  return s ? s : "unknown";
}

}  // namespace rcnav
