-- wrk script: a burst of job submissions (POST /v1/jobs, a tiny simulate job each). With a small
-- queue most answers are 429 (queue full) — that is the point: admission must stay cheap.
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '{"kind": "simulate", "environment": "e1", "steps": 200}'

local counts = {}
response = function(status, headers, body)
  counts[status] = (counts[status] or 0) + 1
end

done = function(summary, latency, requests)
  io.write(string.format("requests %d, p50 %.2f ms, p99 %.2f ms\n", summary.requests,
                         latency:percentile(50) / 1000, latency:percentile(99) / 1000))
end
