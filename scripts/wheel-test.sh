#!/usr/bin/env bash
# Builds the Python wheel as a user would (`pip install ./py-bindings`,
# maturin from PyPI as the build backend), installs it into a fresh venv
# with the test tools (pinned in py-bindings/tests/requirements.txt:
# pytest, mypy, numpy, highway-env, ray), type-checks the package and its
# stubs with mypy --strict, and runs the wheel's pytest suite (API, Ctrl-C,
# Ray runner, highway-env driver and command set).
#
# Environment: CARGO_TARGET_DIR (the Rust build cache, shared with the
# workspace build), POINT_BENCH (the CLI the tests compare against),
# POINT_SHARED_DATA, POINT_HIGHWAY_REPORT (where the command-set figures
# are written, default: the venv's folder).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/point/target}"
venv="$(mktemp -d)/venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q --upgrade pip
"$venv/bin/pip" install -q -r py-bindings/tests/requirements.txt
start=$(date +%s)
"$venv/bin/pip" install -q ./py-bindings
echo "wheel built and installed in $(( $(date +%s) - start )) s"
(cd "$venv" && "$venv/bin/python" -c "import point_bench, sys; print('point_bench', point_bench.__version__, 'from', point_bench.__file__)")
"$venv/bin/mypy" --strict py-bindings/python/point_bench
export POINT_HIGHWAY_REPORT="${POINT_HIGHWAY_REPORT:-$(dirname "$venv")/highway-report.json}"
rc=0
# Run from outside the source tree, so that the installed wheel is tested.
(cd "$(dirname "$venv")" && "$venv/bin/python" -m pytest "$root/py-bindings/tests" -q -p no:cacheprovider) || rc=$?
if [ "$rc" -ne 0 ]; then
  [ "$rc" -eq 5 ] && echo "pytest collected no tests in py-bindings/tests" >&2
  exit "$rc"
fi
echo "highway-env command set: $(cat "$POINT_HIGHWAY_REPORT" 2>/dev/null | head -c 400)"
rm -rf "$(dirname "$venv")"
