#!/usr/bin/env bash
# plumb noise on 3 h of a still IMU, 6 axes: at 200 Hz (2.16 M rows of text; the default) or
# at the rate given (`scripts/bench_noise.sh 1000`: 10.8 M rows, 1.5 GB): wall time and peak
# memory of the whole process (GNU time), read block by block (the default for a big file)
# and read whole (PLUMB_NOISE_STREAM=0 chooses that path); then, at 200 Hz and
# when Python's allantools is installed (pip install allantools), its overlapping ADEV on
# as many samples, 6 axes and the same cluster times, computing only (the text is not read).
set -euo pipefail
rate=${1:-200}
source "$(dirname "$0")/bench_common.sh"
"$bin" simulate --rate "$rate" --initial-still 10800 --poses 1 --pose-seconds 0 --out "$tmp/three_h.csv" >/dev/null
ls -l "$tmp/three_h.csv"
/usr/bin/time -f "plumb noise, block by block: wall %e s, peak RSS %M KiB" "$bin" noise "$tmp/three_h.csv" --kalibr "$tmp/imu.yaml" >/dev/null
PLUMB_NOISE_STREAM=0 /usr/bin/time -f "plumb noise, read whole: wall %e s, peak RSS %M KiB" "$bin" noise "$tmp/three_h.csv" >/dev/null
if [ "$rate" = 200 ] && python3 -c "import allantools" 2>/dev/null; then
  python3 - <<'PY'
import time, numpy as np, allantools
n = 2160300
rng = np.random.default_rng(1)
taus = np.unique(np.round(10 ** (np.arange(0, 41) / 10)).astype(int))
taus = taus[taus <= n // 10] / 200.0
t0 = time.time()
for axis in range(6):
    allantools.oadev(rng.normal(size=n), rate=200.0, data_type="freq", taus=taus)
print(f"allantools oadev, 6 axes x {n} samples, {len(taus)} taus: {time.time() - t0:.2f} s")
PY
fi
