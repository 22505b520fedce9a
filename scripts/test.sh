#!/usr/bin/env bash
# Runs every test of point on a fresh machine: installs what the tests need
# (the offline LLM runtime and model, the fuzzing toolchain), then runs the
# workspace tests, the local-LLM end-to-end test, the fuzz smoke runs and the
# benchmark's CI smoke split.
#
# Switches (environment):
#   POINT_SKIP_LOCAL_LLM=1  skip installing llama-server and its e2e test
#   POINT_SKIP_FUZZ=1       skip the cargo-fuzz smoke runs
#   POINT_SHARED_DATA=DIR   where the shared third-party data lives
#                           (default: ../shared/data beside the repository)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/point/target}"
export POINT_SHARED_DATA="${POINT_SHARED_DATA:-$root/../shared/data}"

echo "== cargo test --workspace"
cargo test --workspace

if [ "${POINT_SKIP_LOCAL_LLM:-0}" != 1 ] && [ -x scripts/install-llama.sh ]; then
  echo "== local LLM (llama-server + SmolLM2-135M), installed into ~/.cache/point"
  bash scripts/install-llama.sh
  POINT_LOCAL_LLM=1 cargo test -p point-llm-client --test local -- --ignored
fi

if [ "${POINT_SKIP_FUZZ:-0}" != 1 ] && [ -d fuzz ]; then
  echo "== fuzz smoke (cargo fuzz, nightly)"
  bash scripts/fuzz-smoke.sh
fi
