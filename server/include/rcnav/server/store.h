// rcnav/server/store.h — the durable store of the job service: SQLite (WAL) in a data directory.
//
// Layout of a data directory:
//   rcnav.db              SQLite database (journal_mode=WAL, synchronous=NORMAL), tables
//                           jobs(id, kind, state, request, created_at, started_at, finished_at,
//                                stage, fraction, metrics, error, result, attempts, estimate)
//                           datasets(id, job_id, created_at, meta)
//                           models(id, job_id, created_at, meta)
//   datasets/<id>.npz     one dataset per file (data::write_dataset, npz)
//   models/<id>/          one model directory per model (esn::save_model)
// Files are written under a temporary name and renamed before their row is inserted, so a row
// always points at a complete file; temporaries and files without a row (a process killed
// mid-write) are removed at start-up (remove_orphan_files). Clients only ever see ids, never paths.
// A write refused for want of space (ENOSPC, SQLITE_FULL) is Error(kStorageFull) and is
// remembered (storage_error()) until a later write succeeds; reads go on working.
//
// Times are seconds since the Unix epoch (double). JSON columns hold compact JSON text; "result"
// holds the full result document of a finished job (it can be large) and is read only on demand.
// One connection serialised by a mutex: every call is short; thread-safe.
// Opening a database made by an older version adds the columns it lacks (migrate(): "estimate",
// NULL for the jobs stored before it).
#pragma once

#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "rcnav/core/json_read.h"

struct sqlite3;

namespace rcnav::server {

enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
const char* job_state_name(JobState s);
// "queued" -> kQueued; Error(field, ...) on anything else
JobState parse_job_state(const std::string& s, const std::string& field = "state");
inline bool is_terminal(JobState s) { return s != JobState::kQueued && s != JobState::kRunning; }

// One row of the jobs table, without the (large) result.
struct JobRecord {
  std::string id;
  std::string kind;                // simulate | train | evaluate | dream | experiment
  JobState state = JobState::kQueued;
  Json request = Json::object();   // the canonical JSON of the typed request (job_kinds.h)
  double created_at = 0, started_at = 0, finished_at = 0;  // 0 = not yet
  std::string stage;               // progress stage
  double fraction = 0;             // progress in [0, 1]
  Json metrics;                    // summary metrics when succeeded (null otherwise)
  Json error;                      // {"code", "message", "field"} when failed (null otherwise)
  int attempts = 0;                // times the job was started
  Json estimate;                   // rcnav::Cost::to_json() of the request at submission (null: unknown)
};

// A stored dataset or model: its id, the job that made it and its metadata (shape, seed, ...).
struct ArtifactRecord {
  std::string id;
  std::string job_id;
  double created_at = 0;
  Json meta = Json::object();
};

class Store {
 public:
  // Opens (creating if needed) the data directory and its database. Error(kIo, "data_dir", ...).
  explicit Store(const std::string& data_dir);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const std::string& data_dir() const { return dir_; }

  // ---- jobs
  void insert_job(const JobRecord& job);
  // writes every column of the record (not the result, not the estimate, fixed at insertion)
  void update_job(const JobRecord& job);
  // the state and the result together (one transaction)
  void finish_job(const JobRecord& job, const Json* result);
  std::optional<JobRecord> get_job(const std::string& id);
  // the stored result document; nullopt when the job has none
  std::optional<std::string> get_result(const std::string& id);
  // newest first; state filter optional; `offset` rows skipped
  std::vector<JobRecord> list_jobs(std::optional<JobState> state, int limit, int offset);
  std::int64_t count_jobs(std::optional<JobState> state);
  // jobs in a state, oldest first (recovery at start-up)
  std::vector<JobRecord> jobs_in_state(JobState state);

  // ---- datasets and models (files under data_dir, rows here)
  std::string dataset_path(const std::string& id) const;  // datasets/<id>.npz
  std::string model_path(const std::string& id) const;    // models/<id>
  // Writes an artifact's file or folder: `write(tmp)` makes it under a temporary name beside
  // `path`, which is then renamed to `path`; on any failure the temporary is removed and the
  // error rethrown (a full device: Error(kStorageFull)).
  void write_file(const std::string& path, const std::function<void(const std::string& tmp)>& write);
  void insert_artifact(const std::string& table, const ArtifactRecord& rec);
  std::optional<ArtifactRecord> get_artifact(const std::string& table, const std::string& id);
  std::vector<ArtifactRecord> list_artifacts(const std::string& table, int limit, int offset);
  std::int64_t count_artifacts(const std::string& table);
  // one dataset or model, its row then its file; false when there is no such row
  bool delete_artifact(const std::string& table, const std::string& id);
  // every dataset and model a job made: files and rows (a failed, cancelled or interrupted job
  // leaves none); returns how many
  int delete_artifacts_of_job(const std::string& job_id);
  // start-up: temporary files, and files or folders without a row, under datasets/ and models/;
  // returns how many entries were removed
  int remove_orphan_files();

  // ---- the device: free bytes (statvfs), and the last write that failed for want of space
  // (empty once a later write succeeded)
  std::uint64_t free_bytes() const;
  std::string storage_error();

 private:
  void exec(const char* sql);
  void migrate();
  // the outcome of a write to the database or a file: remembered for storage_error()
  void note_write(bool ok, const std::string& error = "");
  template <class F>
  void writing(F&& write);  // runs a write, noting a kStorageFull failure or a success

  std::string dir_;
  sqlite3* db_ = nullptr;
  std::mutex mu_;
  std::mutex error_mu_;
  std::string storage_error_;
};

// A fresh id "<prefix>_<16 hex digits>" (random; ids are names, not experiment randomness).
std::string new_id(const std::string& prefix);
// Seconds since the Unix epoch.
double now_seconds();

}  // namespace rcnav::server
