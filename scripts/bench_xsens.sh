#!/usr/bin/env bash
# Xsens figure: CPU used by `plumb record` on a 400 Hz MTi stream end to end (the virtual
# MTi on one end of a socat pty pair, `plumb record xsens:…@921600 --rate 400` on the
# other: configuration, decoding, time line, the CSV written as samples arrive).
set -euo pipefail
source "$(dirname "$0")/bench_common.sh"
socat_pair
"$bin" virtual-mti "$tmp/a" --initial-still 120 > "$tmp/mti.out" &
sleep 0.3
secs=${SECS:-30}
/usr/bin/time -f "%U %S %e %M" -o "$tmp/time" "$bin" record "xsens:$tmp/b@921600" --rate 400 --duration "$secs" --out "$tmp/mti.csv" > "$tmp/rec.out"
cat "$tmp/rec.out"
read -r user sys wall rss < "$tmp/time"
awk -v u="$user" -v s="$sys" -v w="$wall" -v m="$rss" 'BEGIN { printf "400 Hz MTi: %.2f%% of one core (user %.2f s + sys %.2f s over %.1f s), peak RSS %d KiB\n", 100*(u+s)/w, u, s, w, m }'
