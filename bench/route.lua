-- wrk script: one route and one body, from the arguments after `--`:
--   wrk ... -s bench/route.lua URL -- METHOD PATH [BODY-FILE [SESSION]]
-- A body is POSTed as JSON; SESSION, if given and not "-", is sent as the session
-- cookie (another client than the same address without one). Counts answers by status
-- (bench/stats.lua).
dofile("bench/stats.lua")
local method, path, body, session = "GET", "/", nil, nil

function init_args(args)
  method, path = args[1] or "GET", args[2] or "/"
  if args[4] and args[4] ~= "-" then session = args[4] end
  if args[3] and args[3] ~= "-" then
    local f = assert(io.open(args[3], "rb"))
    body = f:read("*a")
    f:close()
  end
end

request = function()
  local headers = {}
  if body then headers["Content-Type"] = "application/json" end
  if session then headers["Cookie"] = "dynlab_session=" .. session end
  return wrk.format(method, path, headers, body)
end
