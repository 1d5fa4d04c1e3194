#!/usr/bin/env bash
# Benchmarks: criterion figures for the engine and one capture-screen frame, then the
# whole CLI on the Xsens recording and on a simulated one-hour 1 kHz recording
# (3.6 M rows), with wall time and peak memory (GNU time).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
cargo bench --bench engine
cargo bench --bench ui_frame
cargo bench --bench live_device
bin=target/release/plumb
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
xsens=../shared/data/imu_tk_xsens/xsens_acc.mat
echo "== plumb calibrate on the Xsens recording, 20 runs"
"$bin" calibrate "$xsens" --units raw --gravity 9.81744 >/dev/null
start=$(date +%s%N)
for _ in $(seq 20); do "$bin" calibrate "$xsens" --units raw --gravity 9.81744 >/dev/null; done
end=$(date +%s%N)
awk -v a="$start" -v b="$end" 'BEGIN { printf "mean wall time per run: %.1f ms\n", (b - a) / 20 / 1e6 }'
echo "== one hour at 1 kHz"
"$bin" simulate --rate 1000 --pose-seconds 116 --out "$tmp/hour.csv" --truth "$tmp/truth.json"
ls -l "$tmp/hour.csv"
/usr/bin/time -f "plumb calibrate: wall %e s, peak RSS %M KiB" "$bin" calibrate "$tmp/hour.csv" >/dev/null
