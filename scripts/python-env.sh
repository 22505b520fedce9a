#!/usr/bin/env bash
# Creates the Python virtual environment for the parity tests (tests/python):
# commonroad-io, pytest and their dependencies, all pinned in
# tests/python/requirements.txt. Needs only CPython >= 3.11 with its venv
# module and a reachable PyPI.
#
# Idempotent: the venv is reused while the requirements file and the base
# interpreter are unchanged (their hash is kept in the venv as
# point-requirements.sha256, written last, so a half-done install is redone).
# Otherwise it is deleted and built anew. Prints the install time.
#
# Switches (environment):
#   POINT_VENV=DIR     where the venv lives (default: ~/.cache/point/venv)
#   POINT_PYTHON=EXE   the base interpreter (default: python3.11, else python3)
set -euo pipefail
cd "$(dirname "$0")/.."
req="$PWD/tests/python/requirements.txt"
venv="${POINT_VENV:-$HOME/.cache/point/venv}"
stamp="$venv/point-requirements.sha256"

if [ -n "${POINT_PYTHON:-}" ]; then
  python="$POINT_PYTHON"
elif command -v python3.11 >/dev/null 2>&1; then
  python=python3.11
else
  python=python3
fi
if ! "$python" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "python-env: $python is missing or older than 3.11 (set POINT_PYTHON)" >&2
  exit 1
fi

# The key: the requirements file and the exact base interpreter.
key="$({ cat "$req"; "$python" -c 'import sys; print(sys.version, sys.executable)'; } | sha256sum | cut -d' ' -f1)"

mkdir -p "$(dirname "$venv")"
# One install at a time for a given venv (two CI runs on one machine).
exec 9>"$venv.lock"
command -v flock >/dev/null 2>&1 && flock 9

if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$key" ] \
  && "$venv/bin/python" -c 'import commonroad, pytest' 2>/dev/null; then
  echo "python-env: reusing $venv (requirements unchanged, hash ${key:0:12})"
  exit 0
fi

echo "python-env: building $venv with $("$python" --version 2>&1) from tests/python/requirements.txt"
start=$(date +%s.%N)
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --no-input --disable-pip-version-check -r "$req"
"$venv/bin/python" -c 'import commonroad, pytest'
echo "$key" >"$stamp"
end=$(date +%s.%N)
echo "python-env: installed $("$venv/bin/python" -m pip list --format=freeze 2>/dev/null | wc -l) packages in $(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }') s"
