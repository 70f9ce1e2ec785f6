#!/usr/bin/env bash
# Slurm job array for a vifault campaign: one array task per shard, all writing into the same
# campaign folder on a shared file system; then merge once all tasks are done.
#
#   sbatch --array=0-15 scripts/slurm_campaign.sh campaigns/paper_table1.json /shared/out/paper
#   # when the array has finished (or: sbatch --dependency=afterok:<jobid> ...):
#   vifault campaign merge --out /shared/out/paper /shared/out/paper
#
# Simulate the sequence once before submitting (the shards would otherwise each wait for the
# first to simulate it; flock-based waiting is not reliable on every network file system):
#   vifault simulate --config <config> --out ...   or run shard 0 alone first.
#SBATCH --job-name=vifault
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=vifault-%A_%a.log
set -euo pipefail
campaign=${1:?campaign file}
out=${2:?output folder}
n=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
i=${SLURM_ARRAY_TASK_ID:?run as a job array}
# Array ids may not start at 0: shard index relative to the minimum id.
i=$(( i - ${SLURM_ARRAY_TASK_MIN:-0} ))
exec "${VIFAULT:-vifault}" campaign "$campaign" --out "$out" --shard "$i/$n" --jobs 1 \
  --cache "${VIFAULT_CACHE:-$out/.cache}"
