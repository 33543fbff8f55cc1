#!/usr/bin/env bash
# Regenerates every committed table and figure in results/ (each file records its own
# provenance). Datasets and networks are cached in cache/, so a rerun with an unchanged
# configuration only re-evaluates.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -- tasks-report
# Both readings of the paper's test poses: inside (the default, STEM.*) and centre (STEM-centre.*);
# they share every dataset and network, so the second costs episodes only.
cargo run --release -- bench reaching
cargo run --release -- bench reaching --pose-range centre
cargo run --release -- bench imitation
cargo run --release -- bench imitation --pose-range centre
cargo run --release -- readings results/reaching.json results/reaching-centre.json --stem reaching-readings
cargo run --release -- readings results/imitation.json results/imitation-centre.json --stem imitation-readings
cargo run --release -- bench ablation --factors d-size,schedule,budget,width,jitter,mc-k,e-size,input   # about 1.5 h on 2 cores
cargo run --release -- bench ablation --factors d-size,schedule,budget,width,jitter,mc-k,e-size,input --pose-range centre --out results/ablation-centre   # episodes only
# What the verdicts depend on: D's start sampling and the simulator's realism, under both readings, one training
# seed per run (about 13 min each on 2 cores; realism's base level is d-start's, read from the cache), made one
# 3-seed report per factor and reading by `c2f combine` (builds nothing).
for f in d-start realism; do
  for s in 0 1 2; do
    cargo run --release -- bench ablation --factors $f --seeds $s, --out results/ablation-$f/seed-$s
    cargo run --release -- bench ablation --factors $f --seeds $s, --pose-range centre --out results/ablation-$f-centre/seed-$s   # episodes only
  done
  for r in "" -centre; do
    cargo run --release -- combine results/ablation-$f$r/seed-{0,1,2}/ablations.json --out results/ablation-$f$r
  done
done
# The data-efficiency curve with 3 training seeds, 10 to 200 trajectories (about 4 h of 2 cores cold).
cargo run --release -- bench ablation --factors d-size --d-sizes 10,25,100,200 --seeds 3 --out results/ablation-d-size
cargo run --release -- bench ablation --factors d-size --d-sizes 10,25,100,200 --seeds 3 --pose-range centre --out results/ablation-d-size-centre   # episodes only
# Its 400 level, one training seed per run (about 70 min each on 2 cores), so that a machine whose cache does
# not last can still add the others; `c2f combine` makes the seeds' runs into one report (docs/seeds-shards-cache.md).
cargo run --release -- bench ablation --factors d-size --d-sizes 400 --seeds 1 --out results/ablation-d-size-400/seed-0
cargo run --release -- bench ablation --factors d-size --d-sizes 400 --seeds 1 --pose-range centre --out results/ablation-d-size-400-centre/seed-0   # episodes only
for s in 1 2; do   # `--seeds 1,` is training seed 1 alone (`--seeds 1` is a count: seed 0)
  cargo run --release -- bench ablation --factors d-size --d-sizes 400 --seeds $s, --out results/ablation-d-size-400/seed-$s
  cargo run --release -- bench ablation --factors d-size --d-sizes 400 --seeds $s, --pose-range centre --out results/ablation-d-size-400-centre/seed-$s
done
# The 200 level again, one training seed per run (about 30 min each), so that 400 is set against 200 on the same
# poses and seeds in one report (the shared base level checks the runs against each other).
for s in 0 1 2; do
  cargo run --release -- bench ablation --factors d-size --d-sizes 200 --seeds $s, --out results/ablation-d-size-400/d200-seed-$s
  cargo run --release -- bench ablation --factors d-size --d-sizes 200 --seeds $s, --pose-range centre --out results/ablation-d-size-400-centre/d200-seed-$s
done
for r in "" -centre; do   # the six runs made into one report: 50, 200 and 400 over 3 seeds (builds nothing)
  cargo run --release -- combine results/ablation-d-size-400$r/{seed,d200-seed}-{0,1,2}/ablations.json --out results/ablation-d-size-400$r
