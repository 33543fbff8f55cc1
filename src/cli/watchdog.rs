//! The run's last health check: a stage that makes no progress for a long time. Every progress
//! report of a bench beats the watchdog; a process waiting for another's cache lock counts as
//! progressing (the other holds the lock only while it lives). When nothing has moved for the
//! limit (`C2F_STALL_S` seconds, default 1800), the run stops with a message naming its stage
//! and the settings most likely at fault, and writes no table.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The default limit: far above the longest step a run reports (one epoch on the largest
/// dataset the workload check admits, one episode with a slow Python estimator).
pub const DEFAULT_STALL_S: f64 = 1800.0;

/// The stall limit: `C2F_STALL_S` (seconds, > 0) or the default.
pub fn limit() -> anyhow::Result<Duration> {
    match std::env::var("C2F_STALL_S") {
        Ok(v) if !v.trim().is_empty() => {
            let s: f64 = v.trim().parse().map_err(|_| anyhow::anyhow!("C2F_STALL_S={v:?}: give seconds, e.g. 1800"))?;
            if !(s > 0.0 && s.is_finite() && s <= 1e7) {
                anyhow::bail!("C2F_STALL_S={v}: must be between 0 and 10000000 seconds");
            }
            Ok(Duration::from_secs_f64(s))
        }
        _ => Ok(Duration::from_secs_f64(DEFAULT_STALL_S)),
    }
}

/// Watches a run's progress from a thread of its own; stopped when dropped.
pub struct Watchdog {
    last: Arc<Mutex<(Instant, String)>>,
    stop: Arc<AtomicBool>,
}

impl Watchdog {
    /// Starts watching with `limit`.
    pub fn start(limit: Duration) -> Watchdog {
        let last = Arc::new(Mutex::new((Instant::now(), "starting".to_string())));
        let stop = Arc::new(AtomicBool::new(false));
        let (l, s) = (last.clone(), stop.clone());
        let tick = (limit / 4).clamp(Duration::from_millis(5), Duration::from_secs(5));
        std::thread::spawn(move || {
            let mut woke = Instant::now();
            while !s.load(Ordering::Relaxed) {
                std::thread::sleep(tick);
                let now = Instant::now();
                let away = suspended(now - woke, tick);
                woke = now;
                let mut g = l.lock().unwrap_or_else(|e| e.into_inner());
                if crate::cache::waiting() {
                    g.0 = now;
                    continue;
                }
                // A process that did not run (stopped by SIGSTOP or a job shell's ^Z, a laptop
                // suspended under a clock that counts it) made no progress because it was not let
                // to: that time is not the run's stall.
                g.0 = (g.0 + away).min(now);
                if g.0.elapsed() > limit && !s.load(Ordering::Relaxed) {
                    eprintln!(
                        "error: no progress for {:.0} s in stage \"{}\": the run is stopped and no table is written. A \
                         stage that stalls usually means motion speeds far below the defaults (motion.linear_speed, \
                         motion.joint_speed_scale), a tiny sim.timestep, or a Python estimator that blocks. Cached \
                         units are kept. The limit is C2F_STALL_S (seconds, default {DEFAULT_STALL_S:.0}).",
                        g.0.elapsed().as_secs_f64(),
                        g.1
                    );
                    super::exit_now(1);
                }
            }
        });
        Watchdog { last, stop }
    }

    /// Something moved; `stage` names the new stage, when one starts.
    pub fn beat(&self, stage: Option<&str>) {
        let mut g = self.last.lock().unwrap_or_else(|e| e.into_inner());
        g.0 = Instant::now();
        if let Some(s) = stage {
            g.1 = s.to_string();
        }
    }
}

/// How long a watchdog that slept `slept` for a `tick` was kept from running: the oversleep past
/// a slack of one more tick (at least 1 s), which a busy machine's scheduler never reaches.
fn suspended(slept: Duration, tick: Duration) -> Duration {
    slept.saturating_sub(tick + tick.max(Duration::from_secs(1)))
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_oversleep_past_the_slack_counts_as_suspended() {
        let t = Duration::from_secs(5);
        assert_eq!(suspended(Duration::from_millis(5010), t), Duration::ZERO);
        assert_eq!(suspended(Duration::from_secs(10), t), Duration::ZERO);
        // Stopped for an hour: all but the slack is forgiven.
        assert_eq!(suspended(Duration::from_secs(3610), t), Duration::from_secs(3600));
        // Short ticks keep a slack of 1 s.
        let t = Duration::from_millis(5);
        assert_eq!(suspended(Duration::from_millis(900), t), Duration::ZERO);
        assert_eq!(suspended(Duration::from_millis(3005), t), Duration::from_secs(2));
    }
}
