#!/usr/bin/env bash
# Soak test of the frame fan-out and the logger (outside the normal test run):
# `axode_logger publish` sends the single-flyer eight-bar at RATE Hz for DURATION seconds
# through iceoryx2 while `axode_logger record` writes a rosbag2 bag; at the end it checks
# that the publisher could deliver every frame, that the logger saw no gap, and that the
# bag (read back by Python rosbags when .venv exists) holds every frame.
#   usage: tools/soak.sh [DURATION_S=600] [RATE_HZ=1000]
#   env:   AXODE_LOGGER_BIN (default target/release/axode_logger, else target/debug)
# Exit 0 and "SOAK PASS" when nothing was lost.
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${1:-600}"
rate="${2:-1000}"
bin="${AXODE_LOGGER_BIN:-}"
if [ -z "$bin" ]; then
  if [ -x target/release/axode_logger ]; then bin=target/release/axode_logger; else bin=target/debug/axode_logger; fi
fi
fixtures=fixtures
count=$(python3 -c "print(int($duration * $rate))")
work="$(mktemp -d /tmp/axode_soak.XXXXXX)"
tag="soak$$"
# 8 s of queue at 1 kHz: the 2-core machine is shared, a descheduled logger must not lose frames.
ipc=(--config config/logger.yaml --root "$work/iox" --prefix "${tag}_" --service "axode/soak/$tag" --buffer 8192)
echo "soak: $count frames at $rate Hz ($duration s) with $bin; output in $work"

"$bin" record "${ipc[@]}" --output-dir "$work/out" --format rosbag2 --max-frames "$count" \
  >"$work/record.log" 2>"$work/record.err" &
rec=$!
trap 'kill -INT $rec 2>/dev/null || true' EXIT
for _ in $(seq 1 200); do grep -q recording "$work/record.log" 2>/dev/null && break; sleep 0.05; done
grep -q recording "$work/record.log" || { echo "soak: the logger did not start"; cat "$work/record.err"; exit 1; }

timeout $((duration + 120)) "$bin" publish "${ipc[@]}" --fixture "$fixtures/planar_single_flyer.json" \
  --count "$count" --rate "$rate" | tee "$work/publish.log"
# The logger stops by itself after $count frames; give it a bounded time to finish.
for _ in $(seq 1 600); do kill -0 $rec 2>/dev/null || break; sleep 0.1; done
if kill -0 $rec 2>/dev/null; then kill -INT $rec; sleep 2; fi
wait $rec || true
trap - EXIT
cat "$work/record.log"
summary=$(ls "$work"/out/*_summary.yaml)
frames=$(awk '/^frames:/{print $2}' "$summary")
missing=$(awk '/^missing:/{print $2}' "$summary")
undelivered=$(sed -n 's/.*undelivered \([0-9]*\).*/\1/p' "$work/publish.log")
failed=$(sed -n 's/.*failed \([0-9]*\).*/\1/p' "$work/publish.log")
echo "soak: frames recorded $frames of $count, missing $missing, undelivered $undelivered, failed $failed"
bagcount="(not checked: no .venv)"
if [ -x .venv/bin/python ]; then
  bagcount=$(.venv/bin/python - "$work/out" <<'PY'
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
bag = next(d for d in Path(sys.argv[1]).iterdir() if d.is_dir())
with AnyReader([bag]) as r:
    conns = [c for c in r.connections if c.topic == "/axode/axes"]
    seqs = [r.deserialize(raw, c.msgtype).header.stamp for c, _, raw in r.messages(connections=conns)]
print(len(seqs))
PY
)
fi
echo "soak: /axode/axes messages in the bag: $bagcount"
if [ "$frames" = "$count" ] && [ "$missing" = 0 ] && [ "$undelivered" = 0 ] && [ "$failed" = 0 ] \
   && { [ "$bagcount" = "$count" ] || [ ! -x .venv/bin/python ]; }; then
  echo "SOAK PASS: zero loss"
  rm -rf "$work"
else
  echo "SOAK FAIL (output kept in $work)"
  exit 1
fi
