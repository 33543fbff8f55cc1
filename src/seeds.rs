//! The one seed tree: every random stream of the harness is [`Seed::root`]`(root).child(..)…`,
//! a function of (root seed, a path of names), and nothing else derives seeds.
//!
//! A node's value is the first 8 bytes of sha256 over the parent's value and the child's name
//! (length-prefixed, so `a/bc` and `ab/c` differ). Two runs that walk the same path from the
//! same root draw the same stream, whatever else they do; two different paths draw independent
//! streams. [`STREAMS`] lists every path the harness walks (README's table is made from it, and
//! a test checks that no two share one).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

/// A node of the seed tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Seed(u64);

impl Seed {
    /// The tree's root: a run's seed (`--seed`) or a training seed.
    pub fn root(seed: u64) -> Seed {
        Seed(seed)
    }

    /// The child named `name` (a path component: a stage, a scene, a role, an index).
    pub fn child(self, name: impl std::fmt::Display) -> Seed {
        let name = name.to_string();
        let mut h = Sha256::new();
        h.update(self.0.to_le_bytes());
        h.update((name.len() as u64).to_le_bytes());
        h.update(name.as_bytes());
        let d = h.finalize();
        let mut b = [0u8; 8];
        b.copy_from_slice(&d[..8]);
        Seed(u64::from_le_bytes(b))
    }

    /// Its value, e.g. to seed a generator that is not a ChaCha8 or to pass on as a root.
    pub fn value(self) -> u64 {
        self.0
    }

    /// Its random stream.
    pub fn rng(self) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(self.0)
    }
}

/// Every random stream the harness draws: (path below its root, the root, what it drives).
/// `{scene}` is a task or object name, `{role}` f or g, `{kind}` D or E, `{i}` an index, `{method}`
/// a method's slug, `{label}` a comparison's label.
pub const STREAMS: &[(&str, &str, &str)] = &[
    ("bottleneck/{scene}", "run seed", "a reaching object's artificial bottleneck"),
    ("poses/{scene}", "run seed", "the test poses of a scene (the same for every method and training seed)"),
    ("collect/{scene}/{kind}/{i}", "training seed", "trajectory i of dataset D or E (start, target, jitter)"),
    ("collect/{scene}/at-h/{i}", "training seed", "view i of the held-out check at the bottleneck height"),
    ("train/{scene}/{role}/split", "training seed", "the train / validation split of trajectories"),
    ("train/{scene}/{role}/init", "training seed", "the network's initial weights"),
    ("train/{scene}/{role}/batches", "training seed", "minibatch order and colour jitter"),
    ("train/{scene}/{role}/dropout", "training seed", "dropout masks during training"),
    ("train/{scene}/{role}/predicted", "training seed", "the Predicted-σ network's initial weights"),
    ("episode/{scene}/{i}/{method}", "training seed", "an episode's MC-dropout masks and estimator draws"),
    ("realism/{scene}/{kind}/{i}", "training seed", "trajectory i's actuation error and image noise (`realism`)"),
    ("realism/{scene}/at-h/{i}", "training seed", "the at-h check's view i: actuation error and image noise"),
    (
        "realism/{scene}/episode/{i}",
        "training seed",
        "test pose i's actuation error and image noise, every method alike",
    ),
    ("realism/{scene}/camera", "training seed", "the wrist camera's error at test, the same for every episode"),
    ("report/{label}", "0", "a report's bootstrap resamples and sign flips for the comparison {label}"),
];

/// The seed of a report's comparison `label` (its bootstrap and sign-flip draws).
pub fn report(label: &str) -> u64 {
    Seed::root(0).child("report").child(label).value()
}

/// The node `realism/{scene}` of a training seed (children `D/{i}`, `E/{i}`, `at-h/{i}`,
/// `episode/{i}`, `camera`), drawn only where a `realism` setting is on.
pub fn realism(seed: u64, scene: &str) -> Seed {
    Seed::root(seed).child("realism").child(scene)
}

/// The stream of a reaching object's artificial bottleneck: the one function `c2f train`,
/// `bench reaching`, `bench ablation` and `check-robot` use, so that they share units.
pub fn bottleneck(run_seed: u64, scene: &str) -> u64 {
    Seed::root(run_seed).child("bottleneck").child(scene).value()
}

/// The node `train/{scene}/{role}` of a training seed; its children `split`, `init`, `batches`,
/// `dropout` and `predicted` drive one network's training.
pub fn training(seed: u64, scene: &str, role: &str) -> Seed {
    Seed::root(seed).child("train").child(scene).child(role)
}

/// The node `collect/{scene}` of a training seed (children `D/{i}`, `E/{i}`, `at-h/{i}`).
pub fn collection(seed: u64, scene: &str) -> Seed {
    Seed::root(seed).child("collect").child(scene)
}

/// The stream of one episode: `episode/{scene}/{pose}/{method}` of its training seed.
pub fn episode(seed: u64, scene: &str, pose: usize, method: &str) -> ChaCha8Rng {
    Seed::root(seed).child("episode").child(scene).child(pose).child(method).rng()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_two_streams_share_a_path() {
        let mut paths: Vec<&str> = STREAMS.iter().map(|s| s.0).collect();
        paths.sort();
        let n = paths.len();
        paths.dedup();
        assert_eq!(paths.len(), n, "a stream path is listed twice");
        // No path is a prefix of another (a stream's node is never another's parent).
        for a in &paths {
            for b in &paths {
                assert!(a == b || !b.starts_with(&format!("{a}/")), "{a} is a prefix of {b}");
            }
        }
    }

    #[test]
    fn paths_are_length_prefixed_and_distinct() {
        let r = Seed::root(1);
        assert_ne!(r.child("ab").child("c"), r.child("a").child("bc"));
        assert_ne!(Seed::root(1), Seed::root(2));
        // The concrete streams of a small run are all different.
        let mut seen = std::collections::HashSet::new();
        for scene in ["mug", "shoe", "knife"] {
            assert!(seen.insert(bottleneck(0, scene)));
            for i in 0..50 {
                assert!(seen.insert(collection(0, scene).child("D").child(i).value()));
                assert!(seen.insert(collection(0, scene).child("E").child(i).value()));
            }
            for role in ["f", "g"] {
                for leaf in ["split", "init", "batches", "dropout", "predicted"] {
                    assert!(seen.insert(training(0, scene, role).child(leaf).value()));
                }
            }
        }
    }
}