done
# Its 800 and 1600 levels, one object and training seed per run (f at 800 trajectories takes about an hour on 2
# cores, at 1600 45-60 min on the faster machines that ran it), each made one report with the levels below it over
# the same seeds (`c2f combine` merges runs over other objects as well as seeds; list mug's runs before kettle's,
# the order of `--objects mug,kettle`).
# One level's run for one object and training seed ($1 trajectories, object $2, seed $3), under both readings.
d_size_run() {
  cargo run --release -- bench ablation --factors d-size --d-sizes $1 --objects $2 --seeds $3, --out results/ablation-d-size-$1/$2-seed-$3
  cargo run --release -- bench ablation --factors d-size --d-sizes $1 --objects $2 --seeds $3, --pose-range centre --out results/ablation-d-size-$1-centre/$2-seed-$3   # episodes only
}
for n in 800 1600; do
  for s in 0 1 2; do
    for o in mug kettle; do d_size_run $n $o $s; done
  done
done
for r in "" -centre; do   # builds nothing
  cargo run --release -- combine results/ablation-d-size-400$r/{seed,d200-seed}-{0,1,2}/ablations.json \
    results/ablation-d-size-800$r/{mug,kettle}-seed-{0,1,2}/ablations.json --out results/ablation-d-size-800$r
  cargo run --release -- combine results/ablation-d-size-400$r/{seed,d200-seed}-{0,1,2}/ablations.json \
    results/ablation-d-size-800$r/{mug,kettle}-seed-{0,1,2}/ablations.json \
    results/ablation-d-size-1600$r/{mug,kettle}-seed-{0,1,2}/ablations.json --out results/ablation-d-size-1600$r
done
# The 3200 level, the same way (each run 2.5-3.0 h of 2 cores from an empty cache, almost all of it f: one per
# session here, docs/results.md says why), made one report with the same seeds' runs of every level below.
for s in 0 1 2; do
  for o in mug kettle; do d_size_run 3200 $o $s; done
done
for r in "" -centre; do   # builds nothing
  cargo run --release -- combine results/ablation-d-size-400$r/{seed,d200-seed}-{0,1,2}/ablations.json \
    results/ablation-d-size-{800,1600,3200}$r/{mug,kettle}-seed-{0,1,2}/ablations.json --out results/ablation-d-size-3200$r
done
# How the training schedule was chosen: its factor over all seven reaching objects.
cargo run --release -- bench ablation --factors schedule --objects mug,shoe,truck,kettle,cereal,stapler,teapot --poses 5 --out results/ablation-schedule
cargo run --release -- bench ablation --factors width --seeds 3 --out results/ablation-width
cargo run --release -- bench ablation --factors width --seeds 3 --pose-range centre --out results/ablation-width-centre   # episodes only
for w in author base; do   # the width factor's two levels, per training seed (episodes only: read from the cache)
  cfg=(); [ "$w" = author ] && cfg=(--config assets/configs/author-width.yaml)
  cargo run --release -- bench reaching ${cfg[@]+"${cfg[@]}"} --objects mug,kettle --poses 10 --seeds 3 \
    --methods oracle,visual-servoing,first-image,filtering-prior,filtering-dropout --out "results/ablation-width/per-seed-$w"
done
# The thorough runs (hours on 2 cores; every unit is cached, so they resume). Table II's: 3 training seeds
# × 30 poses (`--seeds 0,1` first, then `--seeds 3`, reuses the first two seeds' units).
cargo run --release -- bench imitation --thorough --seeds 3 --poses 30
cargo run --release -- bench imitation --thorough --seeds 3 --poses 30 --pose-range centre
cargo run --release -- bench reaching --thorough --seeds 3
cargo run --release -- bench reaching --thorough --seeds 3 --pose-range centre
# The README's videos (a knife episode per method); its table goes elsewhere, not over Table II.
cargo run --release -- bench imitation --tasks knife --poses 1 --record results/videos --out "${TMPDIR:-/tmp}/c2f-knife-videos"
# The kernels' equivalence test: Table I with the deterministic kernels only (checkout 55c4320,
# whose datasets and seeds are the thorough run's), paired with the thorough run's first 5 poses.
#   root=$PWD; git worktree add /tmp/c2f-55c4320 55c4320 && (cd /tmp/c2f-55c4320 && cargo run --release -- \
#     bench reaching --seeds 3 --out "$root/results/kernel-equivalence")
cargo run --release -- equivalence results/reaching-thorough.json results/kernel-equivalence/reaching.json --stem kernel-equivalence
