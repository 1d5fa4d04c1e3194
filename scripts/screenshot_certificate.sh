#!/usr/bin/env bash
# The certificate's first page as screenshots/certificate.png: a simulated six-axis session
# calibrated with a specification, certified with the example lab (assets/lab.example.toml),
# page 1 rendered at 90 dpi. Needs pdftoppm (Debian's poppler-utils); nothing else uses it.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=$PWD/target/release/plumb
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export PLUMB_HOME=$tmp/home
"$bin" simulate --seed 7 --out "$tmp/sim.csv" >/dev/null
printf 'model = "BMI088"\n[accelerometer]\nbias_mg = 40\nmisalignment_mrad = 7.7\n[gyroscope]\nbias_dps = 0.5\nmisalignment_mrad = 10\n' >"$tmp/BMI088.toml"
"$bin" calibrate "$tmp/sim.csv" --device BMI088 --serial B-1742 --operator "R. Tech" --procedure hand \
  --latitude -26.30 --height 4 --date 2026-12-01 --spec "$tmp/BMI088.toml" --out "$tmp/result.json" >/dev/null 2>&1 || true
"$bin" certificate "$tmp/result.json" --lab assets/lab.example.toml \
  --customer "ACME Robotics Ltd.; 1 Main Street, Springfield" --issued 2026-12-02 --out "$tmp/cert.pdf"
pdftoppm -png -r 90 -f 1 -l 1 -singlefile "$tmp/cert.pdf" screenshots/certificate
echo "screenshots/certificate.png"
