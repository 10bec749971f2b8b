// The farm of an MPI run (launched_farm.h): rank 0 hands the units out one at a time, largest
// cost first, to whichever rank asks — the other ranks and a compute thread of its own — and
// gathers their results; every rank computes with its own threads.
//
// Messages (MPI_COMM_WORLD): a rank asks with kReady, or with kResult carrying a finished unit
// (its index, compute seconds and CBOR result), and is answered kUnit with the next index or -1
// (no more: it returns). A compute that throws sends kFailed (index, message): rank 0 prints which
// rank failed on which unit and ends the run (MPI_Abort). A rank that dies is seen by the
// launcher, which ends the others with SIGTERM: rank 0 then prints the units in flight on each
// rank before it goes. Rank 0 polls (MPI_Iprobe) every 500 µs rather than spinning in MPI_Recv,
// and so do the ranks waiting for their next unit, so that waiting takes no core from computing.
#include "launched_farm.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "rcnav/core/error.h"
#include "rcnav/server/local_jobs.h"

#ifdef RCNAV_MPI
#include <mpi.h>
#endif

namespace rcnav::cli {

namespace {

long env_long(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtol(v, nullptr, 10) : 0;
}

std::unique_ptr<Farm>& farm_slot() {
  static std::unique_ptr<Farm> f;
  return f;
}

}  // namespace

bool launched_by_mpi() {
  for (const char* n : {"OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"})
    if (env_long(n) > 1) return true;
  return std::getenv("SLURM_PROCID") != nullptr && env_long("SLURM_NTASKS") > 1;
}

Farm* active_farm() { return farm_slot().get(); }

#ifdef RCNAV_MPI

namespace {

constexpr int kReady = 1, kUnit = 2, kResult = 3, kFailed = 4;

// What rank 0 prints when the launcher stops it (another rank died): the units in flight,
// prepared before each hand-out so that the signal handler only writes bytes.
// Two buffers: describe() writes the one the handler does not read, then flips g_current.
char g_inflight[2][8192];
std::size_t g_inflight_len[2] = {0, 0};
std::atomic<int> g_current{-1};  // -1: nothing in flight

extern "C" void on_stop_signal(int sig) {
  const int b = g_current.load();
  const char* head = "\nrcnav: rank 0 stopped by a signal (the launcher ends every rank when one of them ends). ";
  ssize_t w = ::write(2, head, std::strlen(head));
  if (b >= 0) w = ::write(2, g_inflight[b], g_inflight_len[b]);
  (void)w;
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void poll_pause() { std::this_thread::sleep_for(std::chrono::microseconds(500)); }

void put_u64(std::string& b, std::uint64_t v) { b.append(reinterpret_cast<const char*>(&v), 8); }
std::uint64_t get_u64(const std::string& b, std::size_t at) {
  std::uint64_t v;
  std::memcpy(&v, b.data() + at, 8);
  return v;
}

class MpiFarm final : public Farm {
 public:
  MpiFarm() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    if (size_ == 1) {
      // the launcher said several ranks, MPI says one: each process would run the whole job
      MPI_Finalize();
      throw Error("mpirun", "the launcher started several processes but MPI sees a world of 1 (srun without "
                            "--mpi=pmix, or an MPI without the launcher's support): each would run the whole job");
    }
    if (provided < MPI_THREAD_FUNNELED) {
      MPI_Finalize();
      throw Error("mpirun", "this MPI does not provide MPI_THREAD_FUNNELED, which rank 0's compute thread needs");
    }
  }
  ~MpiFarm() override { MPI_Finalize(); }

  int rank() const override { return rank_; }
  int ranks() const override { return size_; }

  void share(Json& doc) override {
    std::vector<std::uint8_t> bytes;
    if (rank_ == 0) bytes = Json::to_cbor(doc);
    std::uint64_t n = bytes.size();
    MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    bytes.resize(n);
    constexpr std::uint64_t kChunk = 1u << 30;
    for (std::uint64_t at = 0; at < n; at += kChunk)
      MPI_Bcast(bytes.data() + at, static_cast<int>(std::min(kChunk, n - at)), MPI_BYTE, 0, MPI_COMM_WORLD);
    if (rank_ != 0) doc = Json::from_cbor(bytes);
  }

  void abort(int code) override {
    server::remove_rank_folder();
    std::fflush(stdout);
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, code);
  }

