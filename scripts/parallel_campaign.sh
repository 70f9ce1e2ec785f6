#!/usr/bin/env bash
# A campaign split into N shards run by GNU parallel, on this machine or across hosts, then
# merged. Usage: scripts/parallel_campaign.sh CAMPAIGN OUT N [parallel options...]
#   local, 4 processes:          scripts/parallel_campaign.sh campaigns/quick.json out/q 4 -j4
#   across hosts (shared FS):    scripts/parallel_campaign.sh campaigns/paper_table1.json \
#                                  /nfs/out/paper 16 -S 8/host1,8/host2 --workdir $PWD
# Each shard writes its own run folders into OUT (shared between hosts), so merging is only
# scoring; with separate folders per host use `vifault campaign merge --out OUT DIR1 DIR2 ...`.
set -euo pipefail
campaign=${1:?campaign file}
out=${2:?output folder}
n=${3:?number of shards}
shift 3
vf=${VIFAULT:-vifault}
cache=${VIFAULT_CACHE:-$out/.cache}
mkdir -p "$out"
seq 0 $((n - 1)) | parallel --halt now,fail=1 "$@" \
  "$vf" campaign "$campaign" --out "$out" --shard {}/"$n" --jobs 1 --cache "$cache"
"$vf" campaign merge --out "$out" "$out"
