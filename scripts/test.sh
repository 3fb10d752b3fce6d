#!/usr/bin/env bash
# Every test: the Rust suite (release build: the numeric tests integrate seconds of
# simulated time) and the Python package's (scripts/python-tests.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked
cargo test --release --locked
scripts/python-tests.sh
