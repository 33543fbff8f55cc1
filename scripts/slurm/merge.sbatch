#!/usr/bin/env bash
# Writes a bench's tables from the units its shards left in the shared cache (submitted by
# scripts/slurm/submit.sh with --dependency=afterok on the shard array). Fails, naming the unit,
# if any shard's work is missing; it never trains or reruns anything.
# Arguments: BIN BENCH OUT [bench options...]; environment: C2F_CACHE (shared directory).
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=00:30:00
set -euo pipefail
bin=$1
bench=$2
out=$3
shift 3
exec "$bin" merge "$bench" --cache "${C2F_CACHE:?}" --out "$out" "$@"
