//! Datasets D and E: labels agree with geometry, collection is deterministic, and the cache is
//! reused, rebuilt on a config change, and rebuilt when a file is damaged.

use c2f::bench::units::{dataset, dataset_unit, Code};
use c2f::cache::{Cache, Outcome};
use c2f::config::Config;
use c2f::learn::collect::collect;
use c2f::learn::dataset::Kind;
use c2f::sim::pose::{vertical, vertical_part, Pose};
use c2f::sim::World;
use c2f::tasks::setup::{Scene, Setup};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The bare arm scene with its marker block; bottleneck 4 cm above the block.
struct Marker;

impl Setup for Marker {
    fn name(&self) -> String {
        "arm-marker".into()
    }
    fn new_scene(&self, cfg: &c2f::sim::WorldSettings) -> c2f::Result<Box<dyn Scene>> {
        Ok(Box::new(World::load("arm", cfg)?))
    }
    fn bottleneck(&self) -> Pose {
        vertical(0.61, 0.01, 0.10, 0.3)
    }
    fn object_pose(&self) -> [f64; 3] {
        [0.6, 0.0, 0.0]
    }
    fn fingerprint(&self) -> String {
        "arm-v1".into()
    }
    fn code(&self) -> Vec<String> {
        vec![]
    }
}

fn same(a: &c2f::learn::dataset::Dataset, b: &c2f::learn::dataset::Dataset) -> bool {
    a.images == b.images && a.samples == b.samples && a.meta.key == b.meta.key
}

fn small_cfg(n: usize) -> Config {
    let mut cfg = Config::default();
    cfg.collect.trajectories_d = n;
    cfg.collect.trajectories_e = n;
    cfg
}

#[test]
fn labels_agree_with_geometry() {
    let cfg = small_cfg(2);
    for kind in [Kind::D, Kind::E] {
        let ds = collect(&Marker, &cfg.collect_settings(), kind, 2, 3, &|_| {}).unwrap();
        assert!(ds.len() > 5, "{kind:?}: only {} samples", ds.len());
        let b = Marker.bottleneck();
        let mut worst = (0.0f64, 0.0f64);
        for s in &ds.samples {
            let e = vertical_part(&vertical(s.tcp[0], s.tcp[1], s.tcp[2], s.tcp[3]));
            let t_eb = Isometry3::from_parts(
                Translation3::new(s.x, s.y, s.dz),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s.yaw),
            );
            let got = e * t_eb;
            worst.0 = worst.0.max((got.translation.vector - b.translation.vector).norm());
            worst.1 = worst.1.max(got.rotation.angle_to(&b.rotation));
            if kind == Kind::D {
                assert!(s.dz > 0.0, "D sample below the bottleneck height");
            } else {
                assert!(s.dz.abs() < 1e-3, "E sample off the bottleneck height by {} m", s.dz);
            }
        }
        assert!(
            worst.0 < 1e-4 && worst.1.to_degrees() < 0.01,
            "{kind:?}: {:.5} mm, {:.5}°",
            worst.0 * 1e3,
            worst.1.to_degrees()
        );
        // Images are real renders, not blank.
        let img = ds.image(0);
        let mean = img.iter().map(|&v| v as f64).sum::<f64>() / img.len() as f64;
        let var = img.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / img.len() as f64;
        assert!(var.sqrt() > 3.0);
    }
}

#[test]
fn same_seed_gives_byte_identical_datasets() {
    let cfg = small_cfg(3);
    let a = collect(&Marker, &cfg.collect_settings(), Kind::D, 3, 11, &|_| {}).unwrap();
    let b = collect(&Marker, &cfg.collect_settings(), Kind::D, 3, 11, &|_| {}).unwrap();
    assert!(a.images == b.images, "images differ");
    assert!(a.samples == b.samples, "labels differ");
    let c = collect(&Marker, &cfg.collect_settings(), Kind::D, 3, 12, &|_| {}).unwrap();
    assert!(a.samples != c.samples, "another seed must give other trajectories");
}

