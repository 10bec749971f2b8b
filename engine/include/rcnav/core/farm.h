// rcnav/core/farm.h — work units handed out to processes (MPI ranks, or this process alone),
// each computed once, its result given to the coordinator (rank 0); and the journal of finished
// units that lets an interrupted run resume with the same final bytes.
//
// Every rank runs the same code up to run_units(): it parses the same request and builds the same
// list of units. The coordinator hands the units out largest cost first, one at a time, to
// whichever rank asks (itself included), so a slow unit never idles the others. A unit's result
// must depend on nothing but its index: then the gathered results, put in unit order, are the
// same bits for any number of ranks and any hand-out order.
//
// The MPI implementation lives in the rcnav program (server/cli/launched_farm.cc, built with
// RCNAV_MPI); the libraries only know this interface and the one-process farm, which runs the
// units one after the other (each with all the context's threads) or, given `side_by_side`,
// one per thread at once (each unit's parallel_for then serial on its thread).
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "rcnav/core/context.h"
#include "rcnav/core/json_read.h"

namespace rcnav {

class UnitJournal;

struct FarmUnit {
  std::string label;  // names the unit in messages: "points 40-79", "preset map_e4"
  double cost = 1;    // an estimate in any unit; larger ones are handed out first
};

// Where a finished unit came from: the rank that computed it (-1: read back from the journal),
// its compute time on that rank, and the bytes of the message that brought it to rank 0 (0 when
// it did not cross processes).
struct UnitRecord {
  std::size_t unit = 0;
  int rank = 0;
  double seconds = 0;
  std::size_t bytes = 0;
};

using UnitCompute = std::function<Json(std::size_t unit)>;
using UnitFinished = std::function<void(std::size_t unit, Json result, const UnitRecord& from)>;

class Farm {
 public:
  virtual ~Farm() = default;
  virtual int rank() const { return 0; }
  virtual int ranks() const { return 1; }
  bool coordinator() const { return rank() == 0; }

  // The coordinator's `doc`, given to every rank (the others' `doc` is replaced).
  virtual void share(Json& doc) {}

  // Computes compute(i) for every unit i with !skip[i], each on one rank (a rank's calls come one
  // at a time, from one thread), and calls finished(i, result, from) on the coordinator for each,
  // in the order they finish. Non-coordinators return once no unit is left. A compute that
  // throws ends the run: here the Error is rethrown with "(in unit U, label)" added to its
  // message; the MPI farm prints "error: rank R failed on unit U (label): message" and aborts
  // every rank.
  virtual void run(const std::vector<FarmUnit>& units, const std::vector<bool>& skip, const UnitCompute& compute,
                   const UnitFinished& finished);

  // Ends every process of the run after a failure (MPI_Abort); the one-process farm returns.
  virtual void abort(int code) {}

  // The one-process farm only: run the units side by side on this context's threads.
  ExecutionContext* side_by_side = nullptr;

  // What the coordinator's last run_units() did, one record per unit in the order they finished
  // (the journal's units first).
  const std::vector<UnitRecord>& records() const { return records_; }

 protected:
  friend void run_units(Farm&, UnitJournal*, const std::vector<FarmUnit>&, const UnitCompute&,
                        const UnitFinished&);
  std::vector<UnitRecord> records_;
};

// The finished units of a run, one JSON line each after a header line, appended and flushed as
// they finish: DIR/journal.jsonl. Reopened with resume = true, it gives back the units already
// finished (a half-written last line, from a killed process, is dropped) after checking that
// its header (and rcnav's version) equals this run's (Error("--resume", ...) otherwise: another
// request, another dataset, another split into units or another version).
class UnitJournal {
 public:
  UnitJournal(std::string path, const Json& header, bool resume);
  ~UnitJournal();
  UnitJournal(const UnitJournal&) = delete;
  UnitJournal& operator=(const UnitJournal&) = delete;

  // the header a journal was started with (null when there is no readable journal at `path`)
  static Json header_of(const std::string& path);

  const std::string& path() const { return path_; }
  const std::map<std::size_t, Json>& finished() const { return finished_; }
  void append(std::size_t unit, const Json& result, const UnitRecord& from);

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  std::map<std::size_t, Json> finished_;
};

// run(): the journal's finished units are given to `finished` first (in unit order, from.rank =
// -1) and not computed again; each unit computed now is appended to the journal before
// `finished` sees it. `journal` may be null. On the coordinator, farm.records() tells what ran
// where.
void run_units(Farm& farm, UnitJournal* journal, const std::vector<FarmUnit>& units, const UnitCompute& compute,
               const UnitFinished& finished);

// The order the coordinator hands units out in: largest cost first, ties to the lower index.
std::vector<std::size_t> handout_order(const std::vector<FarmUnit>& units, const std::vector<bool>& skip);

}  // namespace rcnav
