//! How a benchmark run is split: the training seeds it repeats its learning over, and the shard
//! of its units one process runs (`--shard i/n`, e.g. one Slurm array task), balanced by cost.

use std::str::FromStr;

use crate::error::{Error, Result};

/// The training seeds of a run: each seed collects its own D and E and trains its own f and g.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Seeds(pub Vec<u64>);

/// The most training seeds one run takes (each is a full table's collection and training).
pub const MAX_SEEDS: usize = 100;

impl Seeds {
    /// Parses `--seeds`: a count `N` (seeds `base`, `base+1`, …, `base+N−1`) or a list `0,3,7`
    /// (`2,` is the list of seed 2 alone).
    /// Duplicates and an empty list are errors.
    pub fn parse(text: &str, base: u64) -> Result<Seeds> {
        let text = text.trim();
        let bad = |why: String| {
            Error::Invalid(format!("--seeds {text:?}: {why}; pass a count (--seeds 5) or a list (--seeds 0,3,7)"))
        };
        let seeds: Vec<u64> = if text.contains(',') {
            // A trailing comma makes a list of one: `--seeds 2,` is training seed 2 alone (where
            // `--seeds 2` would be a count, and `--seed 2` would move the test poses too).
            text.strip_suffix(',')
                .unwrap_or(text)
                .split(',')
                .map(|s| s.trim().parse::<u64>().map_err(|e| bad(format!("'{s}' is not a seed ({e})"))))
                .collect::<Result<_>>()?
        } else {
            let n: u64 = text.parse().map_err(|e| bad(format!("not a count ({e})")))?;
            if n == 0 {
                return Err(bad("at least one seed is needed".into()));
            }
            if n > MAX_SEEDS as u64 {
                return Err(bad(format!(
                    "{n} training seeds would collect and train {n} times over; at most {MAX_SEEDS} (each seed \
                     costs a full table's training)"
                )));
            }
            if base.checked_add(n - 1).is_none() {
                return Err(bad(format!("seeds {base} … {base} + {} pass 2^64; give a smaller --seed", n - 1)));
            }
            (0..n).map(|i| base + i).collect()
        };
        if seeds.len() > MAX_SEEDS {
            return Err(bad(format!("{} seeds listed; at most {MAX_SEEDS}", seeds.len())));
        }
        let mut sorted = seeds.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(bad(format!("seed {} is listed twice", w[0])));
        }
        Ok(Seeds(seeds))
    }

    /// Just `seed` (the default: one training run).
    pub fn one(seed: u64) -> Seeds {
        Seeds(vec![seed])
    }
}

/// One share of a run's units: `index` of `count`, 1-based as written (`--shard 2/3`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1 ..= count.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl FromStr for Shard {
    type Err = Error;
    fn from_str(s: &str) -> Result<Shard> {
        let bad = || {
            Error::Invalid(format!(
                "--shard {s:?}: expected i/n with 1 ≤ i ≤ n, e.g. --shard 2/3 (in Slurm: --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT with --array=1-n)"
            ))
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Deals `costs` out to `n` shards, most expensive first, each to the least loaded shard so far
/// (ties to the lowest index): a deterministic longest-processing-time schedule. Returns the
/// 0-based shard of each item.
pub fn balance(costs: &[f64], n: usize) -> Vec<usize> {
    let n = n.max(1);
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; n];
    let mut out = vec![0; costs.len()];
    for i in order {
        let s = (0..n).min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b))).unwrap_or(0);
        load[s] += costs[i];
        out[i] = s;
    }
    out
}

/// Whether item `i` of a list belongs to `shard` (`None`: every item does), given the item's
/// 0-based shard from [`balance`] or a round-robin deal.
pub fn mine(shard: Option<Shard>, assigned: usize) -> bool {
    shard.is_none_or(|s| s.index - 1 == assigned)
}

