#!/usr/bin/env bash
# Latency of axode_node seen from a foreign DDS peer (Cyclone DDS, Python): JointState
# published by the peer -> MarkerArray carrying its stamp back at the peer; median and
# p99 at 100 Hz and 1 kHz, side by side with two baselines on the same Rust DDS path:
# `relay` (`latency_baseline --relay`, examples/: one marker back per JointState, nothing else: the bare
# relay) and `replay` (`latency_baseline --replay`: the node's own messages — its 18-marker
# array, axis array, twists, frame — re-sent from the first instant with the new stamp,
# nothing recomputed or re-encoded). relay -> replay is what carrying the node's larger
# message costs; replay -> node is what the computation (analysis, markers) adds. Not a
# test.
#
# Method, per rate: the three nodes run at once in one ROS domain, each under its own
# namespace (/relay, /replay, /node: its joint_states and markers there), driven by one peer
# participant. Each is first driven for AXODE_BENCH_WARMUP_S seconds (default 8) to its
# steady state (RustDDS keeps every sample for 6 s before its first cache cleaning, so its
# heap grows, with page faults, during the first seconds). Then come the measured rounds:
# - 100 Hz, interleaved: AXODE_BENCH_ROUNDS100 rounds (default 120) of 20 unmeasured and
#   AXODE_BENCH_N100 measured inputs (default 200, 2 s) per node, the three nodes driven at
#   once, their inputs staggered by a third of the period (3.3 ms, longer than nearly every
#   reply; which node comes first rotates from round to round), so that the machine's drifts and stalls fall on neighbouring samples of all
#   three alike (this VM's speed drifts by half within minutes);
# - 1 kHz, sequential: interleaved inputs would overlap the others' replies, so each round
#   drives the nodes one at a time, the order rotating: AXODE_BENCH_ROUNDS1000 rounds
#   (default 600: 120,000 samples per node; with 200 the p99 intervals were twice as wide)
#   of 20 unmeasured and AXODE_BENCH_N1000 measured inputs (default 200).
# The summary pools the samples of every round and gives the p99 relative to the relay's
# with a 90% interval from a paired two-stage bootstrap (AXODE_BENCH_BOOTSTRAP replicates,
# default 400: rounds resampled, the same rounds for every mode, then the samples within
# each). The peer takes the markers as CDR bytes and reads only the stamp. An input the node
# coalesced into a later update (it computes the newest state only) counts with the time
# until that later reply ("coalesced" in the table), so the latencies lose no input. "node work" is
# each node's own share over its whole run, from its exit summary: JointState taken from
# the reader -> every output published (the DDS receive before and the send after are not
# in it); its parts (analysis, markers encoded, markers handed to the writer) follow the
# table, and the node's p99 relative to the replay's (what the computation alone adds).
#   benches/ros_latency.sh [URDF]        (default urdf/fourbar.urdf; deploy build)
#   AXODE_BENCH_CPUS=1 benches/ros_latency.sh   (every mode pinned to CPU 1: cpu_affinity)
#   AXODE_BENCH_PRIORITY=10 ...                  (every mode SCHED_FIFO 10: thread_priority)
#   AXODE_NODE_ARGS="-p keep_warm_rate:=1000" ... (extra parameters of the replay and the
#                                                  node; the replay ignores keep_warm_rate)
#   AXODE_BENCH_ROUNDS100=240 ...                (more rounds, narrower intervals)
# Needs the venv of tests/run (.venv with cyclonedds). Loopback only. About 17 minutes (and the deploy build).
set -euo pipefail
cd "$(dirname "$0")/.."
urdf="${1:-urdf/fourbar.urdf}"
py="${AXODE_PYTHON:-.venv/bin/python}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# The deploy profile (release + fat LTO, Cargo.toml). AXODE_NODE_BIN=PATH skips the build
# and measures that binary (e.g. target/release/axode_node); the relay and the replay are
# the example latency_baseline (AXODE_BASELINE_BIN=PATH likewise).
if [ -z "${AXODE_NODE_BIN:-}" ] || [ -z "${AXODE_BASELINE_BIN:-}" ]; then
  cargo build --profile deploy --quiet --bin axode_node --example latency_baseline
fi
bin="${AXODE_NODE_BIN:-${CARGO_TARGET_DIR:-target}/deploy/axode_node}"
baseline="${AXODE_BASELINE_BIN:-${CARGO_TARGET_DIR:-target}/deploy/examples/latency_baseline}"
joint="${AXODE_BENCH_JOINT:-crank_joint}"
warmup_s="${AXODE_BENCH_WARMUP_S:-8}"
modes=(relay replay node)

work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT

start_node() { # mode domain log
  local mode=$1 domain=$2 log=$3
  local ns=(-r "__ns:=/$mode")
  # AXODE_BENCH_CPUS=LIST (e.g. 1): every mode, the relay too, runs on those CPUs
  # (parameter cpu_affinity, as taskset -c).
  if [ -n "${AXODE_BENCH_CPUS:-}" ]; then ns+=(-p "cpu_affinity:=[${AXODE_BENCH_CPUS}]"); fi
  # AXODE_BENCH_PRIORITY=P (1..99): every mode SCHED_FIFO at P (parameter thread_priority).
  if [ -n "${AXODE_BENCH_PRIORITY:-}" ]; then ns+=(-p "thread_priority:=${AXODE_BENCH_PRIORITY}"); fi
  case "$mode" in
    relay) ROS_DOMAIN_ID=$domain "$baseline" --relay --exit-after 900 --ros-args "${ns[@]}" 2>"$log" & ;;
    # AXODE_NODE_ARGS: extra node parameters, e.g. "-p ipc.enabled:=false".
    # shellcheck disable=SC2086
    replay) ROS_DOMAIN_ID=$domain "$baseline" --replay --exit-after 900 --ros-args "${ns[@]}" -p "urdf_path:=$urdf" -p max_rate:=0 ${AXODE_NODE_ARGS:-} 2>"$log" & ;;
    # shellcheck disable=SC2086
    node) ROS_DOMAIN_ID=$domain "$bin" --exit-after 900 --ros-args "${ns[@]}" -p "urdf_path:=$urdf" -p max_rate:=0 ${AXODE_NODE_ARGS:-} 2>"$log" & ;;
  esac
  pids+=($!)
}

