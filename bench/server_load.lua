-- wrk script for bench/server_load.sh: one line of figures per run (requests, non-2xx answers,
-- latency percentiles, socket errors incl. timeouts), so the two configurations print side by side.
local bad = 0
response = function(status, headers, body)
  if status >= 300 then bad = bad + 1 end
end

done = function(summary, latency, requests)
  local e = summary.errors
  io.write(string.format(
    "RESULT requests=%d non2xx=%d p50_ms=%.2f p99_ms=%.2f max_ms=%.2f timeouts=%d connect_errors=%d read_errors=%d\n",
    summary.requests, bad, latency:percentile(50) / 1000, latency:percentile(99) / 1000, latency.max / 1000,
    e.timeout, e.connect, e.read))
end
