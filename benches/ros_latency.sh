#!/usr/bin/env bash
# Latency of axode_node seen from a foreign DDS peer (Cyclone DDS, Python): JointState
# published by the peer -> MarkerArray carrying its stamp back at the peer; median and
# p99 at 100 Hz and 1 kHz, side by side with two baselines on the same Rust DDS path:
# `relay` (`axode_node --relay`: one marker back per JointState, nothing else) and `replay`
# (`axode_node --replay`: every output of the node — markers, axis array, twists, frame —
# re-stamped from the first instant, without the position and velocity analysis). The
# difference node - replay is the cost of the computation. Not a test.
#   benches/ros_latency.sh [URDF]        (default urdf/fourbar.urdf; release build)
# Needs the venv of tests/run (.venv with cyclonedds). Loopback only.
set -euo pipefail
cd "$(dirname "$0")/.."
urdf="${1:-urdf/fourbar.urdf}"
py="${AXODE_PYTHON:-.venv/bin/python}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# AXODE_NODE_BIN=PATH skips the build and measures that binary (e.g. a debug build).
if [ -z "${AXODE_NODE_BIN:-}" ]; then
  cargo build --release --quiet --bin axode_node
fi
bin="${AXODE_NODE_BIN:-target/release/axode_node}"
joint="${AXODE_BENCH_JOINT:-crank_joint}"

run() { # domain mode rate count
  local domain=$1 mode=$2 rate=$3 count=$4 pid out
  if [ "$mode" = relay ]; then
    ROS_DOMAIN_ID=$domain "$bin" --relay --exit-after 120 2>/dev/null &
  elif [ "$mode" = replay ]; then
    # shellcheck disable=SC2086
    ROS_DOMAIN_ID=$domain "$bin" --replay --exit-after 120 --ros-args -p "urdf_path:=$urdf" -p max_rate:=0 ${AXODE_NODE_ARGS:-} 2>/dev/null &
  else
    # AXODE_NODE_ARGS: extra node parameters, e.g. "-p ipc.enabled:=false".
    # shellcheck disable=SC2086
    ROS_DOMAIN_ID=$domain "$bin" --exit-after 120 --ros-args -p "urdf_path:=$urdf" -p max_rate:=0 ${AXODE_NODE_ARGS:-} 2>/dev/null &
  fi
  pid=$!
  # AXODE_BENCH_DECODE=1: the peer deserializes every MarkerArray and takes ~/axes too.
  out=$(ROS_DOMAIN_ID=$domain timeout 120 "$py" tests/python/axode_peer.py bench \
        --rate "$rate" --count "$count" --joint "$joint" ${AXODE_BENCH_DECODE:+--decode} || true)
  kill -TERM "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  "$py" - "$out" "$mode" <<'PY'
import json, sys
r = json.loads(sys.argv[1] or "{}")
f = lambda k: "%7.3f ms" % r[k] if r.get(k) is not None else "    n/a   "
print("| %-5s | %6.0f Hz | %5d/%-5d | %s | %s | %s |" % (sys.argv[2], r.get("rate", 0),
      r.get("received", 0), r.get("sent", 0), f("median_ms"), f("p99_ms"), f("max_ms")))
PY
}

echo "axode_node latency ($bin), $urdf, $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ)"
echo "| mode  |   rate    | received    |  median    |   p99      |   max      |"
echo "|-------|-----------|-------------|------------|------------|------------|"
d=150
# AXODE_BENCH_N100 / AXODE_BENCH_N1000: samples per run (default 1000 and 5000).
for spec in "100 ${AXODE_BENCH_N100:-1000}" "1000 ${AXODE_BENCH_N1000:-5000}"; do
  set -- $spec
  for mode in relay replay node; do
    d=$((d + 1))
    run "$d" "$mode" "$1" "$2"
  done
done
