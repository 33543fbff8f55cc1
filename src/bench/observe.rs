//! Watching an episode without changing it: the runner tells an [`EpisodeObserver`] when the
//! episode starts, reaches a key moment, enters a phase and ends, and knows nothing else about
//! what the observer does with that ([`crate::bench::video::Recorder`] draws `--record`'s strips
//! and videos; [`Unobserved`] does nothing). Observers only read the world and render through
//! their own cameras, so an observed episode gives the same result as an unobserved one (the
//! `--record` replay check in `bench imitation` holds this to the bit).

use crate::error::Result;
use crate::sim::{Camera, World};

/// The phases of an imitation episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodePhase {
    /// The approach along the straight line while fusing f's predictions.
    Approach,
    /// g's last-inch correction.
    Correction,
    /// The demo's end-effector velocities replayed.
    Replay,
}

/// Something that watches an episode.
pub trait EpisodeObserver {
    /// The episode starts (the world is reset and settled).
    fn begin(&mut self, _world: &mut World) -> Result<()> {
        Ok(())
    }
    /// A key moment (`"start"`, `"approach"`, `"correction"`) with the wrist camera at hand.
    fn moment(&mut self, _world: &mut World, _wrist: &mut Camera, _label: &str) -> Result<()> {
        Ok(())
    }
    /// A phase begins.
    fn phase(&mut self, _world: &World, _phase: EpisodePhase) {}
    /// The episode ended; `success`: the task's check held.
    fn end(&mut self, _world: &mut World, _wrist: &mut Camera, _success: bool) -> Result<()> {
        Ok(())
    }
}

/// The observer that watches nothing.
pub struct Unobserved;

impl EpisodeObserver for Unobserved {}
