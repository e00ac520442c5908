#!/usr/bin/env bash
# One shard of a phcf run per task of a Slurm job array.
#
#   sbatch --array=0-15 scripts/slurm/run_array.sbatch scenarios/closed-loop.toml runs/cl 100000
#   sbatch --dependency=afterok:<array job id> scripts/slurm/merge.sbatch runs/cl 16
#
# Task I of N runs replicas of blocks ⌊I·B/N⌋..⌊(I+1)·B/N⌋ (B = ⌈R/64⌉ blocks) into
# OUT/shard-I; the streams depend only on (seed, replica, step), so a shard is reproducible on
# any node, and the merge is bit-identical to a single run. N must not exceed B. A requeued
# task continues from its checkpoint, or, when its shard had finished, exits 0 untouched.
#SBATCH --job-name=phcf-shard
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --output=phcf-shard-%A_%a.log
set -euo pipefail
scenario=${1:?usage: run_array.sbatch SCENARIO OUT REPLICAS [SEED]}
out=${2:?OUT folder}
replicas=${3:?REPLICAS}
seed=${4:-1}
phcf=${PHCF:-phcf}
mkdir -p "$out"
shard_dir="$out/shard-${SLURM_ARRAY_TASK_ID:?not inside a job array}"
if [ -d "$shard_dir/.phcf-work" ]; then
  # A requeued or preempted task continues from its checkpoint.
  exec "$phcf" run --resume "$shard_dir" --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet
fi
exec "$phcf" run "$scenario" --replicas "$replicas" --seed "$seed" --shard slurm \
  --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet --out "$shard_dir"