echo "axode_node latency ($bin), $urdf, $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ)," \
     "a ${warmup_s} s warm-up per rate${AXODE_BENCH_CPUS:+, every mode on CPU $AXODE_BENCH_CPUS}${AXODE_BENCH_PRIORITY:+, every mode SCHED_FIFO $AXODE_BENCH_PRIORITY}"
d=150
for spec in "100 ${AXODE_BENCH_N100:-200} ${AXODE_BENCH_ROUNDS100:-120}" \
            "1000 ${AXODE_BENCH_N1000:-200} ${AXODE_BENCH_ROUNDS1000:-600} --sequential"; do
  set -- $spec
  rate=$1 count=$2 rounds=$3 how=${4:-}
  d=$((d + 1))
  pids=()
  targets=()
  for mode in "${modes[@]}"; do
    start_node "$mode" "$d" "$work/$mode-$rate.log"
    targets+=(--target "$mode=/$mode")
  done
  echo "rate $rate Hz: $rounds rounds of $count inputs per node (${how:-interleaved})" >&2
  # shellcheck disable=SC2086
  ROS_DOMAIN_ID=$d "$py" tests/python/axode_peer.py interleave --rate "$rate" --count "$count" \
      --rounds "$rounds" --warmup-s "$warmup_s" --joint "$joint" "${targets[@]}" $how \
      --samples-out "$work/samples-$rate.json" >"$work/report-$rate.json"
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
done

# Summary, per rate and mode: the pooled median and p99, the p99 relative to the relay's
# with its 90% paired two-stage bootstrap interval, the node's own work (exit summary).
"$py" - "$work" "${AXODE_BENCH_BOOTSTRAP:-400}" <<'PY'
import json, re, sys
import numpy as np
work, reps = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(1)
modes = ("relay", "replay", "node")
print()
print("| rate | mode | samples (coalesced, unanswered) | median | p99 | p99 vs relay | 90% interval | max | node work median / p99 |")
print("|---|---|---|---|---|---|---|---|---|")
computation = []
for rate in (100, 1000):
    try:
        samples = json.load(open(f"{work}/samples-{rate}.json"))
        report = json.load(open(f"{work}/report-{rate}.json"))
    except (OSError, ValueError) as e:
        print(f"| {rate} Hz | no result: {e} |")
        continue
    rounds = {m: [np.array(r, dtype=float) for r in samples[m]] for m in modes}
    n = min(len(rounds[m]) for m in modes)
    boot = {m: np.empty(reps) for m in modes}
    for k in range(reps):
        idx = rng.integers(0, n, n)  # the same rounds for every mode (paired)
        for m in modes:
            pooled = np.concatenate([rounds[m][i][rng.integers(0, len(rounds[m][i]), len(rounds[m][i]))]
                                     for i in idx if len(rounds[m][i])])
            boot[m][k] = np.quantile(pooled, 0.99)
    p99_relay = np.quantile(np.concatenate(rounds["relay"]), 0.99)
    for m in modes:
        pooled = np.concatenate(rounds[m])
        p99 = np.quantile(pooled, 0.99)
        if m == "relay":
            rel, ci = "", ""
        else:
            lo, hi = np.quantile(boot[m] / boot["relay"], [0.05, 0.95])
            rel = "%+.1f%%" % (100 * (p99 / p99_relay - 1))
            ci = "%+.1f%% .. %+.1f%%" % (100 * (lo - 1), 100 * (hi - 1))
        log = open(f"{work}/{m}-{rate}.log").read()
        w = re.search(r"outputs published: median ([0-9.]+) µs, p99 ([0-9.]+) µs", log)
        work_s = "%s / %s µs" % (w[1], w[2]) if w else "n/a"
        info = report["modes"][m]
        print("| %d Hz | %s | %d (%d, %d) | %.3f ms | %.3f ms | %s | %s | %.2f ms | %s |" % (
            rate, m, len(pooled), info.get("coalesced", 0), info["unanswered"], np.median(pooled), p99, rel, ci,
            pooled.max(), work_s))
    # What the computation alone adds: the node against the replay (the same DDS path and
    # messages, nothing computed), from the same bootstrap replicates.
    p99_replay = np.quantile(np.concatenate(rounds["replay"]), 0.99)
    p99_node = np.quantile(np.concatenate(rounds["node"]), 0.99)
    lo, hi = np.quantile(boot["node"] / boot["replay"], [0.05, 0.95])
    computation.append("- %d Hz: node p99 vs replay %+.1f%% (90%% interval %+.1f%% .. %+.1f%%)" % (
        rate, 100 * (p99_node / p99_replay - 1), 100 * (lo - 1), 100 * (hi - 1)))
print()
print("\n".join(computation))
# The parts of the node's work (exit summaries): analysis, markers encoded, published.
print()
for rate in (100, 1000):
    for m in modes:
        try:
            log = open(f"{work}/{m}-{rate}.log").read()
        except OSError:
            continue
        w = re.search(r"of which \(median / p99\) ([^;]*);", log)
        if w:
            print(f"- {rate} Hz {m}: {w[1]}")
PY
