// Work units over processes: the one-process farm, the journal and run_units (rcnav/core/farm.h).
#include "rcnav/core/farm.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <numeric>

#include "rcnav/core/error.h"

namespace rcnav {

namespace {

// Test hooks of the failure and resume tests (tests/mpi.sh), nothing else (see run_units): RCNAV_FAULT_UNIT="U:how"
// fails unit U on whichever rank computes it; RCNAV_FAULT_RANK="R:N:how" fails the N-th unit
// (from 1) that rank R computes. how = throw (an Error) or kill (SIGKILL: a process that dies).
void fault(const std::string& how, std::size_t unit, int rank) {
  if (how == "kill") std::raise(SIGKILL);
  throw Error(ErrorCode::kIo, "RCNAV_FAULT", "an injected failure of unit " + std::to_string(unit) + " on rank " +
                                                 std::to_string(rank));
}

void maybe_fault(std::size_t unit, int rank) {
  static const char* by_unit = std::getenv("RCNAV_FAULT_UNIT");
  static const char* by_rank = std::getenv("RCNAV_FAULT_RANK");
  static std::atomic<int> computed{0};
  const int nth = ++computed;
  if (by_unit && *by_unit) {
    unsigned long long u = 0;
    char how[16] = {0};
    if (std::sscanf(by_unit, "%llu:%15s", &u, how) == 2 && u == unit) fault(how, unit, rank);
  }
  if (by_rank && *by_rank) {
    int r = 0, n = 0;
    char how[16] = {0};
    if (std::sscanf(by_rank, "%d:%d:%15s", &r, &n, how) == 3 && r == rank && n == nth) fault(how, unit, rank);
  }
}

}  // namespace

std::vector<std::size_t> handout_order(const std::vector<FarmUnit>& units, const std::vector<bool>& skip) {
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < units.size(); ++i)
    if (i >= skip.size() || !skip[i]) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return units[a].cost > units[b].cost; });
  return order;
}

void Farm::run(const std::vector<FarmUnit>& units, const std::vector<bool>& skip, const UnitCompute& compute,
               const UnitFinished& finished) {
  using Clock = std::chrono::steady_clock;
  const std::vector<std::size_t> order = handout_order(units, skip);
  std::mutex mu;
  auto one = [&](std::size_t i) {
    const auto t0 = Clock::now();
    Json r;
    try {
      r = compute(i);
    } catch (const Error& e) {
      if (e.code() == ErrorCode::kCancelled) throw;
      throw Error(e.code(), e.field(), e.message() + " (in unit " + std::to_string(i) + ", " + units[i].label + ")");
    }
    const UnitRecord from{i, 0, std::chrono::duration<double>(Clock::now() - t0).count()};
    std::lock_guard<std::mutex> lock(mu);
    finished(i, std::move(r), from);
  };
  if (side_by_side) side_by_side->parallel_for(order.size(), [&](std::size_t k) { one(order[k]); });
  else
    for (std::size_t i : order) one(i);
}

UnitJournal::UnitJournal(std::string path, const Json& header, bool resume) : path_(std::move(path)) {
  // the version too: a resume after an upgrade would mix the numbers of two versions
  const Json head = {{"journal", "rcnav units"}, {"version", RCNAV_VERSION}, {"header", header}};
  if (resume) {
    std::ifstream in(path_);
    if (!in) throw Error(ErrorCode::kNotFound, "--resume", "no journal at " + path_ + " to resume from");
    std::string line;
    if (!std::getline(in, line)) throw Error("--resume", path_ + " is empty");
    Json got;
    try {
      got = parse_json(line, path_);
    } catch (const Error&) {
      throw Error("--resume", path_ + " does not start with a journal header");
    }
    if (got != head)
      throw Error("--resume", path_ + " was written by another run (its request, dataset or split into units differ): "
                              "resume with the request it was started with, or start afresh in another folder");
    std::string valid = line + "\n";
    while (std::getline(in, line)) {
      if (in.eof()) break;  // no newline: a line cut short by a killed process
      Json j;
      try {
        j = parse_json(line, path_);
      } catch (const Error&) {
        break;
      }
      if (!j.is_object() || !j.contains("unit") || !j.contains("result")) break;
      finished_[j["unit"].get<std::size_t>()] = std::move(j["result"]);
      valid += line + "\n";
    }
    in.close();
    // rewrite what was read whole, so that an appended line never follows a cut one
    std::ofstream out(path_ + ".tmp", std::ios::trunc);
    out << valid;
    out.close();
    if (!out || std::rename((path_ + ".tmp").c_str(), path_.c_str()) != 0)
      throw Error(ErrorCode::kIo, "--resume", "cannot rewrite " + path_);
    f_ = std::fopen(path_.c_str(), "a");
  } else {
    f_ = std::fopen(path_.c_str(), "w");
    if (f_) std::fprintf(f_, "%s\n", dump_json(head).c_str());
  }
  if (!f_ || std::fflush(f_) != 0) {
    if (f_) std::fclose(f_);
    throw Error(ErrorCode::kIo, "--out", "cannot write the journal " + path_);
  }
}

Json UnitJournal::header_of(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) return Json();
  try {
    Json j = parse_json(line, path);
    return j.is_object() && j.contains("header") ? j["header"] : Json();
  } catch (const Error&) {
    return Json();
  }
}

UnitJournal::~UnitJournal() {
  if (f_) std::fclose(f_);
}

void UnitJournal::append(std::size_t unit, const Json& result, const UnitRecord& from) {
  const std::string line =
      dump_json({{"unit", unit}, {"rank", from.rank}, {"seconds", from.seconds}, {"result", result}}) + "\n";
  if (std::fwrite(line.data(), 1, line.size(), f_) != line.size() || std::fflush(f_) != 0)
    throw Error(ErrorCode::kIo, "--out", "cannot append to the journal " + path_);
  finished_[unit] = result;
}

void run_units(Farm& farm, UnitJournal* journal, const std::vector<FarmUnit>& units, const UnitCompute& compute,
               const UnitFinished& finished) {
  // every rank needs the same skip list: the coordinator's journal decides it
  Json done = Json::array();
  if (farm.coordinator() && journal)
    for (const auto& [u, r] : journal->finished())
      if (u < units.size()) done.push_back(u);
  farm.share(done);
  std::vector<bool> skip(units.size(), false);
  for (const Json& u : done) skip[u.get<std::size_t>()] = true;
  farm.records_.clear();
  // the test hooks act only in runs that can be resumed or span ranks (rcnav sweep --out,
  // rcnav reproduce, mpirun), never in a service worker's in-process sweep
  const bool hooks = journal != nullptr || farm.ranks() > 1;
  if (farm.coordinator() && journal)
    for (const Json& u : done) {
      const std::size_t i = u.get<std::size_t>();
      const UnitRecord from{i, -1, 0.0};
      farm.records_.push_back(from);
      finished(i, journal->finished().at(i), from);
    }
  farm.run(
      units, skip,
      [&](std::size_t i) {
        if (hooks) maybe_fault(i, farm.rank());
        return compute(i);
      },
      [&](std::size_t i, Json r, const UnitRecord& from) {
        if (journal) journal->append(i, r, from);
        farm.records_.push_back(from);
        finished(i, std::move(r), from);
      });
}

}  // namespace rcnav
