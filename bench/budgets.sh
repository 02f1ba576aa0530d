#!/usr/bin/env bash
# The server's budgets under load (issue 18), from second processes on loopback (wrk):
#   1. 64 connections for 30 s on a run route (the activities' mix, bench/load.lua) and
#      then on a model route (the damped-oscillator example through /api/models/run);
#   2. 400 connections sending expensive requests for 20 s (a model run of 1.9·10⁵ fixed
#      steps, each with 300 sines in its force: about 3.5 s of computation) while 4 more
#      connections ask for cheap things (a parameter table, and a run) and are timed;
#   3. 1200 models with unique 61 kB names, one after the other;
# with the server's resident memory (RSS) before and after each phase.
# Usage: bash bench/budgets.sh [PORT]
set -euo pipefail
cd "$(dirname "$0")/.."
port="${1:-8182}"
command -v wrk >/dev/null || { export DEBIAN_FRONTEND=noninteractive; apt-get install -y -qq wrk; }
cargo build --release -q -p dynlab
./target/release/dynlab serve --addr "127.0.0.1:$port" > /tmp/dynlab-budgets-serve.log 2>&1 &
server=$!
work=$(mktemp -d)
trap 'kill $server 2>/dev/null || true; rm -rf "$work"' EXIT
url="http://127.0.0.1:$port"
for _ in $(seq 50); do curl -s "$url/api/activities" >/dev/null && break; sleep 0.1; done
rss() { echo "$(($(awk '/VmRSS/ {print $2}' /proc/$server/status) / 1024)) MB"; }
report() { grep -E "^(requests|throughput|statuses)" | sed 's/^/   /'; }
python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
model = open("models/damped-oscillator.toml").read()
json.dump({"model": model, "samples": 200}, open(f"{work}/model.json", "w"))
force = " + ".join(f"sin(x + {k})" for k in range(300))
# Without units: the sine of a length is refused (the model's dimension check).
slow = ('[model]\nid = "slow"\nt_end = "190 s"\n[params]\na = 0.001\n'
        '[state]\nx = 1\nv = 0\n[equations]\n"x\'" = "v"\n'
        f'"v\'" = "-a*({force})"\n')
json.dump({"model": slow, "method": "rk4", "dt": 1e-3, "samples": 50},
          open(f"{work}/costly.json", "w"))
json.dump({"samples": 200}, open(f"{work}/cheap-run.json", "w"))
PY
echo "== $(nproc) cores, $(date -u +%FT%TZ), dynlab $(git rev-parse --short HEAD); server at rest: $(rss)"
echo "== 1a. run route: 64 connections, 30 s"
wrk -t2 -c64 -d30s --latency -s bench/load.lua "$url" | report
echo "   server: $(rss)"
echo "== 1b. model route (/api/models/run, damped oscillator): 64 connections, 30 s"
wrk -t2 -c64 -d30s --latency -s bench/route.lua "$url" -- POST /api/models/run "$work/model.json" | report
echo "   server: $(rss)"
echo "== 2. 400 connections of expensive model runs for 20 s, beside 2 + 2 connections of cheap requests"
wrk -t2 -c400 -d20s --timeout 15s -s bench/route.lua "$url" -- POST /api/models/run "$work/costly.json" > "$work/costly.txt" &
costly=$!
sleep 2
# Both cheap loads during the flood, for 15 of its 20 s.
# They come from the flooder's address (loopback) but with a session cookie: another
# client, as a signed-in student behind the same NAT would be.
wrk -t1 -c2 -d15s --latency -s bench/route.lua "$url" -- GET /api/activities/pendulum-g - cheap-client > "$work/table.txt" &
table=$!
wrk -t1 -c2 -d15s --timeout 15s --latency -s bench/route.lua "$url" -- POST /api/activities/pendulum-g/run "$work/cheap-run.json" cheap-client > "$work/run.txt" &
run=$!
wait $costly $table $run
echo "   the expensive runs:"; report < "$work/costly.txt"
echo "   meanwhile, a parameter table (GET /api/activities/pendulum-g):"; report < "$work/table.txt"
echo "   meanwhile, a pendulum-g run:"; report < "$work/run.txt"
echo "   server just after: $(rss)"
sleep 30
code=$(curl -s -o /dev/null -w '%{http_code} in %{time_total} s' -H 'Content-Type: application/json' -d '{}' "$url/api/activities/pendulum-g/run")
echo "   30 s later: a run answers $code; server: $(rss)"
echo "== 3. 1200 models with unique 61 kB names"
python3 - "$url" <<'PY'
import json, sys, time, urllib.request
url = sys.argv[1]
model = open("models/damped-oscillator.toml").read()
filler = "x" * (61 * 1024)
codes = {}
t0 = time.time()
for k in range(1200):
    text = model.replace('meaning = "mass"', f'meaning = "mass {k} {filler}"', 1)
    req = urllib.request.Request(f"{url}/api/models/detail", json.dumps({"model": text}).encode(),
                                 {"Content-Type": "application/json"})
    try:
        status = urllib.request.urlopen(req).status
    except urllib.error.HTTPError as e:
        status = e.code
    codes[status] = codes.get(status, 0) + 1
print(f"   answers {codes} in {time.time() - t0:.1f} s")
PY
echo "   server: $(rss)"
