#!/usr/bin/env bash
# A design sweep on a Slurm cluster: an array of shards, then the merge as a
# job that runs only when every shard succeeded (docs/cluster.md).
#   deploy/slurm-sweep.sh OUT [SHARDS]
# OUT must be on a file system every node sees; unrep on every node's PATH.
set -euo pipefail
out=${1:?usage: slurm-sweep.sh OUT [SHARDS]}
shards=${2:-8}
sweep=(unrep sweep config/scenarios/unrep-full.toml
       --vary 'appendage[kind=rudder].profile_area_ft2=60%..140%:9'
       --vary rudder.max_rate_deg_s=2..5:4
       --controllers conning-officer,station-keeper --seeds 1-10 --out "$out")
mkdir -p "$out/slurm"
array=$(sbatch --parsable --array=0-$((shards - 1)) --cpus-per-task=2 -J unrep-sweep \
        -o "$out/slurm/%x-%A_%a.out" --wrap "${sweep[*]@Q} --shard slurm")
sbatch --parsable --dependency=afterok:"$array" -J unrep-merge -o "$out/slurm/%x-%j.out" \
       --wrap "${sweep[*]@Q} --merge"
