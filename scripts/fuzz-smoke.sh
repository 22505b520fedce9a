#!/usr/bin/env bash
# Installs a nightly toolchain and cargo-fuzz if missing, then runs each fuzz
# target for a short, bounded time. Used by scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${POINT_FUZZ_SECONDS:-20}"
if ! rustup toolchain list | grep -q '^nightly'; then
  rustup toolchain install nightly --profile minimal
fi
if ! command -v cargo-fuzz >/dev/null 2>&1; then
  cargo install cargo-fuzz --locked
fi
# cargo-fuzz builds its own target dir under fuzz/; keep it in the cache.
export CARGO_TARGET_DIR="$HOME/.cache/point/fuzz-target"
for target in $(cargo +nightly fuzz list); do
  echo "-- fuzz target $target (${secs}s)"
  cargo +nightly fuzz run "$target" -- -max_total_time="$secs" -rss_limit_mb=2048
done
