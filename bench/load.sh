#!/usr/bin/env bash
# Load test of `dynlab serve` from a second process on loopback (wrk, Debian's package):
#   1. 64 connections for 30 s on a mix of activity runs (bench/load.lua);
#   2. 4× the server's in-flight limit (256 runs) of connections for 15 s: the excess must
#      be refused with clean 503s, the server must not crash,
#   3. and then recover: a third, normal run afterwards.
# Usage: bash bench/load.sh [PORT]    (installs wrk with apt-get when missing)
set -euo pipefail
cd "$(dirname "$0")/.."
port="${1:-8181}"
command -v wrk >/dev/null || { export DEBIAN_FRONTEND=noninteractive; apt-get install -y -qq wrk; }
cargo build --release -q -p dynlab
if curl -s -o /dev/null "http://127.0.0.1:$port/"; then
  echo "port $port already answers (another server?): stop it or pass another port" >&2
  exit 1
fi
./target/release/dynlab serve --addr "127.0.0.1:$port" > /tmp/dynlab-load-serve.log 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 50); do curl -s "http://127.0.0.1:$port/api/activities" >/dev/null && break; sleep 0.1; done
kill -0 $server 2>/dev/null || { echo "dynlab serve did not start:" >&2; cat /tmp/dynlab-load-serve.log >&2; exit 1; }
echo "== $(nproc) cores, $(date -u +%FT%TZ), dynlab $(git rev-parse --short HEAD)"
echo "== 1. 64 connections, 30 s"
wrk -t2 -c64 -d30s --latency -s bench/load.lua "http://127.0.0.1:$port" | grep -E "^(requests|throughput|statuses)"
echo "== 2. 1024 connections (4 × the 256-run limit), 15 s"
ulimit -n 4096 || true
# wrk waits 10 s for an answer here, the server's own limit per run: every request is
# answered, 200 or 503, within it (with wrk's default 2 s, admitted runs slowed by the
# flood of refusals would be counted as client timeouts).
wrk -t2 -c1024 -d15s --timeout 10s --latency -s bench/load.lua "http://127.0.0.1:$port" | grep -E "^(requests|throughput|statuses)"
code=$(curl -s -o /dev/null -w '%{http_code}' -H 'Content-Type: application/json' -d '{}' "http://127.0.0.1:$port/api/activities/pendulum-g/run")
echo "   after the overload: a run answers $code; server alive: $(kill -0 $server 2>/dev/null && echo yes || echo NO)"
echo "== 3. recovery: 64 connections, 10 s"
wrk -t2 -c64 -d10s -s bench/load.lua "http://127.0.0.1:$port" | grep -E "^(requests|throughput|statuses)"
