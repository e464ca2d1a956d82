#!/usr/bin/env bash
# Drives `mocap play --window` on a private Xvfb display as a user would:
# waits for the window, clicks the floor at (X, Y), pauses with space,
# takes a screenshot of the window, quits with Escape.
# Usage: window_play.sh MOCAP OUT_DIR X Y [play arguments...]
# Writes OUT_DIR/play.txt (mocap's output), OUT_DIR/png/ (the frames it
# wrote), OUT_DIR/screen.png (the paused window) and prints mocap's exit code.
set -euo pipefail
mocap=$1 out=$2 x=$3 y=$4
shift 4
mkdir -p "$out"
exec 3> "$out/display.txt"
Xvfb -displayfd 3 -screen 0 1024x768x24 -nolisten tcp > "$out/xvfb.log" 2>&1 &
xvfb=$!
trap 'kill $xvfb 2> /dev/null || true' EXIT
for _ in $(seq 100); do [ -s "$out/display.txt" ] && break; sleep 0.1; done
export DISPLAY=":$(head -1 "$out/display.txt")"
"$mocap" play builtin:pman-walk --window --out "$out/png" "$@" > "$out/play.txt" 2>&1 &
play=$!
wid=$(timeout 120 xdotool search --sync --name "mocap play" | head -1)
sleep 1.5
xdotool mousemove --window "$wid" "$x" "$y" click 1
sleep 1.5
xdotool key space
sleep 1.5
import -window "$wid" "$out/screen.png"
xdotool key Escape
rc=0
wait $play || rc=$?
echo "$rc"
