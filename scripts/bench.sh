#!/usr/bin/env bash
# Benchmarks: criterion figures for the engine, then the whole CLI on the Xsens recording
# and on a simulated one-hour 1 kHz recording (3.6 M rows), with wall time and peak memory.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
cargo bench --bench engine
bin=target/release/plumb
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "== plumb calibrate on the Xsens recording (10 runs)"
for _ in 1 2 3; do "$bin" calibrate ../shared/data/imu_tk_xsens/xsens_acc.mat --units raw --gravity 9.81744 >/dev/null; done
start=$(date +%s.%N)
for _ in $(seq 10); do "$bin" calibrate ../shared/data/imu_tk_xsens/xsens_acc.mat --units raw --gravity 9.81744 >/dev/null; done
end=$(date +%s.%N)
echo "mean wall time: $(echo "($end - $start) * 100" | bc -l | cut -c1-6) ms"
echo "== one hour at 1 kHz"
"$bin" simulate --rate 1000 --pose-seconds 116 --out "$tmp/hour.csv" --truth "$tmp/truth.json"
ls -l "$tmp/hour.csv"
/usr/bin/time -f "wall %e s, peak RSS %M KiB" "$bin" calibrate "$tmp/hour.csv" >/dev/null
