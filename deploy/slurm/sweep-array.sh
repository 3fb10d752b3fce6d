#!/usr/bin/env bash
# A drillsim sweep as a Slurm job array: task K of N runs shard K/N into its own folder.
#
#   sbatch --array=1-8 deploy/slurm/sweep-array.sh sweeps/stick-slip-map.toml results/map
#   # when all tasks are done (or chained: sbatch --dependency=afterok:<array job id> ...):
#   sbatch deploy/slurm/merge.sh sweeps/stick-slip-map.toml results/map
#
# A task that is killed (time limit, preemption, node failure) keeps its finished cases;
# `scontrol requeue` or resubmitting the same array index resumes it. The shard folders
# live on a shared file system. `drillsim` must be on PATH (cargo install --path
# crates/drillsim-cli) on every node.
#SBATCH --job-name=drillsim-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=drillsim-sweep-%A_%a.log
set -euo pipefail
sweep=${1:?usage: sbatch --array=1-N sweep-array.sh SWEEP.toml OUT_DIR}
out=${2:?usage: sbatch --array=1-N sweep-array.sh SWEEP.toml OUT_DIR}
k=${SLURM_ARRAY_TASK_ID:?run this under sbatch --array}
# The array's size is the shard count: --array=1-8 gives shards 1/8 … 8/8.
n=${SLURM_ARRAY_TASK_COUNT:?run this under sbatch --array}
exec drillsim sweep "$sweep" --shard "$k/$n" --out "$out/shard-$k-of-$n" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
