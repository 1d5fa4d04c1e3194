#!/usr/bin/env bash
# Run every fuzz target for SECONDS each (default 60): `scripts/fuzz.sh 600`.
# Needs cargo-fuzz (`cargo install cargo-fuzz`); on the stable toolchain RUSTC_BOOTSTRAP=1
# lets it use the sanitizer flags. Each target starts from its corpus in fuzz/corpus/<target>
# (seeds from ../shared/data and the tests' files; what a run adds is kept there) and stops at
# the first finding, which lands in fuzz/artifacts/<target>/ — a finding is a failure here.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
seconds="${1:-60}"
export RUSTC_BOOTSTRAP=1
targets=(text_reader xbus bags line_protocol result_files imutk_calib)
cargo fuzz build -O
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t"
    echo "fuzz: $t for ${seconds} s"
    # -malloc_limit_mb above the RSS limit: the mcap crate reserves the length a string
    # declares before reading it (4 GB for a 30-byte file, fuzz/findings/) without touching the
    # pages; the release binary reads that file in 7 MB and refuses it. RSS stays capped.
    cargo fuzz run -O "$t" "corpus/$t" -- -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=16384 -timeout=10 2>&1 | tail -n 3
done
