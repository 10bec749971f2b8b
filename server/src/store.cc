#include "rcnav/server/store.h"

#include <sqlite3.h>
#include <sys/statvfs.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

namespace rcnav::server {

namespace fs = std::filesystem;

const char* job_state_name(JobState s) {
  switch (s) {
    case JobState::kQueued: return "queued";
    case JobState::kRunning: return "running";
    case JobState::kSucceeded: return "succeeded";
    case JobState::kFailed: return "failed";
    case JobState::kCancelled: return "cancelled";
  }
  return "?";
}

JobState parse_job_state(const std::string& s, const std::string& field) {
  for (JobState st : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded, JobState::kFailed,
                      JobState::kCancelled})
    if (s == job_state_name(st)) return st;
  throw Error(field, "unknown state '" + s + "' (queued, running, succeeded, failed, cancelled)");
}

std::string new_id(const std::string& prefix) {
  static std::mutex mu;
  static std::mt19937_64 gen{std::random_device{}() ^
                             static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count())};
  std::uint64_t v;
  {
    std::lock_guard<std::mutex> lock(mu);
    v = gen();
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return prefix + "_" + buf;
}

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

namespace {

Error sqlite_error(sqlite3* db, int rc, const std::string& what) {
  if ((rc & 0xff) == SQLITE_FULL)
    return Error(ErrorCode::kStorageFull, "store", what + "the device of the data directory is full (" + sqlite3_errmsg(db) + ")");
  return Error(ErrorCode::kIo, "store", what + sqlite3_errmsg(db));
}

// RAII prepared statement with typed binds and column reads.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw Error(ErrorCode::kIo, "store", std::string("sqlite prepare: ") + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt& text(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& real(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  Stmt& integer(int i, std::int64_t v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& null(int i) {
    sqlite3_bind_null(s_, i);
    return *this;
  }
  // true while there is a row
  bool step() {
    int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw sqlite_error(db_, rc, "sqlite step: ");
  }
  std::string col_text(int i) const {
    const unsigned char* p = sqlite3_column_text(s_, i);
    return p ? std::string(reinterpret_cast<const char*>(p), sqlite3_column_bytes(s_, i)) : std::string();
  }
  bool col_null(int i) const { return sqlite3_column_type(s_, i) == SQLITE_NULL; }
  double col_real(int i) const { return sqlite3_column_double(s_, i); }
  std::int64_t col_int(int i) const { return sqlite3_column_int64(s_, i); }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

Json json_or_null(const std::string& s) { return s.empty() ? Json() : Json::parse(s); }

constexpr const char* kJobColumns =
    "id, kind, state, request, created_at, started_at, finished_at, stage, fraction, metrics, error, attempts, estimate";

JobRecord read_job(const Stmt& s) {
  JobRecord j;
  j.id = s.col_text(0);
  j.kind = s.col_text(1);
  j.state = parse_job_state(s.col_text(2));
  j.request = json_or_null(s.col_text(3));
  j.created_at = s.col_real(4);
  j.started_at = s.col_real(5);
  j.finished_at = s.col_real(6);
  j.stage = s.col_text(7);
  j.fraction = s.col_real(8);
  j.metrics = json_or_null(s.col_text(9));
  j.error = json_or_null(s.col_text(10));
  j.attempts = static_cast<int>(s.col_int(11));
  j.estimate = json_or_null(s.col_text(12));
  return j;
}

// the columns a job's progress changes (update_job, finish_job): ?1 id, ?2..?9
void bind_progress(Stmt& s, const JobRecord& j) {
  s.text(1, j.id).text(2, job_state_name(j.state)).real(3, j.started_at).real(4, j.finished_at);
  s.text(5, j.stage).real(6, j.fraction);
  if (j.metrics.is_null()) s.null(7); else s.text(7, dump_json(j.metrics));
  if (j.error.is_null()) s.null(8); else s.text(8, dump_json(j.error));
  s.integer(9, j.attempts);
}

void check_table(const std::string& table) {
  if (table != "datasets" && table != "models") throw Error("table", "unknown artifact table");
}

}  // namespace

Store::Store(const std::string& data_dir) : dir_(data_dir) {
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "datasets", ec);
  if (!ec) fs::create_directories(fs::path(dir_) / "models", ec);
  if (ec) throw Error(ErrorCode::kIo, "data_dir", "cannot create " + dir_ + ": " + ec.message());
  std::string db = (fs::path(dir_) / "rcnav.db").string();
  if (sqlite3_open_v2(db.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw Error(ErrorCode::kIo, "data_dir", "cannot open " + db + ": " + msg);
  }
  sqlite3_busy_timeout(db_, 5000);
  exec("PRAGMA journal_mode=WAL");
  exec("PRAGMA synchronous=NORMAL");
  exec(
      "CREATE TABLE IF NOT EXISTS jobs (id TEXT PRIMARY KEY, kind TEXT NOT NULL, state TEXT NOT NULL, "
      "request TEXT NOT NULL, created_at REAL NOT NULL, started_at REAL NOT NULL DEFAULT 0, "
      "finished_at REAL NOT NULL DEFAULT 0, stage TEXT NOT NULL DEFAULT '', fraction REAL NOT NULL DEFAULT 0, "
      "metrics TEXT, error TEXT, result TEXT, attempts INTEGER NOT NULL DEFAULT 0, estimate TEXT)");
  migrate();
  exec("CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, created_at)");
  exec("CREATE INDEX IF NOT EXISTS jobs_created ON jobs(created_at)");
  exec(
      "CREATE TABLE IF NOT EXISTS datasets (id TEXT PRIMARY KEY, job_id TEXT NOT NULL, created_at REAL NOT NULL, "
      "meta TEXT NOT NULL)");
  exec(
      "CREATE TABLE IF NOT EXISTS models (id TEXT PRIMARY KEY, job_id TEXT NOT NULL, created_at REAL NOT NULL, "
      "meta TEXT NOT NULL)");
}

