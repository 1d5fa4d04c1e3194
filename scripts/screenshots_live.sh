#!/usr/bin/env bash
# The live-device screenshots, from the real window under Xvfb with a UDP sender on
# loopback: screenshots/device.png (the device panel) and screenshots/disconnected.png (the
# sender stops in the middle of a capture); and with the virtual MTi on a socat pty pair:
# screenshots/device_xsens.png and screenshots/capture_xsens.png. Needs Xvfb, xdotool,
# ImageMagick's import, python3, socat. ONLY=xsens takes the Xsens pair alone.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=$PWD/target/release/plumb
# A fresh home with a short, stable path: the sessions folder shows in the device panel.
tmp=/tmp/plumb-demo
rm -rf "$tmp"
export HOME=$tmp XDG_DATA_HOME=$tmp/.local/share XDG_CONFIG_HOME=$tmp/.config
mkdir -p "$HOME"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
Xvfb :77 -screen 0 1400x880x24 >/dev/null 2>&1 &
sleep 1
export DISPLAY=:77
# A board at 200 Hz: a slow tilt, then still; one checksum error; for $1 seconds.
sender() {
  exec python3 - "$1" "$2" <<'PY'
import math, random, socket, sys, time
secs, tilt = float(sys.argv[1]), sys.argv[2] == "tilt"
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
t0 = time.monotonic(); i = 0; g = 9.80665
while time.monotonic() - t0 < secs:
    t = i / 200.0
    a = 0.6 * math.sin(min(t, 6.0) * 0.4) if tilt else 0.03
    n = lambda: random.gauss(0, 0.012)
    x, y, z = g * math.sin(a) * 0.6 + 0.08, g * math.sin(a) * 0.8 - 0.05, g * math.cos(a) + 0.03
    line = "ERR checksum\n" if i == 700 else f"{t:.3f},{x+n():.4f},{y+n():.4f},{z+n():.4f}\n"
    s.sendto(line.encode(), ("127.0.0.1", 5555)); i += 1
    d = t0 + i / 200.0 - time.monotonic()
    if d > 0: time.sleep(d)
PY
}
shot() { import -window "$(xdotool search --name Plumb | head -1)" "$1"; }

xsens() {
  rm -rf "$HOME/.local"
  socat pty,raw,echo=0,link="$tmp/mti" pty,raw,echo=0,link="$tmp/ttyMTi" & so=$!
  sleep 0.5
  "$bin" virtual-mti "$tmp/mti" --initial-still 40 >/dev/null & vm=$!
  sleep 0.3
  "$bin" --source "xsens:$tmp/ttyMTi@921600" & app=$!
  sleep 6; shot screenshots/device_xsens.png
  xdotool mousemove --window "$(xdotool search --name Plumb | head -1)" 524 452 click 1   # Next: still check
  sleep 16; shot screenshots/capture_xsens.png
  kill $app $vm $so; wait $app $vm $so 2>/dev/null || true
}
if [ "${ONLY:-}" = xsens ]; then xsens; echo "written: screenshots/device_xsens.png, screenshots/capture_xsens.png"; exit 0; fi

sender 30 tilt & send=$!
"$bin" --source udp:127.0.0.1:5555 & app=$!
sleep 9; shot screenshots/device.png; kill $app $send; wait $app $send 2>/dev/null || true
rm -rf "$HOME/.local"
sender 19 still & "$bin" --source udp:127.0.0.1:5555 & app=$!
sleep 3
xdotool mousemove --window "$(xdotool search --name Plumb | head -1)" 524 486 click 1   # Next: still check
sleep 19; shot screenshots/disconnected.png; kill $app
xsens
echo "written: screenshots/device.png, screenshots/disconnected.png, screenshots/device_xsens.png, screenshots/capture_xsens.png"
