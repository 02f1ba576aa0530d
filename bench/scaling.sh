#!/usr/bin/env bash
# Throughput on 1 core and on 2: a what-if sweep (`dynlab sweep`, rayon: one thread per
# core it may use) and the server (`dynlab serve`: one worker per core it may use) under
# the load mix of bench/load.lua, 64 connections for 15 s from wrk.
# The cores are given with taskset. With one core the server runs on core 0 and wrk on
# core 1; with two, both share both cores (there is no third core for wrk), so the 2-core
# server figure carries wrk's own share of the CPU.
# Usage: bash bench/scaling.sh [PORT]    (installs wrk with apt-get when missing)
set -euo pipefail
cd "$(dirname "$0")/.."
port="${1:-8182}"
command -v wrk >/dev/null || { export DEBIAN_FRONTEND=noninteractive; apt-get install -y -qq wrk; }
cargo build --release -q -p dynlab
bin=./target/release/dynlab
echo "== $(nproc) cores, $(date -u +%FT%TZ), dynlab $(git rev-parse --short HEAD)"

sweep() { # CORES: seconds for a 2000-point sweep of spring-throw
  local t0 t1
  t0=$(date +%s.%N)
  taskset -c "$1" "$bin" sweep spring-throw --vary vy2=5..25:2000 --result distance > /dev/null
  t1=$(date +%s.%N)
  python3 -c "print(f'{$t1 - $t0:.3f}')"
}
for round in 1 2 3; do
  s1=$(sweep 0); s2=$(sweep 0,1)
  python3 -c "print(f'sweep, round $round: 1 core {2000/$s1:.0f} runs/s, 2 cores {2000/$s2:.0f} runs/s, ratio {$s1/$s2:.2f}')"
done

serve() { # SERVER_CORES WRK_CORES: "requests server-CPU-seconds" of a 15 s run
  taskset -c "$1" "$bin" serve --addr "127.0.0.1:$port" > /tmp/dynlab-scaling-serve.log 2>&1 &
  local server=$!
  for _ in $(seq 50); do curl -s "http://127.0.0.1:$port/api/activities" >/dev/null && break; sleep 0.1; done
  local cpu0 cpu1 n
  cpu0=$(awk '{print $14 + $15}' "/proc/$server/stat")
  n=$(taskset -c "$2" wrk -t1 -c64 -d15s -s bench/load.lua "http://127.0.0.1:$port" \
    | awk '/^requests/ {gsub(",", "", $2); print $2}')
  cpu1=$(awk '{print $14 + $15}' "/proc/$server/stat")
  echo "$n $(python3 -c "print(($cpu1 - $cpu0) / $(getconf CLK_TCK))")"
  kill "$server"
  wait "$server" 2>/dev/null || true
}
# With two cores wrk takes part of them, so the server's throughput is also given per
# second of the server's own CPU time: equal per-CPU-second figures mean that the server
# turns every core it gets into runs.
for round in 1 2; do
  read -r n1 c1 <<< "$(serve 0 1)"
  read -r n2 c2 <<< "$(serve 0,1 0,1)"
  python3 -c "print(f'server, round $round: 1 core {$n1/15:.0f} req/s ({$c1:.1f} CPU s, {$n1/$c1:.0f} req per CPU s), 2 cores {$n2/15:.0f} req/s ({$c2:.1f} CPU s, {$n2/$c2:.0f} req per CPU s), ratio {$n2/$n1:.2f}')"
done
