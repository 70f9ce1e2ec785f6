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
id=${SLURM_ARRAY_TASK_ID:?run as a job array}
# The shard index counts the array's tasks from the lowest id, so the ids need not start at 0
# and may step (--array=1-16, --array=0-30:2, a %limit too); a list of ids (--array=1,4,5)
# would leave shards out, so it is refused.
min=${SLURM_ARRAY_TASK_MIN:-0}
max=${SLURM_ARRAY_TASK_MAX:-$((min + n - 1))}
step=${SLURM_ARRAY_TASK_STEP:-1}
if [ $((max - min)) -ne $(((n - 1) * step)) ]; then
  echo "slurm_campaign.sh: error: --array must be a range A-B or A-B:S (ids $min..$max, $n tasks)" >&2
  exit 2
fi
i=$(((id - min) / step))
exec "${VIFAULT:-vifault}" campaign "$campaign" --out "$out" --shard "$i/$n" --jobs 1 \
  --cache "${VIFAULT_CACHE:-$out/.cache}"
