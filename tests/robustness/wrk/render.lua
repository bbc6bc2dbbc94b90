-- POST a small default scene to /v1/render; count responses by status and 503s without
-- Retry-After; print them as JSON at the end (one line starting with "STATUS ").
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local n = 0
local threads = {}

function setup(thread)
  table.insert(threads, thread)
end

function init(args)
  counts = {}
  no_retry_after = 0
end

function request()
  n = n + 1
  -- A different background each time: every request renders (no PNG cache hit).
  local body = string.format('{"width": 64, "height": 64, "background": [0, 0, %.6f]}', (n % 100000) / 100000)
  return wrk.format(nil, "/v1/render", nil, body)
end

function response(status, headers, body)
  counts[status] = (counts[status] or 0) + 1
  if status == 503 and headers["Retry-After"] == nil and headers["retry-after"] == nil then
    no_retry_after = no_retry_after + 1
  end
end

function done(summary, latency, requests)
  local total = {}
  local missing = 0
  for _, t in ipairs(threads) do
    local c = t:get("counts")
    for k, v in pairs(c) do total[k] = (total[k] or 0) + v end
    missing = missing + t:get("no_retry_after")
  end
  local parts = {}
  for k, v in pairs(total) do table.insert(parts, string.format('"%d": %d', k, v)) end
  io.write(string.format('STATUS {"counts": {%s}, "no_retry_after": %d, "p50_ms": %.2f, "p99_ms": %.2f, "requests": %d, "seconds": %.2f, "socket_errors": %d}\n',
    table.concat(parts, ", "), missing, latency:percentile(50) / 1000, latency:percentile(99) / 1000,
    summary.requests, summary.duration / 1e6,
    summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout))
end
