#!/usr/bin/env bash
# Runs every test of point on a fresh machine: installs what the tests need
# (the offline LLM runtime and model, the fuzzing toolchain, a Python venv with
# commonroad-io), then runs the workspace tests, the Python parity tests of the
# CommonRoad importer against commonroad-io, the local-LLM end-to-end test, the
# fuzz smoke runs and the benchmark's CI smoke split.
#
# Switches (environment):
#   POINT_SKIP_PYTHON=1     skip the Python parity tests (tests/python: venv
#                           from scripts/python-env.sh, the point-bench of the tests)
#   POINT_VENV=DIR          their venv (default: ~/.cache/point/venv)
#   POINT_BENCH=EXE         the point-bench they run (default: built here,
#                           $CARGO_TARGET_DIR/debug/point-bench, built by the workspace tests)
#   POINT_SKIP_WHEEL=1      skip the Python wheel (scripts/wheel-test.sh: pip install
#                           ./py-bindings into a fresh venv, mypy, pytest with Ray and
#                           highway-env)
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

if [ "${POINT_SKIP_PYTHON:-0}" != 1 ]; then
  echo "== Python parity tests (pytest, commonroad-io)"
  bash scripts/python-env.sh
  venv="${POINT_VENV:-$HOME/.cache/point/venv}"
  if [ -z "${POINT_BENCH:-}" ]; then
    # Always built (a no-op when fresh): a cached binary may be stale.
    # The test build: `cargo test --workspace` above built it already.
    cargo build -p point-bench --locked
    export POINT_BENCH="$CARGO_TARGET_DIR/debug/point-bench"
  fi
  # Exit 5 (no tests collected) is a failure too, like every non-zero code.
  pytest_rc=0
  "$venv/bin/python" -m pytest tests/python -q || pytest_rc=$?
  if [ "$pytest_rc" -ne 0 ]; then
    [ "$pytest_rc" -eq 5 ] && echo "pytest collected no tests in tests/python" >&2
    exit "$pytest_rc"
  fi
fi

if [ "${POINT_SKIP_WHEEL:-0}" != 1 ]; then
  echo "== Python wheel (pip install ./py-bindings, mypy, pytest: API, Ray, highway-env)"
  if [ -z "${POINT_BENCH:-}" ]; then
    cargo build -p point-bench --locked
    export POINT_BENCH="$CARGO_TARGET_DIR/debug/point-bench"
  fi
  bash scripts/wheel-test.sh
fi

if [ "${POINT_SKIP_LOCAL_LLM:-0}" != 1 ] && [ -x scripts/install-llama.sh ]; then
  echo "== local LLM (llama-server + SmolLM2-135M), installed into ~/.cache/point"
  bash scripts/install-llama.sh
  POINT_LOCAL_LLM=1 cargo test -p point-llm-client --test local -- --ignored
fi

if [ "${POINT_SKIP_FUZZ:-0}" != 1 ] && [ -d fuzz ]; then
  echo "== fuzz smoke (cargo fuzz, nightly)"
  bash scripts/fuzz-smoke.sh
fi
