#!/usr/bin/env bash
# A whole building as a Slurm job array: one shard per array task, then
# one merge job after all of them.
#   sbatch --array=0-15 deploy/slurm/swarmcast-array.sbatch model.obj swarmcast.toml shards
#   sbatch --dependency=afterany:<array job id> --wrap 'swarmcast merge shards/s* --out results'
# Each task finds its shard in SLURM_ARRAY_TASK_ID (less SLURM_ARRAY_TASK_MIN)
# of SLURM_ARRAY_TASK_COUNT. A task that is preempted or killed and requeued
# (--requeue) resumes: the elements it had finished are kept.
#SBATCH --job-name=swarmcast
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=2G
#SBATCH --requeue
#SBATCH --output=swarmcast-%A_%a.log
set -euo pipefail
model="${1:?usage: sbatch --array=0-N swarmcast-array.sbatch MODEL CONFIG SHARD_DIR}"
config="${2:?config file}"
shards="${3:?folder for the shard folders}"
mkdir -p "$shards"
# Exit 3 (a module outside its limits) and 4 (an element failed) still
# write the shard; its rows say why, and the merge reports them.
swarmcast run "$model" --config "$config" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --out "$shards/s$SLURM_ARRAY_TASK_ID" --quiet || [[ $? -eq 3 || $? -eq 4 ]]
