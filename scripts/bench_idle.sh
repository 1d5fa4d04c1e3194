#!/usr/bin/env bash
# CPU the real window costs under Xvfb with software rendering: the Source screen left
# idle (the simulator behind it), and the device panel drawing a 1 kHz stream (a recording
# replayed in real time), and the capture screen on that stream, guided and free. Needs Xvfb
# and xdotool.
# Prints the share of one core over 15 s for each.
set -euo pipefail
source "$(dirname "$0")/bench_common.sh"
export HOME=$tmp XDG_DATA_HOME=$tmp/.local/share XDG_CONFIG_HOME=$tmp/.config
Xvfb :78 -screen 0 1400x880x24 >/dev/null 2>&1 &
sleep 1
export DISPLAY=:78
"$bin" simulate --rate 1000 --pose-seconds 20 --out "$tmp/khz.csv" >/dev/null
tck=$(getconf CLK_TCK)
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }
measure() { # label, then the command
  local label=$1; shift
  "$@" >/dev/null 2>&1 & local pid=$!
  sleep 4
  local a; a=$(cpu $pid); sleep 15; local b; b=$(cpu $pid)
  awk -v a="$a" -v b="$b" -v t="$tck" -v l="$label" 'BEGIN { printf "%-46s %5.1f %% of one core\n", l, (b - a) / t / 15 * 100 }'
  kill $pid; wait $pid 2>/dev/null || true
}
measure "Source screen, idle (simulator behind it)" "$bin"
measure "device panel, 1 kHz replayed stream" "$bin" --source "replay:$tmp/khz.csv@1"
# The capture screen: "Next: still check", the 10 s still check on the recording's still
# start, then capture by itself, measured from 14 s to 29 s of the stream. Once with the IMU
# held still all that time (a 60 s still start), once in a capture rhythm (a pose every
# 3.5 s: 2 s held, then a turn).
capture() { # label, recording, then the wizard's other options (--capture free)
  "$bin" --source "replay:$2@1" "${@:3}" >/dev/null 2>&1 & local pid=$!
  sleep 1.5
  xdotool mousemove --window "$(xdotool search --name Plumb | head -1)" 524 495 click 1
  sleep 13
  local a; a=$(cpu $pid); sleep 15; local b; b=$(cpu $pid)
  awk -v a="$a" -v b="$b" -v t="$tck" -v l="$1" 'BEGIN { printf "%-46s %5.1f %% of one core\n", l, (b - a) / t / 15 * 100 }'
  kill $pid; wait $pid 2>/dev/null || true
}
"$bin" simulate --rate 1000 --initial-still 60 --out "$tmp/still.csv" >/dev/null
"$bin" simulate --rate 1000 --pose-seconds 2 --initial-still 12 --out "$tmp/rhythm.csv" >/dev/null
capture "capture screen, 1 kHz, IMU held still" "$tmp/still.csv"
capture "capture screen, 1 kHz, a pose every 3.5 s" "$tmp/rhythm.csv"
# Free capture (every still interval a pose, no targets) on the same stream, beside the
# guided capture above: it should cost no measurable CPU more.
capture "capture screen, 1 kHz, a pose every 3.5 s, free" "$tmp/rhythm.csv" --capture free
