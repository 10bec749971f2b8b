// rcnav/core/context.h — the one place that owns threads.
//
// An ExecutionContext owns a fixed pool of worker threads (default: all cores) and is passed
// explicitly to every batched call; there is no global pool. rcnav parallelises over
// independent work items (reservoirs, sequences, robots), one item at a time per core, so the
// context pins OpenBLAS to one thread while it exists; code that wants a multi-threaded BLAS call
// outside the pool (a single large factorisation, the dgemm roofline) asks for it with
// BlasThreads. Eigen is built without OpenMP here and always runs single-threaded.
//
// Determinism: parallel_for hands out indices dynamically, so a work item must write only its
// own outputs and must not depend on which thread runs it or in which order; reductions are made
// afterwards, in index order. Then results are bit-identical for any thread count.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace rcnav {

class ExecutionContext {
 public:
  // threads <= 0 means std::thread::hardware_concurrency().
  explicit ExecutionContext(int threads = 0);
  ~ExecutionContext();
  ExecutionContext(const ExecutionContext&) = delete;
  ExecutionContext& operator=(const ExecutionContext&) = delete;

  int threads() const { return threads_; }

  // Runs fn(i, worker) for every i in [0, n); worker in [0, threads()) identifies the thread (for
  // per-thread scratch buffers). The calling thread takes part. Blocks until all items are done;
  // the first exception thrown by an item is rethrown here (the remaining items still run or are
  // skipped, never half-written). Called from inside an item it runs serially on that thread.
  void parallel_for(std::size_t n, const std::function<void(std::size_t i, int worker)>& fn);
  void parallel_for(std::size_t n, const std::function<void(std::size_t i)>& fn) {
    parallel_for(n, [&fn](std::size_t i, int) { fn(i); });
  }

  // Process-wide default context (all cores), for the command line and tests that do not care.
  static ExecutionContext& default_context();

 private:
  void worker_loop(int worker);
  void run_items(int worker);

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex submit_mu_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  std::size_t generation_ = 0;
  bool stop_ = false;
  // current job
  const std::function<void(std::size_t, int)>* job_ = nullptr;
  std::size_t job_n_ = 0;
  std::size_t next_ = 0;       // guarded by mu_
  int active_ = 0;             // workers still inside the current job
  std::exception_ptr error_;
};

// RAII: sets OpenBLAS's thread count for a scope, restores 1 afterwards.
class BlasThreads {
 public:
  explicit BlasThreads(int n);
  ~BlasThreads();
};

// Name of the OpenBLAS kernel set in use (for example "Haswell") and its configuration string.
std::string openblas_core_name();
std::string openblas_config();

}  // namespace rcnav
