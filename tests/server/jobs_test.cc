// The job manager on a temporary store, without HTTP: queue order with one worker, two workers at
// once, the queue capacity, cancel (queued, running, finished, unknown), shutdown re-queueing a
// running job, and recovery after a restart (running jobs re-queued or failed, queued jobs parsed
// again from their stored canonical request, a stored request that no longer parses).
#include "rcnav/server/jobs.h"

#include <gtest/gtest.h>

#include <functional>
#include <tuple>

#include "rcnav/core/rng.h"
#include "server_fixture.h"

namespace rcnav::server {
namespace {

using testing::TempDir;
using testing::test_experiment;
using testing::test_options;

PreparedJob experiment_job(Store& store, const ServiceOptions& o, int runs, int work_ms, std::uint64_t seed = 7) {
  return prepare_job({{"kind", "experiment"}, {"config", test_experiment(runs, work_ms, seed)}}, o.limits, store);
}

// polls until the job is in `state` (any terminal state when empty)
JobRecord wait_for(JobManager& m, const std::string& id, const std::string& state = "", double timeout_s = 20) {
  auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    auto j = m.get(id);
    if (j && (state.empty() ? is_terminal(j->state) : job_state_name(j->state) == state)) return *j;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
      ADD_FAILURE() << "job " << id << " did not reach '" << state << "'";
      return j ? *j : JobRecord{};
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// the test kind's metric: the mean over runs of the mean of 1000 uniforms keyed by (seed, 99, run)
double expected_mean(std::uint64_t seed, int runs) {
  double total = 0;
  for (int r = 0; r < runs; ++r) {
    RngStream s(make_key(seed, 99, static_cast<std::uint64_t>(r)));
    double m = 0;
    for (int i = 0; i < 1000; ++i) m += s.uniform();
    total += m / 1000;
  }
  return total / runs;
}

// a started manager on a fresh store, with the test options changed by `tweak`
struct Started {
  TempDir dir;
  ServiceOptions o;
  Store store;
  JobManager m;
  explicit Started(const std::function<void(ServiceOptions&)>& tweak = {})
      : o(options(dir, tweak)), store(dir.str()), m(o, store) {
    m.start();
  }
  static ServiceOptions options(const TempDir& d, const std::function<void(ServiceOptions&)>& tweak) {
    ServiceOptions o = test_options(d.str());
    if (tweak) tweak(o);
    return o;
  }
};

TEST(JobManager, OneWorkerRunsTheQueueInOrder) {
  Started p;
  auto [o, store, m] = std::tie(p.o, p.store, p.m);  // references
  std::vector<std::string> ids;
  for (std::uint64_t seed : {3, 4, 5}) ids.push_back(m.submit(experiment_job(store, o, 2, 20, seed)).id);
  std::vector<JobRecord> done;
  for (const auto& id : ids) done.push_back(wait_for(m, id));
  for (std::size_t i = 0; i < done.size(); ++i) {
    ASSERT_EQ(done[i].state, JobState::kSucceeded) << done[i].error.dump();
    EXPECT_EQ(done[i].attempts, 1);
    EXPECT_NEAR(done[i].metrics["mean"]["mean"].get<double>(), expected_mean(3 + i, 2), 1e-15);
    // the stored request is the canonical one, the estimate is kept with it
    auto stored = store.get_job(ids[i]);
    EXPECT_EQ(stored->request["kind"], "experiment");
    EXPECT_EQ(stored->request["source"], "inline");
    EXPECT_EQ(stored->request["config"]["threads"], 0);
    EXPECT_TRUE(stored->estimate.is_object());
  }
  // one worker: each job started after the previous one finished
  EXPECT_GE(done[1].started_at, done[0].finished_at);
  EXPECT_GE(done[2].started_at, done[1].finished_at);
  JobStats st = m.stats();
  EXPECT_EQ(st.by_state["succeeded"], 3);
  EXPECT_EQ(st.duration_count, 3);
  EXPECT_EQ(st.workers, 1);
  m.shutdown(1);
}

TEST(JobManager, TwoWorkersRunTwoJobsAtOnce) {
  Started p([](ServiceOptions& o) { o.workers = 2; });
  auto [o, store, m] = std::tie(p.o, p.store, p.m);  // references
  std::string a = m.submit(experiment_job(store, o, 1, 3000)).id;
  std::string b = m.submit(experiment_job(store, o, 1, 3000)).id;
  wait_for(m, a, "running");
  wait_for(m, b, "running");
  EXPECT_EQ(m.stats().running, 2);
  m.cancel(a);
  m.cancel(b);
  EXPECT_EQ(wait_for(m, a).state, JobState::kCancelled);
  EXPECT_EQ(wait_for(m, b).state, JobState::kCancelled);
  m.shutdown(1);
}

TEST(JobManager, CapacityAndCancel) {
  Started p([](ServiceOptions& o) { o.queue_capacity = 2; });
  auto [o, store, m] = std::tie(p.o, p.store, p.m);  // references
  std::string running = m.submit(experiment_job(store, o, 1, 5000)).id;
  wait_for(m, running, "running");
  std::string q1 = m.submit(experiment_job(store, o, 1, 10)).id;
  std::string q2 = m.submit(experiment_job(store, o, 1, 10)).id;
  EXPECT_THROW(m.submit(experiment_job(store, o, 1, 10)), QueueFull);
  EXPECT_EQ(m.stats().queued, 2);

  // a queued job is cancelled at once, in the store too
  JobRecord c = m.cancel(q1);
  EXPECT_EQ(c.state, JobState::kCancelled);
  EXPECT_EQ(store.get_job(q1)->state, JobState::kCancelled);
  EXPECT_EQ(m.stats().queued, 1);
  // a running one at its next step
  JobRecord r = m.cancel(running);
  EXPECT_EQ(r.state, JobState::kRunning);
  EXPECT_EQ(wait_for(m, running).state, JobState::kCancelled);
  // the queue goes on
  EXPECT_EQ(wait_for(m, q2).state, JobState::kSucceeded);
  EXPECT_THROW(m.cancel(q2), AlreadyFinished);
  try {
    m.cancel("job_nope");
    ADD_FAILURE() << "no error for an unknown id";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_EQ(e.field(), "id");
  }
  m.shutdown(1);
  EXPECT_THROW(m.submit(experiment_job(store, o, 1, 10)), ShuttingDown);
}

TEST(JobManager, ShutdownRequeuesARunningJobAndTheNextStartRunsIt) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  std::string id;
  {
    Store store(dir.str());
    JobManager m(o, store);
    m.start();
    id = m.submit(experiment_job(store, o, 1, 60000)).id;
    wait_for(m, id, "running");
    m.shutdown(0);  // no grace: cancelled and put back
    auto j = store.get_job(id);
    EXPECT_EQ(j->state, JobState::kQueued);
    EXPECT_EQ(j->stage, "requeued");
    EXPECT_EQ(j->attempts, 0);  // an operator's stop does not count against --max-attempts
  }
  // the next start runs it again (its first counted attempt), from its stored canonical request
  Store store(dir.str());
  JobManager m(o, store);
  m.start();
  JobRecord j = wait_for(m, id, "running");
  EXPECT_EQ(j.attempts, 1);
  m.cancel(id);
  EXPECT_EQ(wait_for(m, id).state, JobState::kCancelled);
  m.shutdown(1);
}

TEST(JobManager, RecoveryAfterARestart) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  std::string was_running, was_queued, unparsable;
  {
    Store store(dir.str());
    // rows as a previous process left them: one running (it died), one queued, one whose stored
    // request no longer parses
    auto row = [&](const std::string& id, JobState st, const Json& request, double t) {
      JobRecord j;
      j.id = id;
      j.kind = request.value("kind", "");
      j.state = st;
      j.request = request;
      j.created_at = t;
      j.attempts = st == JobState::kRunning ? 1 : 0;
      store.insert_job(j);
    };
    was_running = "job_running";
    was_queued = "job_queued";
    unparsable = "job_unparsable";
    row(was_running, JobState::kRunning, experiment_job(store, o, 2, 5, 11).request->to_json(), 1);
    row(was_queued, JobState::kQueued, experiment_job(store, o, 3, 5, 12).request->to_json(), 2);
    row(unparsable, JobState::kQueued, {{"kind", "simulate"}, {"environment", "e1"}, {"max_steps", 5}}, 3);
  }
  Store store(dir.str());
  JobManager m(o, store);
  m.start();
  JobRecord r = wait_for(m, was_running);
  JobRecord q = wait_for(m, was_queued);
  ASSERT_EQ(r.state, JobState::kSucceeded) << r.error.dump();
  ASSERT_EQ(q.state, JobState::kSucceeded) << q.error.dump();
  EXPECT_EQ(r.attempts, 2);  // started once before the crash, once now
  EXPECT_EQ(q.attempts, 1);
  EXPECT_NEAR(r.metrics["mean"]["mean"].get<double>(), expected_mean(11, 2), 1e-15);
  EXPECT_NEAR(q.metrics["mean"]["mean"].get<double>(), expected_mean(12, 3), 1e-15);
  EXPECT_LE(r.started_at, q.started_at);  // oldest first
  JobRecord u = *store.get_job(unparsable);
  EXPECT_EQ(u.state, JobState::kFailed);
  EXPECT_EQ(u.error["field"], "max_steps");
  EXPECT_EQ(u.error["code"], "invalid_argument");
  m.shutdown(1);
}

TEST(JobManager, RecoveryWithTheFailPolicy) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  o.interrupted = InterruptedPolicy::kFail;
  {
    Store store(dir.str());
    JobRecord j;
    j.id = "job_died";
    j.kind = "experiment";
    j.state = JobState::kRunning;
    j.request = experiment_job(store, o, 1, 5).request->to_json();
    j.created_at = 1;
    store.insert_job(j);
  }
  Store store(dir.str());
  JobManager m(o, store);
  m.start();
  JobRecord j = *store.get_job("job_died");
  EXPECT_EQ(j.state, JobState::kFailed);
  EXPECT_EQ(j.error["code"], "interrupted");
  EXPECT_GT(j.finished_at, 0);
  m.shutdown(1);
}

}  // namespace
}  // namespace rcnav::server
