#!/usr/bin/env bash
# Merges the shard folders a sweep-array.sh run left under OUT_DIR into OUT_DIR/merged,
# with the maps. Fails, naming the missing cases, if a shard is incomplete.
#SBATCH --job-name=drillsim-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=drillsim-merge-%j.log
set -euo pipefail
sweep=${1:?usage: sbatch merge.sh SWEEP.toml OUT_DIR}
out=${2:?usage: sbatch merge.sh SWEEP.toml OUT_DIR}
exec drillsim merge "$out"/shard-*-of-* --out "$out/merged" --plot --sweep "$sweep"
