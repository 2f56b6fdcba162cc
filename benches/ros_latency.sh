#!/usr/bin/env bash
# Latency of axode_node seen from a foreign DDS peer (Cyclone DDS, Python): JointState
# published by the peer -> MarkerArray carrying its stamp back at the peer; median and
# p99 at 100 Hz and 1 kHz, side by side with two baselines on the same Rust DDS path:
# `relay` (`axode_node --relay`: one marker back per JointState, nothing else) and `replay`
# (`axode_node --replay`: every output of the node — markers, axis array, twists, frame —
# re-stamped from the first instant, without the position and velocity analysis). The
# difference node - replay is the cost of the computation. The peer takes the markers as
# CDR bytes and reads only the stamp (AXODE_BENCH_DECODE=1: it deserializes them, and the
# axis array too, as an rclpy node would; Python then bounds the rate). "node work" is
# the node's own share, from its exit summary: JointState taken from the reader -> every
# output published (the DDS receive before and the send after are not in it). Not a test.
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

work=$(mktemp -d)
results="$work/results.jsonl"
trap 'rm -rf "$work"' EXIT

run() { # domain mode rate count round
  local domain=$1 mode=$2 rate=$3 count=$4 round=$5 pid out
  if [ "$mode" = relay ]; then
    ROS_DOMAIN_ID=$domain "$bin" --relay --exit-after 120 2>"$work/node.log" &
  elif [ "$mode" = replay ]; then
    # shellcheck disable=SC2086
    ROS_DOMAIN_ID=$domain "$bin" --replay --exit-after 120 --ros-args -p "urdf_path:=$urdf" -p max_rate:=0 ${AXODE_NODE_ARGS:-} 2>"$work/node.log" &
  else
    # AXODE_NODE_ARGS: extra node parameters, e.g. "-p ipc.enabled:=false".
    # shellcheck disable=SC2086
    ROS_DOMAIN_ID=$domain "$bin" --exit-after 120 --ros-args -p "urdf_path:=$urdf" -p max_rate:=0 ${AXODE_NODE_ARGS:-} 2>"$work/node.log" &
  fi
  pid=$!
  # AXODE_BENCH_DECODE=1: the peer deserializes every MarkerArray and takes ~/axes too.
  local samples="$work/$mode-$rate-$round.json"
  out=$(ROS_DOMAIN_ID=$domain timeout 120 "$py" tests/python/axode_peer.py bench \
        --rate "$rate" --count "$count" --joint "$joint" --samples-out "$samples" \
        ${AXODE_BENCH_DECODE:+--decode} || true)
  kill -TERM "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  "$py" - "$out" "$mode" "$round" "$results" "$samples" "$work/node.log" <<'PY'
import json, re, sys
r = json.loads(sys.argv[1] or "{}")
r["mode"], r["round"], r["samples"] = sys.argv[2], int(sys.argv[3]), sys.argv[5]
# The node's own share (its exit summary): JointState taken -> outputs published.
m = re.search(r"outputs published: median ([0-9.]+) µs, p99 ([0-9.]+) µs", open(sys.argv[6]).read())
r["work_median_us"], r["work_p99_us"] = (float(m[1]), float(m[2])) if m else (None, None)
with open(sys.argv[4], "a") as f:
    f.write(json.dumps(r) + "\n")
f = lambda k: "%7.3f ms" % r[k] if r.get(k) is not None else "    n/a   "
w = lambda k: "%6.1f µs" % r[k] if r.get(k) is not None else "   n/a   "
print("| %-6s | %5d | %6.0f Hz | %5d/%-5d | %s | %s | %s | %s | %s |" % (r["mode"], r["round"],
      r.get("rate", 0), r.get("received", 0), r.get("sent", 0), f("median_ms"),
      f("p99_ms"), f("max_ms"), w("work_median_us"), w("work_p99_us")))
PY
}

rounds="${AXODE_BENCH_ROUNDS:-3}"
echo "axode_node latency ($bin), $urdf, $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ), $rounds rounds"
echo "| mode   | round |   rate    | received    |  median    |   p99      |   max      | node work median | node work p99 |"
echo "|--------|-------|-----------|-------------|------------|------------|------------|-----------|-----------|"
d=150
# AXODE_BENCH_N100 / AXODE_BENCH_N1000: samples per run (default 1000 and 5000).
# AXODE_BENCH_ROUNDS: the three modes run in turn this many times (default 3), so that a
# drift of the machine's load falls on all of them alike. AXODE_BENCH_BOOTSTRAP: bootstrap
# replicates of the summary's intervals (default 400).
for spec in "100 ${AXODE_BENCH_N100:-1000}" "1000 ${AXODE_BENCH_N1000:-5000}"; do
  set -- $spec
  for round in $(seq 1 "$rounds"); do
    for mode in relay replay node; do
      d=$((d + 1))
      run "$d" "$mode" "$1" "$2" "$round"
    done
  done
done

# Summary, per rate and mode: the median and the p99 of all samples of all rounds pooled,
# and the p99 relative to the relay's with a 90% bootstrap interval (each round resampled
# on its own, so that every bootstrap replicate keeps the interleaving of the rounds).
"$py" - "$results" "${AXODE_BENCH_BOOTSTRAP:-400}" <<'PY'
import json, sys
import numpy as np
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
reps = int(sys.argv[2])
rng = np.random.default_rng(1)
def samples(r):
    try:
        return np.array(json.load(open(r["samples"])), dtype=float)
    except (OSError, ValueError):
        return np.array([])
def boot_p99(rounds):
    """p99 of `reps` replicates, each pooling every round resampled with replacement."""
    out = np.empty(reps)
    for k in range(reps):
        pooled = np.concatenate([x[rng.integers(0, len(x), len(x))] for x in rounds])
        out[k] = np.quantile(pooled, 0.99)
    return out
print()
print("| rate | mode | rounds | samples | median (pooled) | p99 (pooled) | p99 vs relay | 90% interval | node work median / p99 |")
print("|---|---|---|---|---|---|---|---|---|")
for rate in sorted({r.get("rate") for r in rows if r.get("rate")}):
    base = None
    for mode in ("relay", "replay", "node"):
        rounds = [samples(r) for r in rows if r.get("rate") == rate and r["mode"] == mode]
        rounds = [x for x in rounds if len(x)]
        if not rounds:
            continue
        pooled = np.concatenate(rounds)
        p99 = np.quantile(pooled, 0.99)
        boot = boot_p99(rounds)
        if base is None:
            base = (p99, boot)
            rel, ci = "+0%", ""
        else:
            ratio = boot / base[1]
            lo, hi = np.quantile(ratio, [0.05, 0.95])
            rel = "%+.1f%%" % (100 * (p99 / base[0] - 1))
            ci = "%+.1f%% .. %+.1f%%" % (100 * (lo - 1), 100 * (hi - 1))
        work = [r for r in rows if r.get("rate") == rate and r["mode"] == mode
                and r.get("work_median_us") is not None]
        work_s = ("%.1f / %.1f µs" % (np.median([r["work_median_us"] for r in work]),
                                       np.median([r["work_p99_us"] for r in work]))
                  if work else "n/a")
        print("| %.0f Hz | %s | %d | %d | %.3f ms | %.3f ms | %s | %s | %s |" % (
            rate, mode, len(rounds), len(pooled), np.median(pooled), p99, rel, ci, work_s))
PY
