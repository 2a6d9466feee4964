#!/bin/bash
# One shard of a campaign per array task. Submit from the workspace root:
#
#   sbatch --array=1-50 cluster/slurm/campaign.sbatch
#
# Number the array from 1 without gaps: the task count is the shard count.
# SCENARIO, EPISODES and OUT can be set in the submitting environment
# (sbatch exports it); the defaults are the rover-hw timing campaign.
#SBATCH --job-name=lbcbf-campaign
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:?run me with sbatch}"
scenario=${SCENARIO:-rover-hw}
episodes=${EPISODES:-10000}
out=${OUT:-results}
shard="${SLURM_ARRAY_TASK_ID:?submit as an array}/${SLURM_ARRAY_TASK_COUNT}"
cargo xtask campaign --scenario "$scenario" --episodes "$episodes" \
  --shard "$shard" --out "$out/shard-${SLURM_ARRAY_TASK_ID}"
