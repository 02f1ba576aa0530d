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
dofile("bench/stats.lua")
local i = 0

request = function()
  i = i % #bodies + 1
  local b = bodies[i]
  return wrk.format("POST", b[1], {["Content-Type"] = "application/json"}, b[2])
end

