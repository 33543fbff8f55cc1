#!/usr/bin/env bash
# Runs a bench as a Slurm job array on a cluster with a shared filesystem: one array task per
# shard (`c2f bench BENCH --shard i/N`, training first, balanced by cost), then a merge job that
# starts once every shard has succeeded (`c2f merge BENCH`) and writes the tables.
#
# Usage:  C2F_CACHE=/shared/c2f-cache scripts/slurm/submit.sh BENCH N [bench options...]
#   BENCH         imitation or reaching
#   N             number of shards (array tasks)
#   options       passed to every shard and to the merge, e.g. --seeds 5 --poses 20
# Environment:
#   C2F_CACHE     (required) a directory every node can read and write; the shards' units meet here
#   C2F_OUT       where the merge writes the tables (default: results/ in this checkout)
#   SBATCH_ARGS   extra sbatch flags for both jobs (partition, account, time), e.g. "-p cpu -A lab"
#   C2F_BIN       run this c2f binary instead of building one with cargo
# Shards that die can simply be resubmitted: finished units are read back, not rebuilt, and two
# jobs never build the same unit (each unit has its own lock in the cache).
set -euo pipefail
if [ $# -lt 2 ]; then
    sed -n '2,18p' "$0" >&2
    exit 2
fi
bench=$1
n=$2
shift 2
case "$bench" in imitation | reaching) ;; *) echo "BENCH must be imitation or reaching (got '$bench')" >&2; exit 2 ;; esac
case "$n" in '' | *[!0-9]* | 0) echo "N must be a number of shards >= 1 (got '$n')" >&2; exit 2 ;; esac
: "${C2F_CACHE:?set C2F_CACHE to a directory on a filesystem every node sees}"
root=$(cd "$(dirname "$0")/../.." && pwd)
out=${C2F_OUT:-$root/results}
mkdir -p "$C2F_CACHE/slurm-logs"
# Build once, here, so every job runs the same binary (its code fingerprints key the units).
if [ -n "${C2F_BIN:-}" ]; then
    bin=$C2F_BIN
else
    cargo build --release --manifest-path "$root/Cargo.toml"
    bin="$root/target/release/c2f"
fi
# shellcheck disable=SC2086 # SBATCH_ARGS is a list of flags
array=$(sbatch --parsable --array=1-"$n" ${SBATCH_ARGS:-} --job-name="c2f-$bench" \
    --output="$C2F_CACHE/slurm-logs/%x-%A_%a.log" \
    "$root/scripts/slurm/shard.sbatch" "$bin" "$bench" "$n" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable --dependency=afterok:"$array" ${SBATCH_ARGS:-} --job-name="c2f-$bench-merge" \
    --output="$C2F_CACHE/slurm-logs/%x-%j.log" \
    "$root/scripts/slurm/merge.sbatch" "$bin" "$bench" "$out" "$@")
echo "submitted: shards $array (array 1-$n), merge ${merge%%;*} (after every shard succeeds); logs in $C2F_CACHE/slurm-logs"