  void run(const std::vector<FarmUnit>& units, const std::vector<bool>& skip, const UnitCompute& compute,
           const UnitFinished& finished) override {
    if (rank_ == 0) coordinate(units, skip, compute, finished);
    else serve(units, compute);
  }

 private:
  // receive one message (polling), any source and tag: its bytes, source and tag
  std::string receive(int source, int tag, int* from, int* got_tag) {
    MPI_Status st;
    int flag = 0;
    for (;;) {
      MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st);
      if (flag) break;
      poll_pause();
    }
    int n = 0;
    MPI_Get_count(&st, MPI_BYTE, &n);
    std::string b(static_cast<std::size_t>(n), '\0');
    MPI_Recv(b.data(), n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (from) *from = st.MPI_SOURCE;
    if (got_tag) *got_tag = st.MPI_TAG;
    return b;
  }

  void serve(const std::vector<FarmUnit>& units, const UnitCompute& compute) {
    MPI_Send(nullptr, 0, MPI_BYTE, 0, kReady, MPI_COMM_WORLD);
    for (;;) {
      const std::string b = receive(0, kUnit, nullptr, nullptr);
      const std::int64_t unit = static_cast<std::int64_t>(get_u64(b, 0));
      if (unit < 0) return;
      const auto t0 = std::chrono::steady_clock::now();
      std::string out;
      int tag = kResult;
      try {
        const std::vector<std::uint8_t> r = Json::to_cbor(compute(static_cast<std::size_t>(unit)));
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        put_u64(out, static_cast<std::uint64_t>(unit));
        out.append(reinterpret_cast<const char*>(&s), 8);
        out.append(reinterpret_cast<const char*>(r.data()), r.size());
      } catch (const std::exception& e) {
        tag = kFailed;
        out.clear();
        put_u64(out, static_cast<std::uint64_t>(unit));
        out += e.what();
      }
      MPI_Send(out.data(), static_cast<int>(out.size()), MPI_BYTE, 0, tag, MPI_COMM_WORLD);
      if (tag == kFailed) {
        server::remove_rank_folder();
        // rank 0 ends the run; wait for it (polling) rather than race it to exit
        for (;;) receive(0, kUnit, nullptr, nullptr);
      }
    }
  }

  [[noreturn]] void fail(int rank, std::size_t unit, const std::vector<FarmUnit>& units, const std::string& msg) {
    std::fprintf(stderr, "error: rank %d failed on unit %zu (%s): %s\n", rank, unit, units[unit].label.c_str(),
                 msg.c_str());
    abort(1);
    std::abort();
  }

