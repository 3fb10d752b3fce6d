#!/usr/bin/env bash
# The hostile-input campaign of docs/hostile-input.md: mutated scenario files run through the
# library, then mutated command lines run through the binary; each prints its counts per
# outcome and fails at the first case that panics, hangs, prints no clear error, writes a
# non-finite number or leaves a file behind.
#
#   scripts/hostile-campaign.sh [--cases N] [--cli-cases M] [--seed S]
#
# Defaults: 100000 scenario cases (about 4 minutes on 2 cores) and 100000 command lines
# (about 8 minutes). `cargo test` runs 400 and 150 of them.
set -euo pipefail
cd "$(dirname "$0")/.."
cases=100000
cli_cases=100000
seed=20261215
while [ $# -gt 0 ]; do
  case "$1" in
    --cases) cases=$2; shift 2 ;;
    --cli-cases) cli_cases=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    -h|--help) sed -n 2,11p "$0"; exit 0 ;;
    *) echo "unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for n in "$cases" "$cli_cases" "$seed"; do
  [[ "$n" =~ ^[0-9]+$ ]] || { echo "'$n' is not a whole number" >&2; exit 2; }
done
start=$(date +%s)
DRILLSIM_HOSTILE_CASES=$cases DRILLSIM_HOSTILE_SEED=$seed \
  cargo test --release --locked -q -p drillsim --test hostile -- --nocapture mutated_scenarios
DRILLSIM_HOSTILE_CLI_CASES=$cli_cases DRILLSIM_HOSTILE_SEED=$seed \
  cargo test --release --locked -q -p drillsim-cli --test hostile_cli -- --nocapture
echo "campaign: $cases scenarios and $cli_cases command lines, seed $seed, $(($(date +%s) - start)) s, no failure"
