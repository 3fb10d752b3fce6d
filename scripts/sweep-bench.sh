#!/usr/bin/env bash
# The sweep benchmark: cases per second and parallel efficiency at 1 and 2 jobs (and more
# with JOBS="1 2 4"), on sweeps/bench.toml (or the sweep file given). Needs the release
# binary: cargo build --release. A benchmark, not a test: the machine's load shows in it.
set -euo pipefail
cd "$(dirname "$0")/.."
sweep=${1:-sweeps/bench.toml}
bin=target/release/drillsim
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
base_rate=""
printf '%-6s %8s %10s %10s\n' jobs wall_s cases/s efficiency
for j in ${JOBS:-1 2}; do
  line=$("$bin" sweep "$sweep" --jobs "$j" --out "$tmp/j$j" 2>&1 >/dev/null | grep 'cases/s')
  # "N cases (N run now in W s on J jobs, R cases/s), F failed → ..."
  wall=$(sed -E 's/.* in ([0-9.]+) s on .*/\1/' <<<"$line")
  rate=$(sed -E 's/.*jobs, ([0-9.]+) cases\/s.*/\1/' <<<"$line")
  base_rate=${base_rate:-$rate}
  eff=$(awk -v r="$rate" -v b="$base_rate" -v j="$j" 'BEGIN { printf "%.2f", r / (b * j) }')
  printf '%-6s %8s %10s %10s\n' "$j" "$wall" "$rate" "$eff"
done
