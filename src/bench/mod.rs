//! The benchmarks that regenerate the paper's tables: the approach trajectory shared by both,
//! the experiment engine (work units and their keys, training seeds, shards), `bench reaching`
//! (Table I) and `bench imitation` (Table II). The tables themselves are written by
//! [`crate::report`].

pub mod ablation;
pub mod approach;
pub mod engine;
pub mod imitation;
pub mod observe;
pub mod plan;
pub mod reaching;
pub mod units;
pub mod video;

/// Progress hooks of a benchmark run (the command line draws bars with them; tests pass no-ops).
pub struct Hooks<'a> {
    /// A new stage starts ("mug: training f").
    pub stage: &'a (dyn Fn(&str) + Sync),
    /// Episodes done of the current batch: (done, total).
    pub episode: &'a (dyn Fn(usize, usize) + Sync),
    /// Trajectories collected of the current dataset: (done, total).
    pub collect: &'a (dyn Fn(usize, usize) + Sync),
    /// Training progress: (epoch, max epochs, train loss, validation loss).
    pub epoch: &'a (dyn Fn(usize, usize, f64, f64) + Sync),
}

impl Hooks<'static> {
    /// Hooks that report nothing.
    pub fn silent() -> Hooks<'static> {
        Hooks { stage: &|_| {}, episode: &|_, _| {}, collect: &|_, _| {}, epoch: &|_, _, _, _| {} }
    }
}
