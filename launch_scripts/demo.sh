#!/usr/bin/env bash
# The demo: axode_node drives the built-in crank-rocker four-bar (urdf/fourbar.urdf) by
# publishing /joint_states itself, computes every pair's screw axis and publishes
# /axode/markers, /axode/axes and /axode/twist/<a>/<b>, with a live status line and the axes under it
# (rate, latency, pairs) on stderr. DDS stays on this host (loopback) unless the ROS
# variables say otherwise. Stop it with Ctrl-C.
#   launch_scripts/demo.sh [--exit-after SECONDS] [--ros-args -p urdf_path:=urdf/watt_sixbar.urdf ...]
# The one-instant table of the library is `cargo run --release -- axes`.
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Not --quiet: a first build takes minutes, and cargo's "Compiling ..." lines show it going.
exec cargo run --release --bin axode_node -- --demo "$@"
