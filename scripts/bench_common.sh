# Sourced by the bench scripts: the release build, $bin, and a scratch folder $tmp that is
# removed at exit, every background job stopped.
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo build --release --quiet
bin=$PWD/target/release/plumb
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
# A socat pty pair: $tmp/a is the device's end, $tmp/b the port Plumb opens.
socat_pair() {
  socat pty,raw,echo=0,link="$tmp/a" pty,raw,echo=0,link="$tmp/b" &
  sleep 0.5
}
