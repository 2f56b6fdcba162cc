#!/usr/bin/env bash
# A/B of two axode_node binaries (or two ways of running one) in the same minutes: a relay
# and the nodes A and B run at once in one ROS domain under their own namespaces (/relay,
# /a, /b), driven by the Cyclone DDS peer as in benches/ros_latency.sh (100 Hz interleaved,
# 1 kHz sequential, rotating order; a warm-up of 8 s per rate). Prints, per rate and node,
# the latency median and p99 at the peer and the node's own work by part (exit summary).
# This VM's speed drifts by half within minutes, so only binaries measured side by side
# compare. Not a test.
#   benches/ros_latency_ab.sh A B [RELAY]
# A, B: node executables (e.g. target/deploy/axode_node and a copy of an older build; a
# wrapper script such as `exec chrt -f 10 target/deploy/axode_node "$@"` measures a way of
# running it). RELAY: the relay's binary (default target/release/examples/latency_baseline: cargo build --release --example latency_baseline). AXODE_AB_ROUNDS100 (default 60) and
# AXODE_AB_ROUNDS1000 (default 200) rounds of 200 inputs; AXODE_AB_ARGS: extra node
# parameters for A and B; AXODE_AB_CPUS=LIST: the relay, A and B all on those CPUs
# (parameter cpu_affinity). About 6 minutes. Needs the venv of tests/run.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  sed -n '2,15p' "$0" >&2
  exit 2
fi
a=$1 b=$2 relay=${3:-${CARGO_TARGET_DIR:-target}/release/examples/latency_baseline}
py="${AXODE_PYTHON:-.venv/bin/python}"
urdf="${AXODE_BENCH_URDF:-urdf/fourbar.urdf}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
pin=()
if [ -n "${AXODE_AB_CPUS:-}" ]; then pin=(-p "cpu_affinity:=[${AXODE_AB_CPUS}]"); fi
echo "A = $a, B = $b, relay = $relay; $urdf, $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ)${AXODE_AB_CPUS:+, all on CPU $AXODE_AB_CPUS}"
d=224
for spec in "100 ${AXODE_AB_ROUNDS100:-60}" "1000 ${AXODE_AB_ROUNDS1000:-200} --sequential"; do
  set -- $spec
  rate=$1 rounds=$2 how=${3:-}
  d=$((d + 1))
  pids=()
  ROS_DOMAIN_ID=$d "$relay" --relay --exit-after 900 --ros-args -r __ns:=/relay "${pin[@]}" \
    2>"$work/relay-$rate.log" &
  pids+=($!)
  for n in a b; do
    bin=$a
    [ "$n" = b ] && bin=$b
    # shellcheck disable=SC2086
    ROS_DOMAIN_ID=$d "$bin" --exit-after 900 --ros-args -r "__ns:=/$n" "${pin[@]}" -p "urdf_path:=$urdf" \
      -p max_rate:=0 ${AXODE_AB_ARGS:-} 2>"$work/$n-$rate.log" &
    pids+=($!)
  done
  echo "rate $rate Hz: $rounds rounds of 200 inputs per node (${how:-interleaved})" >&2
  # shellcheck disable=SC2086
  ROS_DOMAIN_ID=$d "$py" tests/python/axode_peer.py interleave --rate "$rate" --count 200 \
    --rounds "$rounds" --warmup-s 8 --target relay=/relay --target a=/a --target b=/b $how \
    --samples-out "$work/samples-$rate.json" >"$work/report-$rate.json"
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
done
"$py" - "$work" <<'PY'
import json, re, sys
import numpy as np
work = sys.argv[1]
print("| rate | node | samples | median | p99 | work median / p99 | parts (median / p99) |")
print("|---|---|---|---|---|---|---|")
for rate in (100, 1000):
    samples = json.load(open(f"{work}/samples-{rate}.json"))
    for m in ("relay", "a", "b"):
        x = np.concatenate([np.array(r, dtype=float) for r in samples[m]])
        log = open(f"{work}/{m}-{rate}.log").read()
        w = re.search(r"outputs published: median ([0-9.]+) µs, p99 ([0-9.]+) µs", log)
        parts = re.search(r"of which \(median / p99\) (.*?); \d+ rejected", log)
        print("| %d Hz | %s | %d | %.3f ms | %.3f ms | %s | %s |" % (
            rate, m, len(x), np.median(x), np.quantile(x, 0.99),
            "%s / %s µs" % (w[1], w[2]) if w else "n/a", parts[1] if parts else ""))
PY
