-- wrk script: one route and one body, from the arguments after `--`:
--   wrk ... -s bench/route.lua URL -- METHOD PATH [BODY-FILE]
-- A body is POSTed as JSON. Counts answers by status (bench/stats.lua).
dofile("bench/stats.lua")
local method, path, body = "GET", "/", nil

function init_args(args)
  method, path = args[1] or "GET", args[2] or "/"
  if args[3] then
    local f = assert(io.open(args[3], "rb"))
    body = f:read("*a")
    f:close()
  end
end

request = function()
  local headers = {}
  if body then headers["Content-Type"] = "application/json" end
  return wrk.format(method, path, headers, body)
end
