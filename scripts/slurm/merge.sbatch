#!/usr/bin/env bash
# Merges the N shard folders OUT/shard-0 … OUT/shard-(N-1) of run_array.sbatch into OUT/merged.
#
#   sbatch --dependency=afterok:<array job id> scripts/slurm/merge.sbatch runs/cl 16
#
# The merge checks that the shards share scenario, seed, replicas and version and cover every
# replica exactly once; it names the missing or doubled shard otherwise and writes nothing.
#SBATCH --job-name=phcf-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=phcf-merge-%j.log
set -euo pipefail
out=${1:?usage: merge.sbatch OUT N}
n=${2:?N, the number of array tasks}
phcf=${PHCF:-phcf}
shards=()
for ((i = 0; i < n; i++)); do shards+=("$out/shard-$i"); done
exec "$phcf" merge "${shards[@]}" --out "$out/merged"
