// The Prometheus text exposition (GET /metrics) of the job counters.
#include <sstream>

#include "service_impl.h"

namespace rcnav::server {

std::string metrics_text(const JobStats& s) {
  std::ostringstream o;
  o << "# HELP rcnav_jobs Jobs in the store by state.\n# TYPE rcnav_jobs gauge\n";
  for (const auto& [st, n] : s.by_state) o << "rcnav_jobs{state=\"" << st << "\"} " << n << "\n";
  o << "# HELP rcnav_queue_length Jobs waiting for a worker.\n# TYPE rcnav_queue_length gauge\n"
    << "rcnav_queue_length " << s.queued << "\n";
  o << "# HELP rcnav_queue_capacity Largest queue before 429.\n# TYPE rcnav_queue_capacity gauge\n"
    << "rcnav_queue_capacity " << s.queue_capacity << "\n";
  o << "# HELP rcnav_jobs_running Jobs running now.\n# TYPE rcnav_jobs_running gauge\n"
    << "rcnav_jobs_running " << s.running << "\n";
  o << "# HELP rcnav_workers Size of the worker pool.\n# TYPE rcnav_workers gauge\n"
    << "rcnav_workers " << s.workers << "\n";
  o << "# HELP rcnav_job_duration_seconds Run time of finished jobs (since this start).\n"
    << "# TYPE rcnav_job_duration_seconds histogram\n";
  for (std::size_t b = 0; b < s.duration_buckets.size(); ++b)
    o << "rcnav_job_duration_seconds_bucket{le=\"" << s.duration_buckets[b] << "\"} " << s.duration_counts[b] << "\n";
  o << "rcnav_job_duration_seconds_bucket{le=\"+Inf\"} " << s.duration_counts.back() << "\n"
    << "rcnav_job_duration_seconds_sum " << s.duration_sum << "\n"
    << "rcnav_job_duration_seconds_count " << s.duration_count << "\n";
  o << "# HELP rcnav_reservoir_steps_total Reservoir steps (x runs) computed by jobs.\n"
    << "# TYPE rcnav_reservoir_steps_total counter\nrcnav_reservoir_steps_total " << s.reservoir_steps << "\n";
  o << "# HELP rcnav_reservoir_steps_per_second Reservoir steps per second of the last job that ran one.\n"
    << "# TYPE rcnav_reservoir_steps_per_second gauge\nrcnav_reservoir_steps_per_second "
    << s.reservoir_steps_per_second << "\n";
  o << "# HELP rcnav_simulator_steps_total Robot steps simulated by jobs.\n"
    << "# TYPE rcnav_simulator_steps_total counter\nrcnav_simulator_steps_total " << s.sim_steps << "\n";
  return o.str();
}

}  // namespace rcnav::server
