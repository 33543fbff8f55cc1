//! Learning works and is reproducible: a quick run on one object brings f's validation position
//! error well below the spread of its labels, and the same seed gives identical weights.

use c2f::config::Config;
use c2f::learn::collect::collect;
use c2f::learn::dataset::Kind;
use c2f::learn::train::train;
use c2f::tasks::reach::ReachObject;
use c2f::tasks::setup::ReachSetup;

#[test]
fn quick_training_learns_the_bottleneck() {
    let mut cfg = Config::default();
    // 20 epochs: with 12, the seed tree's draw of D ended at 0.301 of the label spread (18.7 of
    // 62.1 mm), a coin toss on the seed rather than a check that f learns.
    cfg.train.max_epochs = 20;
    cfg.train.patience = 20;
    let setup = ReachSetup::new(ReachObject::named("stapler").unwrap(), &cfg.world(), 1).unwrap();
    let ds = collect(&setup, &cfg.collect_settings(), Kind::D, 25, 1, &|_| {}).unwrap();
    let t = train(&ds, &cfg.train, 1, "stapler", "f", &|_, _, _, _| {}).unwrap();
    let v = t.info.val;
    eprintln!(
        "validation: mean position error {:.1} mm, label std {:.1} mm, RMS yaw {:.1}°, near h: {:.1}/{:.1} mm",
        v.mean_pos * 1e3,
        v.label_std_pos * 1e3,
        v.rms_yaw.to_degrees(),
        v.near_rms[0] * 1e3,
        v.near_rms[1] * 1e3
    );
    assert!(
        v.mean_pos < 0.3 * v.label_std_pos,
        "f did not learn: {:.1} mm vs label std {:.1} mm",
        v.mean_pos * 1e3,
        v.label_std_pos * 1e3
    );
    // The uncertainty models exist and are sane.
    assert!(v.rms_x > 0.0 && v.rms_yaw > 0.0);
    let s = t.predicted.sigma(&[[0.0, 0.0, 0.0]]).unwrap();
    assert!(s[0].iter().all(|x| x.is_finite() && *x > 0.0));
}

#[test]
fn same_seed_gives_identical_weights() {
    let mut cfg = Config::default();
    cfg.train.max_epochs = 2;
    let setup = ReachSetup::new(ReachObject::named("mug").unwrap(), &cfg.world(), 2).unwrap();
    let ds = collect(&setup, &cfg.collect_settings(), Kind::E, 3, 2, &|_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for (i, seed) in [5u64, 5, 6].iter().enumerate() {
        let t = train(&ds, &cfg.train, *seed, "mug", "g", &|_, _, _, _| {}).unwrap();
        let p = dir.path().join(format!("w{i}.safetensors"));
        t.net.save(&p).unwrap();
        files.push(std::fs::read(&p).unwrap());
    }
    assert!(files[0] == files[1], "same seed, different weights");
    assert!(files[0] != files[2], "another seed should give other weights");
}