// columns added after the first version of the jobs table
void Store::migrate() {
  bool has_estimate = false;
  {
    Stmt s(db_, "PRAGMA table_info(jobs)");
    while (s.step()) has_estimate = has_estimate || s.col_text(1) == "estimate";
  }
  if (!has_estimate) exec("ALTER TABLE jobs ADD COLUMN estimate TEXT");
}

Store::~Store() {
  if (db_) sqlite3_close(db_);
}

void Store::exec(const char* sql) {
  char* err = nullptr;
  if (int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err); rc != SQLITE_OK) {
    sqlite3_free(err);
    throw sqlite_error(db_, rc, "sqlite: ");
  }
}

void Store::note_write(bool ok, const std::string& error) {
  std::lock_guard<std::mutex> lock(error_mu_);
  if (ok) storage_error_.clear();
  else storage_error_ = error;
}

std::string Store::storage_error() {
  std::lock_guard<std::mutex> lock(error_mu_);
  return storage_error_;
}

std::uint64_t Store::free_bytes() const {
  struct statvfs v {};
  if (statvfs(dir_.c_str(), &v) != 0) return 0;
  return static_cast<std::uint64_t>(v.f_bavail) * v.f_frsize;
}

template <class F>
void Store::writing(F&& write) {
  try {
    write();
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kStorageFull) note_write(false, e.message());
    throw;
  }
  note_write(true);
}

void Store::insert_job(const JobRecord& j) {
  writing([&] {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_,
           "INSERT INTO jobs (id, kind, state, request, created_at, started_at, finished_at, stage, fraction, "
           "metrics, error, attempts, estimate) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)");
    s.text(1, j.id).text(2, j.kind).text(3, job_state_name(j.state)).text(4, dump_json(j.request));
    s.real(5, j.created_at).real(6, j.started_at).real(7, j.finished_at).text(8, j.stage).real(9, j.fraction);
    if (j.metrics.is_null()) s.null(10); else s.text(10, dump_json(j.metrics));
    if (j.error.is_null()) s.null(11); else s.text(11, dump_json(j.error));
    s.integer(12, j.attempts);
    if (j.estimate.is_null()) s.null(13); else s.text(13, dump_json(j.estimate));
    s.step();
  });
}

void Store::update_job(const JobRecord& j) {
  writing([&] {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_,
           "UPDATE jobs SET state=?2, started_at=?3, finished_at=?4, stage=?5, fraction=?6, metrics=?7, error=?8, "
           "attempts=?9 WHERE id=?1");
    bind_progress(s, j);
    s.step();
  });
}

void Store::finish_job(const JobRecord& j, const Json* result) {
  writing([&] {
    std::lock_guard<std::mutex> lock(mu_);
    exec("BEGIN");
    try {
      Stmt s(db_,
             "UPDATE jobs SET state=?2, started_at=?3, finished_at=?4, stage=?5, fraction=?6, metrics=?7, error=?8, "
             "attempts=?9, result=?10 WHERE id=?1");
      bind_progress(s, j);
      if (result) s.text(10, dump_json(*result)); else s.null(10);
      s.step();
      exec("COMMIT");
    } catch (...) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  });
}

std::optional<JobRecord> Store::get_job(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id=?1").c_str());
  s.text(1, id);
  if (!s.step()) return std::nullopt;
  return read_job(s);
}

std::optional<std::string> Store::get_result(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, "SELECT result FROM jobs WHERE id=?1");
  s.text(1, id);
  if (!s.step() || s.col_null(0)) return std::nullopt;
  return s.col_text(0);
}

std::vector<JobRecord> Store::list_jobs(std::optional<JobState> state, int limit, int offset) {
  std::lock_guard<std::mutex> lock(mu_);
  std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs" + (state ? " WHERE state=?3" : "") +
                    " ORDER BY created_at DESC, id DESC LIMIT ?1 OFFSET ?2";
  Stmt s(db_, sql.c_str());
  s.integer(1, limit).integer(2, offset);
  if (state) s.text(3, job_state_name(*state));
  std::vector<JobRecord> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

std::int64_t Store::count_jobs(std::optional<JobState> state) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, state ? "SELECT COUNT(*) FROM jobs WHERE state=?1" : "SELECT COUNT(*) FROM jobs");
  if (state) s.text(1, job_state_name(*state));
  s.step();
  return s.col_int(0);
}