/// The (pose, method) episodes of one (scene, seed) that `shard` runs, dealt round robin over the
/// whole run: the run's episodes are numbered in order, `offset` is the number of this batch's
/// first, and episode k goes to shard k mod n. Advances `offset` past the batch.
pub fn deal_episodes<M: Copy>(
    poses: usize,
    methods: &[M],
    offset: &mut usize,
    shard: Option<Shard>,
) -> Vec<(usize, M)> {
    let n = shard.map_or(1, |s| s.count);
    let first = *offset;
    *offset += poses * methods.len();
    (0..poses)
        .flat_map(|p| methods.iter().map(move |&m| (p, m)))
        .enumerate()
        .filter(|(k, _)| mine(shard, (first + k) % n))
        .map(|(_, j)| j)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse_counts_and_lists() {
        assert_eq!(Seeds::parse("3", 5).unwrap(), Seeds(vec![5, 6, 7]));
        assert_eq!(Seeds::parse("0,3,7", 5).unwrap(), Seeds(vec![0, 3, 7]));
        // A trailing comma: a list of one (seed 2 alone, not a count of 2).
        assert_eq!(Seeds::parse("2,", 0).unwrap(), Seeds(vec![2]));
        assert_eq!(Seeds::parse("0,3,", 0).unwrap(), Seeds(vec![0, 3]));
        for bad in ["0", "", "a", "1,1", "1,,2", ",", "2,,", "101", "4294967296", "18446744073709551615"] {
            let e = Seeds::parse(bad, 0).unwrap_err().to_string();
            assert!(e.contains("--seeds"), "{bad}: {e}");
        }
        // Counting up from the largest seed would wrap to 0: refused, not wrapped.
        assert!(Seeds::parse("2", u64::MAX).unwrap_err().to_string().contains("2^64"));
        assert_eq!(Seeds::parse("1", u64::MAX).unwrap(), Seeds(vec![u64::MAX]));
        assert_eq!(Seeds::parse("100", 0).unwrap().0.len(), 100);
    }

    #[test]
    fn shard_parses_one_based() {
        assert_eq!("2/3".parse::<Shard>().unwrap(), Shard { index: 2, count: 3 });
        for bad in ["0/3", "4/3", "1/0", "x", "1-3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn episodes_are_dealt_round_robin_across_batches() {
        let shard = |i| Some(Shard { index: i, count: 3 });
        let (mut a, mut b) = (0, 0);
        // Batch 1: episodes 0..4 → shard 1 gets 0 and 3; batch 2: 4..8 → shard 1 gets 6.
        assert_eq!(deal_episodes(2, &['x', 'y'], &mut a, shard(1)), vec![(0, 'x'), (1, 'y')]);
        assert_eq!(deal_episodes(2, &['x', 'y'], &mut a, shard(1)), vec![(1, 'x')]);
        assert_eq!(a, 8);
        assert_eq!(deal_episodes(2, &['x', 'y'], &mut b, None).len(), 4);
    }

    #[test]
    fn balance_is_longest_processing_time_first() {
        // 8 | 5 + 2 + 2 | 4 + 3 + 1: loads 8, 9, 8.
        let costs = [1.0, 8.0, 5.0, 4.0, 3.0, 2.0, 2.0];
        let a = balance(&costs, 3);
        let mut load = [0.0; 3];
        for (i, &s) in a.iter().enumerate() {
            load[s] += costs[i];
        }
        assert_eq!(load, [8.0, 9.0, 8.0]);
        assert_eq!(balance(&costs, 3), a, "deterministic");
        assert!(balance(&costs, 1).iter().all(|&s| s == 0));
    }
}

/// What a run will build, estimated before any work: its networks, its episodes, and the memory
/// its largest dataset needs while a network trains on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Workload {
    /// Networks to train (scenes × training seeds × roles), cached or not.
    pub networks: usize,
    /// Episodes to run (scenes × training seeds × poses × methods), cached or not.
    pub episodes: usize,
    /// Trajectories of the largest dataset.
    pub trajectories: usize,
    /// Estimated peak memory of the largest dataset, bytes: its images twice over (collection holds
    /// the trajectories and their concatenation), at the most samples a trajectory can store.
    pub peak_bytes: f64,
}

/// A run is "large" (its workload is printed before it starts) from these sizes on.
const LARGE_NETWORKS: usize = 100;
const LARGE_EPISODES: usize = 20_000;
const LARGE_BYTES: f64 = 2e9;

