-- wrk script: a mix of activity runs, as a class would send them (each default run,
-- and a few with parameters changed), POSTed to the JSON API. Counts non-2xx answers
-- by status so the report can tell 503s (refused cleanly) from failures.
local bodies = {
  {"/api/activities/elastic-pendulum/run", '{"params": {"k": "12 N/m"}, "samples": 200}'},
  {"/api/activities/whirling-mass/run", '{"samples": 200}'},
  {"/api/activities/spring-throw/run", '{"params": {"vy2": 12}, "samples": 200}'},
  {"/api/activities/pendulum-g/run", '{"params": {"theta0": "20 deg"}, "samples": 200}'},
  {"/api/activities/stacked-balls/run", '{"samples": 200}'},
  {"/api/activities/ballistic-pendulum/run", '{"samples": 200}'},
  {"/api/activities/slider-crank/run", '{"samples": 200}'},
  {"/api/activities/elastic-pendulum/run", '{"method": "rk4", "dt": 0.002, "samples": 200}'},
}
local i = 0
local threads = {}

function setup(thread)
  table.insert(threads, thread)
end

function init(args)
  statuses = {}
end

request = function()
  i = i % #bodies + 1
  local b = bodies[i]
  return wrk.format("POST", b[1], {["Content-Type"] = "application/json"}, b[2])
end

response = function(status, headers, body)
  statuses[status] = (statuses[status] or 0) + 1
end

done = function(summary, latency, requests)
  io.write(string.format("requests %d, errors: connect %d, read %d, write %d, timeout %d, non-2xx %d\n",
    summary.requests, summary.errors.connect, summary.errors.read, summary.errors.write,
    summary.errors.timeout, summary.errors.status))
  io.write(string.format("throughput %.1f req/s, latency p50 %.1f ms, p90 %.1f ms, p99 %.1f ms, max %.1f ms\n",
    summary.requests / (summary.duration / 1e6),
    latency:percentile(50) / 1e3, latency:percentile(90) / 1e3,
    latency:percentile(99) / 1e3, latency.max / 1e3))
  local total = {}
  for _, t in ipairs(threads) do
    for status, n in pairs(t:get("statuses")) do
      total[status] = (total[status] or 0) + n
    end
  end
  local parts = {}
  for status, n in pairs(total) do
    table.insert(parts, string.format("%s: %d", status, n))
  end
  table.sort(parts)
  io.write("statuses " .. table.concat(parts, ", ") .. "\n")
end
