#!/usr/bin/env bash
# The README's RViz screenshot: a real RViz (docs/ros/russ.rviz) under Xvfb, fed by `rosbag play --loop` of an
# examination's bag on a private roscore, captured with ImageMagick's `import`.
# Usage: docs/ros/screenshot.sh BAG OUT.png     (needs rviz, xvfb, imagemagick from Debian)
set -euo pipefail
bag="$1"; out="$2"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tmp="$(mktemp -d)"; port=$((22000 + $$ % 20000)); disp=$((50 + $$ % 40))
export ROS_MASTER_URI="http://127.0.0.1:$port/" ROS_IP=127.0.0.1 ROS_HOME="$tmp" ROS_LOG_DIR="$tmp" DISPLAY=":$disp" LIBGL_ALWAYS_SOFTWARE=1
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; rm -rf "$tmp"; }
trap cleanup EXIT
Xvfb ":$disp" -screen 0 1280x800x24 > "$tmp/xvfb.log" 2>&1 & pids+=($!)
setsid roscore -p "$port" > "$tmp/roscore.log" 2>&1 & pids+=($!)
sleep 4
rviz -d "$here/russ.rviz" > "$tmp/rviz.log" 2>&1 & pids+=($!)
sleep 6
rosbag play --loop --quiet "$bag" > "$tmp/play.log" 2>&1 & pids+=($!)
sleep 12
import -window root "$out"
echo "wrote $out"
