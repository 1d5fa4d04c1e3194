#!/usr/bin/env bash
# Live-source figures: CPU used by `plumb record` on a 1 kHz serial stream (socat pty pair,
# a writer pacing 1000 lines/s), and peak memory while 20 s of UDP carry 20× that rate
# (400 000 lines, almost seven minutes of a 1 kHz device).
set -euo pipefail
source "$(dirname "$0")/bench_common.sh"
socat_pair
secs=20
/usr/bin/time -f "%U %S %e %M" -o "$tmp/time" "$bin" record "serial:$tmp/b@921600" --duration $secs --out "$tmp/serial.csv" > "$tmp/serial.out" &
rec=$!
sleep 0.3
python3 - "$tmp/a" $secs <<'PY'
import sys, time
path, secs = sys.argv[1], float(sys.argv[2])
with open(path, "w", buffering=1) as f:
    t0 = time.monotonic(); i = 0
    while time.monotonic() - t0 < secs - 0.6:
        f.write(f"{i*0.001:.3f},0.0123,-0.0456,9.8066\n"); i += 1
        next_t = t0 + i / 1000.0
        d = next_t - time.monotonic()
        if d > 0: time.sleep(d)
PY
wait $rec
cat "$tmp/serial.out"
read -r user sys wall rss < "$tmp/time"
awk -v u="$user" -v s="$sys" -v w="$wall" -v m="$rss" 'BEGIN { printf "1 kHz serial: %.2f%% of one core (user %.2f s + sys %.2f s over %.1f s), peak RSS %d KiB\n", 100*(u+s)/w, u, s, w, m }'
port=47999
/usr/bin/time -f "%M %e" -o "$tmp/time2" "$bin" record "udp:127.0.0.1:$port" --duration 22 --out "$tmp/udp.csv" > "$tmp/udp.out" &
rec=$!
sleep 0.3
python3 - $port <<'PY'
import socket, sys, time
port = int(sys.argv[1]); s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
t0 = time.monotonic(); i = 0
for k in range(400_000 // 20):
    s.sendto("".join(f"{(i + j) * 0.001:.3f},0.0123,-0.0456,9.8066\n" for j in range(20)).encode(), ("127.0.0.1", port))
    i += 20
    d = t0 + i / 20_000.0 - time.monotonic()
    if d > 0: time.sleep(d)
PY
wait $rec
cat "$tmp/udp.out"
read -r rss2 wall2 < "$tmp/time2"
echo "400 000 lines over UDP at 20 kHz: peak RSS ${rss2} KiB (the recording itself goes to disk)"
