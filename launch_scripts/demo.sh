#!/usr/bin/env bash
# The demo: every instantaneous screw axis of the built-in crank-rocker four-bar.
# (The ROS 2 node's demo will take this script's place once it exists.)
set -euo pipefail
cd "$(dirname "$0")/.."
exec cargo run --release --quiet --bin axode -- axes "$@"