  void coordinate(const std::vector<FarmUnit>& units, const std::vector<bool>& skip, const UnitCompute& compute,
                  const UnitFinished& finished) {
    const std::vector<std::size_t> order = handout_order(units, skip);
    std::mutex mu;  // guards next, inflight and the local thread's outbox
    std::size_t next = 0;
    std::vector<std::int64_t> inflight(static_cast<std::size_t>(size_), -1);
    struct Local {
      std::size_t unit;
      std::optional<Json> result;
      std::string error;
      double seconds;
    };
    std::deque<Local> outbox;
    auto describe = [&] {  // under mu: the message the signal handler prints
      std::string s = "Units in flight:";
      for (int r = 0; r < size_; ++r)
        if (inflight[static_cast<std::size_t>(r)] >= 0)
          s += " rank " + std::to_string(r) + " on unit " + std::to_string(inflight[static_cast<std::size_t>(r)]) + " (" +
               units[static_cast<std::size_t>(inflight[static_cast<std::size_t>(r)])].label + ");";
      s += " the units finished before are in the journal (--resume goes on from them).\n";
      const int b = g_current.load() == 0 ? 1 : 0;
      const std::size_t n = std::min(s.size(), sizeof g_inflight[b]);
      std::memcpy(g_inflight[b], s.data(), n);
      g_inflight_len[b] = n;
      g_current = b;
    };
    auto take = [&](int rank) -> std::int64_t {  // under mu
      const std::int64_t u = next < order.size() ? static_cast<std::int64_t>(order[next++]) : -1;
      inflight[static_cast<std::size_t>(rank)] = u;
      describe();
      return u;
    };
    auto old_term = std::signal(SIGTERM, on_stop_signal);
    auto old_int = std::signal(SIGINT, on_stop_signal);
    std::atomic<bool> local_done{false};
    std::thread local([&] {
      for (;;) {
        std::int64_t u;
        {
          std::lock_guard<std::mutex> lock(mu);
          u = take(0);
        }
        if (u < 0) break;
        Local l{static_cast<std::size_t>(u), std::nullopt, "", 0};
        const auto t0 = std::chrono::steady_clock::now();
        try {
          l.result = compute(l.unit);
        } catch (const std::exception& e) {
          l.error = e.what();
        }
        l.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const bool failed = !l.result;
        {
          std::lock_guard<std::mutex> lock(mu);
          outbox.push_back(std::move(l));
        }
        if (failed) break;
      }
      local_done = true;
    });
    int stopped = 0;  // ranks told there is no more
    try {
    for (;;) {
      std::deque<Local> mine;
      {
        std::lock_guard<std::mutex> lock(mu);
        mine.swap(outbox);
      }
      for (Local& l : mine) {
        if (!l.result) {
          local.detach();
          fail(0, l.unit, units, l.error);
        }
        finished(l.unit, std::move(*l.result), {l.unit, 0, l.seconds, 0});
      }
      if (stopped == size_ - 1 && local_done && mine.empty()) {
        std::lock_guard<std::mutex> lock(mu);
        if (outbox.empty()) break;
        continue;
      }
      int flag = 0;
      MPI_Status st;
      MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
      if (!flag) {
        if (mine.empty()) poll_pause();
        continue;
      }
      int from = 0, tag = 0;
      const std::string b = receive(st.MPI_SOURCE, st.MPI_TAG, &from, &tag);
      if (tag == kFailed) {
        local.detach();
        fail(from, static_cast<std::size_t>(get_u64(b, 0)), units, b.substr(8));
      }
      if (tag == kResult) {
        const std::size_t u = static_cast<std::size_t>(get_u64(b, 0));
        double secs;
        std::memcpy(&secs, b.data() + 8, 8);
        Json r = Json::from_cbor(b.begin() + 16, b.end());
        finished(u, std::move(r), {u, from, secs, b.size()});
      }
      std::int64_t u;
      {
        std::lock_guard<std::mutex> lock(mu);
        u = take(from);
      }
      std::string msg;
      put_u64(msg, static_cast<std::uint64_t>(u));
      MPI_Send(msg.data(), 8, MPI_BYTE, from, kUnit, MPI_COMM_WORLD);
      if (u < 0) ++stopped;
    }
    } catch (const std::exception& e) {  // the coordinator's own failure (a journal write): end every rank
      local.detach();
      std::fprintf(stderr, "error: %s\n", e.what());
      abort(1);
    }
    local.join();
    g_current = -1;
    std::signal(SIGTERM, old_term);
    std::signal(SIGINT, old_int);
  }

  int rank_ = 0, size_ = 1;
};

}  // namespace

Farm* launched_farm() {
  if (!launched_by_mpi()) return nullptr;
  if (!farm_slot()) farm_slot() = std::make_unique<MpiFarm>();
  return farm_slot().get();
}

#else

Farm* launched_farm() {
  if (launched_by_mpi())
    throw Error("mpirun", "this rcnav was built without MPI (RCNAV_MPI=OFF), so each of the launched processes would "
                          "run the whole job: run it without mpirun, or build with Open MPI (scripts/setup.sh)");
  return nullptr;
}

#endif

}  // namespace rcnav::cli