impl Workload {
    /// The workload of `scenes` scenes × `seeds` training seeds × `roles` networks each, with
    /// `poses` × `methods` episodes per (scene, seed), under `cfg`.
    pub fn estimate(
        cfg: &crate::config::Config,
        scenes: usize,
        seeds: usize,
        roles: usize,
        poses: usize,
        methods: usize,
    ) -> Workload {
        let c = &cfg.collect;
        // D stores one image per control step while the tcp descends from the start height at the
        // linear speed; each of E's moves is shorter than that descent (an upper bound for both).
        let per_d = (cfg.task_space.start_height * cfg.sim.control_hz / cfg.motion.linear_speed).ceil().max(1.0);
        let per_e = per_d * c.e_moves.max(1) as f64;
        let (d, e) = (c.trajectories_d as f64 * per_d, c.trajectories_e as f64 * per_e);
        let (trajectories, samples) = if d >= e { (c.trajectories_d, d) } else { (c.trajectories_e, e) };
        let side = cfg.camera.wrist_size as f64;
        let image = side * side * cfg.train.net.input.count() as f64;
        // Training reads batches; collection holds the trajectories and their concatenation.
        let peak_bytes = samples * (2.0 * image + 72.0);
        let networks = scenes.saturating_mul(seeds).saturating_mul(roles);
        let episodes = scenes.saturating_mul(seeds).saturating_mul(poses).saturating_mul(methods);
        Workload { networks, episodes, trajectories, peak_bytes }
    }

    /// Checks the workload against the memory this machine has (`available` bytes, when known):
    /// an error naming the setting to lower when the largest dataset cannot be trained on here;
    /// otherwise the line to print first when the run is large, or `None`.
    pub fn check(&self, available: Option<f64>) -> Result<Option<String>> {
        let gb = |b: f64| b / 1e9;
        if let Some(avail) = available {
            if self.peak_bytes > avail {
                return Err(Error::Invalid(format!(
                    "this run would hold a dataset of {} trajectories, up to {:.1} GB while it is collected, \
                     but this machine has {:.1} GB available: lower --trajectories (collect.trajectories_d / \
                     trajectories_e) to at most {}",
                    self.trajectories,
                    gb(self.peak_bytes),
                    gb(avail),
                    ((self.trajectories as f64) * avail / self.peak_bytes).floor().max(1.0) as u64
                )));
            }
        }
        let large =
            self.networks >= LARGE_NETWORKS || self.episodes >= LARGE_EPISODES || self.peak_bytes >= LARGE_BYTES;
        Ok(large.then(|| {
            format!(
                "a large run: {} networks to train, {} episodes, datasets of {} trajectories (up to {:.1} GB each while \
                 collected); cached units are reused",
                self.networks,
                self.episodes,
                self.trajectories,
                gb(self.peak_bytes)
            )
        }))
    }
}

/// This machine's available memory (Linux `MemAvailable`), bytes; `None` where unknown.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

#[cfg(test)]
mod workload_tests {
    use super::*;

    #[test]
    fn a_dataset_larger_than_memory_is_refused_naming_the_setting() {
        let mut cfg = crate::config::Config::default();
        let w = Workload::estimate(&cfg, 7, 1, 1, 5, 12);
        assert_eq!((w.networks, w.episodes), (7, 420));
        assert!(w.peak_bytes > 1e8 && w.peak_bytes < 2e9, "{}", w.peak_bytes);
        assert_eq!(w.check(Some(64e9)).unwrap(), None);
        cfg.collect.trajectories_d = 100_000;
        let big = Workload::estimate(&cfg, 7, 1, 1, 5, 12);
        let e = big.check(Some(24e9)).unwrap_err().to_string();
        assert!(e.contains("--trajectories") && e.contains("100000 trajectories"), "{e}");
        assert!(big.check(None).unwrap().unwrap().contains("a large run"));
        let many = Workload::estimate(&crate::config::Config::default(), 8, 100, 2, 10_000, 7);
        assert!(many.check(Some(64e9)).unwrap().unwrap().contains("1600 networks"));
    }
}
