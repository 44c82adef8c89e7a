#!/usr/bin/env bash
# ROS round-trip latency on loopback: starts roscore on a free port and `russ sim robot-node`, runs bench_ros,
# stops both. Usage: bench/ros_latency.sh [N=200] [BUILD=build]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
n="${1:-200}"
build="${2:-$here/build}"
port=$((21000 + $$ % 20000))
tmp="$(mktemp -d)"
export ROS_MASTER_URI="http://127.0.0.1:$port/" ROS_IP=127.0.0.1 ROS_HOME="$tmp" ROS_LOG_DIR="$tmp"
cleanup() { kill "$node" 2>/dev/null || true; kill -INT "$core" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$tmp"; }
setsid roscore -p "$port" > "$tmp/roscore.log" 2>&1 & core=$!
trap cleanup EXIT
"$build/russ" sim robot-node --guideline kidney_right_flank --seed 1 > "$tmp/node.log" 2>&1 & node=$!
"$build/bench/runtime/bench_ros" "$n"