#[test]
fn rgbd_datasets_hold_the_same_colours_plus_depth_under_their_own_key() {
    let cfg = small_cfg(2);
    let mut cfg_d = cfg.clone();
    cfg_d.train.net.input = c2f::sim::Channels::Rgbd;
    let a = collect(&Marker, &cfg.collect_settings(), Kind::E, 2, 4, &|_| {}).unwrap();
    let b = collect(&Marker, &cfg_d.collect_settings(), Kind::E, 2, 4, &|_| {}).unwrap();
    assert_eq!(b.channels(), c2f::sim::Channels::Rgbd);
    assert_eq!((a.samples.len(), b.images.len()), (b.samples.len(), a.images.len() / 3 * 4));
    assert!(a.samples == b.samples, "rendering depth changed the trajectories");
    let colours: Vec<u8> = b.images.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    assert!(colours == a.images, "RGB-D's colour bytes differ from the RGB dataset's");
    let depth: Vec<u8> = b.image(0).chunks_exact(4).map(|p| p[3]).collect();
    assert!(depth.iter().max() > depth.iter().min(), "depth is flat over the first image");
    let ka = dataset_unit(Code::built(), &Marker, &cfg, Kind::E, 4).key;
    assert_ne!(ka, dataset_unit(Code::built(), &Marker, &cfg_d, Kind::E, 4).key);
    // Training refuses a dataset whose images are not what the network takes.
    let e =
        c2f::learn::train::train(&a, &cfg_d.train, 1, "arm-marker", "g", &|_, _, _, _| {}).err().unwrap().to_string();
    assert!(e.contains("rgb") && e.contains("rgbd"), "{e}");
}

/// The dataset unit of `cfg` in `cache` and what the cache did for it.
fn get(cache: &Cache, cfg: &Config) -> (c2f::learn::dataset::Dataset, Outcome) {
    let ds = dataset(cache, Code::built(), &Marker, cfg, Kind::E, 5, &|_| {}).unwrap();
    (ds, cache.events().last().unwrap().outcome.clone())
}

#[test]
fn cache_is_reused_rebuilt_on_change_and_on_damage() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::new(dir.path());
    let cfg = small_cfg(2);
    let (a, o) = get(&cache, &cfg);
    assert_eq!(o, Outcome::Built);
    let (b, o) = get(&cache, &cfg);
    assert_eq!(o, Outcome::Reused);
    assert!(same(&a, &b));
    // A changed configuration gets its own key: built, not reused.
    let mut cfg2 = cfg.clone();
    cfg2.collect.e_target_pos = 0.01;
    let (_, o) = get(&cache, &cfg2);
    assert_eq!(o, Outcome::Built);
    // The other dataset's trajectory count is not part of E's key.
    let mut cfg3 = cfg.clone();
    cfg3.collect.trajectories_d = 7;
    assert_eq!(get(&cache, &cfg3).1, Outcome::Reused);
    // Damage: truncate the images file, then flip a byte in the labels.
    let ddir = cache.dir(&dataset_unit(Code::built(), &Marker, &cfg, Kind::E, 5));
    let img = ddir.join("images.u8");
    let bytes = std::fs::read(&img).unwrap();
    std::fs::write(&img, &bytes[..bytes.len() - 100]).unwrap();
    let (c, o) = get(&cache, &cfg);
    assert!(matches!(&o, Outcome::Rebuilt(why) if why.contains("images.u8")), "{o:?}");
    assert!(same(&c, &a));
    let lab = ddir.join("labels.f64");
    let mut bytes = std::fs::read(&lab).unwrap();
    bytes[17] ^= 0x40;
    std::fs::write(&lab, &bytes).unwrap();
    let (d, o) = get(&cache, &cfg);
    assert!(matches!(&o, Outcome::Rebuilt(why) if why.contains("labels.f64")), "{o:?}");
    assert!(same(&d, &a));
}

#[test]
fn zero_trajectories_is_an_error() {
    let cfg = small_cfg(1);
    let e = collect(&Marker, &cfg.collect_settings(), Kind::D, 0, 1, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("at least 1"), "{e}");
    let e = Config::from_yaml_str("collect:\n  trajectories_d: 0\n", "x.yaml").unwrap_err();
    assert!(e.to_string().contains("trajectories_d"), "{e}");
}

#[test]
fn unwritable_cache_dir_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not-a-dir");
    std::fs::write(&file, b"x").unwrap();
    let cache = Cache::new(file.join("sub"));
    let e = dataset(&cache, Code::built(), &Marker, &small_cfg(1), Kind::E, 1, &|_| {}).unwrap_err();
    let e = e.to_string();
    assert!(e.contains("not-a-dir/sub") && e.contains("cannot be created") && e.contains("--cache DIR"), "{e}");
}
