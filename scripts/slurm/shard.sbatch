#!/usr/bin/env bash
# One shard of a c2f bench (submitted by scripts/slurm/submit.sh as an array task).
# Arguments: BIN BENCH N [bench options...]; environment: C2F_CACHE (shared directory).
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=04:00:00
set -euo pipefail
bin=$1
bench=$2
n=$3
shift 3
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-4}
exec "$bin" bench "$bench" --shard "${SLURM_ARRAY_TASK_ID:?not an array task}/$n" --cache "${C2F_CACHE:?}" "$@"
