// The durable store on a temporary SQLite file: jobs (insert, get, update, finish with a result,
// list with state filter / limit / offset / ordering, counts, recovery order), artifacts, and the
// migration of a database made before the estimate column existed.
#include "rcnav/server/store.h"

#include <sqlite3.h>

#include <gtest/gtest.h>

#include "server_fixture.h"

namespace rcnav::server {
namespace {

using testing::TempDir;

JobRecord job(const std::string& id, double created, JobState st = JobState::kQueued) {
  JobRecord j;
  j.id = id;
  j.kind = "simulate";
  j.state = st;
  j.request = {{"kind", "simulate"}, {"environment", "e1"}, {"steps", 100}};
  j.created_at = created;
  return j;
}

TEST(Store, InsertGetUpdateFinish) {
  TempDir dir;
  Store s(dir.str());
  JobRecord j = job("job_a", 100.5);
  j.estimate = {{"work_flops", 1.5e9}, {"peak_bytes", 2048}};
  s.insert_job(j);
  auto got = s.get_job("job_a");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->kind, "simulate");
  EXPECT_EQ(got->state, JobState::kQueued);
  EXPECT_EQ(got->request, j.request);
  EXPECT_EQ(got->created_at, 100.5);
  EXPECT_EQ(got->estimate["work_flops"], 1.5e9);
  EXPECT_TRUE(got->metrics.is_null());
  EXPECT_FALSE(s.get_job("job_missing"));

  j.state = JobState::kRunning;
  j.started_at = 101;
  j.stage = "simulate";
  j.fraction = 0.25;
  j.attempts = 1;
  s.update_job(j);
  got = s.get_job("job_a");
  EXPECT_EQ(got->state, JobState::kRunning);
  EXPECT_EQ(got->stage, "simulate");
  EXPECT_EQ(got->fraction, 0.25);
  EXPECT_EQ(got->attempts, 1);
  EXPECT_FALSE(s.get_result("job_a"));

  j.state = JobState::kSucceeded;
  j.finished_at = 103;
  j.metrics = {{"steps", 100}};
  Json result = {{"kind", "simulate"}, {"datasets", {"ds_1"}}};
  s.finish_job(j, &result);
  got = s.get_job("job_a");
  EXPECT_EQ(got->state, JobState::kSucceeded);
  EXPECT_EQ(got->metrics["steps"], 100);
  EXPECT_EQ(got->finished_at, 103);
  EXPECT_EQ(got->estimate["peak_bytes"], 2048);  // kept by updates
  ASSERT_TRUE(s.get_result("job_a"));
  EXPECT_EQ(Json::parse(*s.get_result("job_a")), result);
}

TEST(Store, ListOrderingLimitOffsetAndCounts) {
  TempDir dir;
  Store s(dir.str());
  // created out of order; two share a time (ordered by id then, newest first = larger id)
  s.insert_job(job("job_c", 30, JobState::kSucceeded));
  s.insert_job(job("job_a", 10, JobState::kQueued));
  s.insert_job(job("job_d", 30, JobState::kQueued));
  s.insert_job(job("job_b", 20, JobState::kFailed));
  s.insert_job(job("job_e", 5, JobState::kQueued));

  auto ids = [](const std::vector<JobRecord>& v) {
    std::vector<std::string> out;
    for (const auto& j : v) out.push_back(j.id);
    return out;
  };
  EXPECT_EQ(ids(s.list_jobs(std::nullopt, 10, 0)),
            (std::vector<std::string>{"job_d", "job_c", "job_b", "job_a", "job_e"}));
  EXPECT_EQ(ids(s.list_jobs(std::nullopt, 2, 1)), (std::vector<std::string>{"job_c", "job_b"}));
  EXPECT_EQ(ids(s.list_jobs(std::nullopt, 3, 4)), (std::vector<std::string>{"job_e"}));
  EXPECT_EQ(ids(s.list_jobs(JobState::kQueued, 10, 0)), (std::vector<std::string>{"job_d", "job_a", "job_e"}));
  EXPECT_EQ(s.count_jobs(std::nullopt), 5);
  EXPECT_EQ(s.count_jobs(JobState::kQueued), 3);
  EXPECT_EQ(s.count_jobs(JobState::kCancelled), 0);
  // recovery order: oldest first
  EXPECT_EQ(ids(s.jobs_in_state(JobState::kQueued)), (std::vector<std::string>{"job_e", "job_a", "job_d"}));
}

TEST(Store, ArtifactsAndTheirTables) {
  TempDir dir;
  Store s(dir.str());
  s.insert_artifact("datasets", {"ds_1", "job_a", 1, {{"steps", 3000}, {"environment", "e1"}}});
  s.insert_artifact("datasets", {"ds_2", "job_b", 2, {{"steps", 10}}});
  s.insert_artifact("models", {"mdl_1", "job_c", 3, {{"reservoir", {{"size", 80}}}}});
  EXPECT_EQ(s.get_artifact("datasets", "ds_1")->meta["steps"], 3000);
  EXPECT_EQ(s.get_artifact("datasets", "ds_1")->job_id, "job_a");
  EXPECT_FALSE(s.get_artifact("models", "ds_1"));
  EXPECT_EQ(s.count_artifacts("datasets"), 2);
  auto page = s.list_artifacts("datasets", 1, 0);
  ASSERT_EQ(page.size(), 1u);
  EXPECT_EQ(page[0].id, "ds_2");  // newest first
  EXPECT_THROW(s.get_artifact("jobs; DROP TABLE jobs", "x"), Error);
  EXPECT_EQ(s.dataset_path("ds_1"), (std::filesystem::path(dir.str()) / "datasets" / "ds_1.npz").string());
}

TEST(Store, ReopensWhatItWroteAndMigratesAnOldDatabase) {
  TempDir dir;
  {
    Store s(dir.str());
    s.insert_job(job("job_kept", 7));
  }
  {
    Store s(dir.str());
    ASSERT_TRUE(s.get_job("job_kept"));
    EXPECT_EQ(s.get_job("job_kept")->created_at, 7);
  }

  // a database of the version before the estimate column, with one job in it
  TempDir old;
  std::filesystem::create_directories(old.path);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((old.path / "rcnav.db").string().c_str(), &db), SQLITE_OK);
  const char* sql =
      "CREATE TABLE jobs (id TEXT PRIMARY KEY, kind TEXT NOT NULL, state TEXT NOT NULL, "
      "request TEXT NOT NULL, created_at REAL NOT NULL, started_at REAL NOT NULL DEFAULT 0, "
      "finished_at REAL NOT NULL DEFAULT 0, stage TEXT NOT NULL DEFAULT '', fraction REAL NOT NULL DEFAULT 0, "
      "metrics TEXT, error TEXT, result TEXT, attempts INTEGER NOT NULL DEFAULT 0);"
      "INSERT INTO jobs (id, kind, state, request, created_at) VALUES "
      "('job_old', 'simulate', 'succeeded', '{\"kind\":\"simulate\"}', 42);";
  ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);

  Store s(old.str());
  auto j = s.get_job("job_old");
  ASSERT_TRUE(j);
  EXPECT_EQ(j->created_at, 42);
  EXPECT_TRUE(j->estimate.is_null());
  JobRecord n = job("job_new", 43);
  n.estimate = {{"work_flops", 5.0}};
  s.insert_job(n);
  EXPECT_EQ(s.get_job("job_new")->estimate["work_flops"], 5.0);
  EXPECT_EQ(s.count_jobs(std::nullopt), 2);
}

}  // namespace
}  // namespace rcnav::server
