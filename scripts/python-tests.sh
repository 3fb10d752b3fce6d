#!/usr/bin/env bash
# The Python package's tests: build the wheel (maturin, from PyPI) into a fresh virtual
# environment under target/python, install it with numpy and pytest, run pytest. Needs
# python3 (≥ 3.11, with venv and pip) and the release CLI (cargo build --release), which a
# test compares against.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! python3 -c 'import sys, venv; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "python3 >= 3.11 with venv not found: the Python package needs it (Debian: apt-get install python3 python3-venv)" >&2
  exit 1
fi
venv=target/python/venv
rm -rf "$venv" target/python/wheels
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "maturin>=1.16,<2" pytest numpy
"$venv/bin/maturin" build --release --quiet --manifest-path crates/drillsim-py/Cargo.toml --out target/python/wheels
"$venv/bin/pip" install --quiet --disable-pip-version-check target/python/wheels/drillsim-*.whl
"$venv/bin/python" -m pytest -q crates/drillsim-py/tests
