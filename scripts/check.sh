#!/usr/bin/env bash
# The checks CI makes: formatting, lints (warnings are errors), the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --all-targets --all-features -- -D warnings
cargo test
