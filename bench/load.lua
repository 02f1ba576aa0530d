-- wrk script: a mix of activity runs, as a class would send them (each default run,
-- and a few with parameters changed), POSTed to the JSON API. Counts non-2xx answers
-- by status so the report can tell 503s (refused cleanly) from failures. Each request
-- carries a session cookie of its own, as if from a class of browsers: from one address
-- without one they would all be one client, held to its 8 runs at once (the server's
-- limit per client; one address holds at most half the places whatever its cookies).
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
local i, n = 0, 0

request = function()
  i = i % #bodies + 1
  local b = bodies[i]
  n = n + 1
  local cookie = string.format("dynlab_session=load-%d-%d", thread_id or 0, n)
  return wrk.format("POST", b[1], {["Content-Type"] = "application/json", ["Cookie"] = cookie}, b[2])
end