std::vector<JobRecord> Store::jobs_in_state(JobState state) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE state=?1 ORDER BY created_at, id").c_str());
  s.text(1, job_state_name(state));
  std::vector<JobRecord> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

std::string Store::dataset_path(const std::string& id) const {
  return (fs::path(dir_) / "datasets" / (id + ".npz")).string();
}
std::string Store::model_path(const std::string& id) const { return (fs::path(dir_) / "models" / id).string(); }

void Store::write_file(const std::string& path, const std::function<void(const std::string& tmp)>& write) {
  // the temporary keeps the final name's extension (the npz writer goes by it)
  fs::path p(path);
  const std::string tmp = (p.parent_path() / (p.stem().string() + ".tmp" + p.extension().string())).string();
  writing([&] {
    try {
      write(tmp);
      std::error_code ec;
      fs::rename(tmp, path, ec);
      if (ec) throw Error(ErrorCode::kIo, "store", "cannot rename " + tmp + ": " + ec.message());
    } catch (...) {
      std::error_code ec;
      fs::remove_all(tmp, ec);
      throw;
    }
  });
}

void Store::insert_artifact(const std::string& table, const ArtifactRecord& rec) {
  check_table(table);
  writing([&] {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, ("INSERT INTO " + table + " (id, job_id, created_at, meta) VALUES (?1, ?2, ?3, ?4)").c_str());
    s.text(1, rec.id).text(2, rec.job_id).real(3, rec.created_at).text(4, dump_json(rec.meta));
    s.step();
  });
}

int Store::delete_artifacts_of_job(const std::string& job_id) {
  int n = 0;
  for (const char* table : {"datasets", "models"}) {
    std::vector<std::string> ids;
    {
      std::lock_guard<std::mutex> lock(mu_);
      Stmt s(db_, (std::string("SELECT id FROM ") + table + " WHERE job_id=?1").c_str());
      s.text(1, job_id);
      while (s.step()) ids.push_back(s.col_text(0));
    }
    for (const auto& id : ids) {
      std::error_code ec;
      fs::remove_all(std::string(table) == "datasets" ? dataset_path(id) : model_path(id), ec);
      std::lock_guard<std::mutex> lock(mu_);
      Stmt s(db_, (std::string("DELETE FROM ") + table + " WHERE id=?1").c_str());
      s.text(1, id);
      s.step();
      ++n;
    }
  }
  return n;
}

bool Store::delete_artifact(const std::string& table, const std::string& id) {
  RCNAV_ASSERT(table == "datasets" || table == "models");
  {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, ("DELETE FROM " + table + " WHERE id=?1").c_str());
    s.text(1, id);
    s.step();
    if (sqlite3_changes(db_) == 0) return false;
  }
  // the row first: a file without a row is an orphan the next start removes, never the reverse
  std::error_code ec;
  fs::remove_all(table == "datasets" ? dataset_path(id) : model_path(id), ec);
  return true;
}

int Store::remove_orphan_files() {
  int n = 0;
  for (const char* table : {"datasets", "models"}) {
    std::error_code ec;
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(fs::path(dir_) / table, ec)) entries.push_back(e.path());
    for (const auto& p : entries) {
      // datasets/<id>.npz, models/<id>; anything else (a .tmp, a file of a lost row) goes
      std::string name = p.filename().string();
      std::string id = std::string(table) == "datasets" && p.extension() == ".npz" ? p.stem().string() : name;
      bool keep = name.find(".tmp") == std::string::npos && get_artifact(table, id).has_value();
      if (!keep) {
        fs::remove_all(p, ec);
        ++n;
      }
    }
  }
  return n;
}

std::optional<ArtifactRecord> Store::get_artifact(const std::string& table, const std::string& id) {
  check_table(table);
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, ("SELECT id, job_id, created_at, meta FROM " + table + " WHERE id=?1").c_str());
  s.text(1, id);
  if (!s.step()) return std::nullopt;
  return ArtifactRecord{s.col_text(0), s.col_text(1), s.col_real(2), json_or_null(s.col_text(3))};
}

std::vector<ArtifactRecord> Store::list_artifacts(const std::string& table, int limit, int offset) {
  check_table(table);
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, ("SELECT id, job_id, created_at, meta FROM " + table +
               " ORDER BY created_at DESC, id DESC LIMIT ?1 OFFSET ?2").c_str());
  s.integer(1, limit).integer(2, offset);
  std::vector<ArtifactRecord> out;
  while (s.step()) out.push_back({s.col_text(0), s.col_text(1), s.col_real(2), json_or_null(s.col_text(3))});
  return out;
}

std::int64_t Store::count_artifacts(const std::string& table) {
  check_table(table);
  std::lock_guard<std::mutex> lock(mu_);
  Stmt s(db_, ("SELECT COUNT(*) FROM " + table).c_str());
  s.step();
  return s.col_int(0);
}

}  // namespace rcnav::server
