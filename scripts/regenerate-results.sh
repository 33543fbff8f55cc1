#!/usr/bin/env bash
# Regenerates every committed table and figure in results/ (each file records its own
# provenance). Datasets and networks are cached in cache/, so a rerun with an unchanged
# configuration only re-evaluates.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -- tasks-report
cargo run --release -- bench reaching
cargo run --release -- bench imitation
cargo run --release -- bench ablation   # about an hour on 2 cores
# The data-efficiency curve with 3 training seeds.
cargo run --release -- bench ablation --factors d-size --seeds 3 --out results/ablation-d-size
# How the training schedule was chosen: its factor over all seven reaching objects.
cargo run --release -- bench ablation --factors schedule --objects mug,shoe,truck,kettle,cereal,stapler,teapot --poses 5 --out results/ablation-schedule
# The thorough runs (3 training seeds; hours on 2 cores; every unit is cached, so they resume).
cargo run --release -- bench imitation --thorough --seeds 3
cargo run --release -- bench reaching --thorough --seeds 3
# The README's videos (a knife episode per method); its table goes elsewhere, not over Table II.
cargo run --release -- bench imitation --tasks knife --poses 1 --record results/videos --out "${TMPDIR:-/tmp}/c2f-knife-videos"
# The kernels' equivalence test: Table I with the deterministic kernels only (checkout 55c4320,
# whose datasets and seeds are the thorough run's), paired with the thorough run's first 5 poses.
#   root=$PWD; git worktree add /tmp/c2f-55c4320 55c4320 && (cd /tmp/c2f-55c4320 && cargo run --release -- \
#     bench reaching --seeds 3 --out "$root/results/kernel-equivalence")
cargo run --release -- equivalence results/reaching-thorough.json results/kernel-equivalence/reaching.json --stem kernel-equivalence
