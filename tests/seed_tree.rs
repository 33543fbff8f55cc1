//! The seed tree (`c2f::seeds`): `c2f train` and `bench reaching` walk the same paths, so a
//! network trained by one is read back by the other from the same cache (nothing rebuilt).

use std::process::Command;

fn c2f(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_c2f")).args(args).output().unwrap()
}

#[test]
fn train_and_bench_reaching_share_units() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let cache = cache.to_str().unwrap();
    let out = dir.path().join("out");
    let o = c2f(&["train", "--scene", "stapler", "--net", "f", "--quick", "--seed", "5", "--cache", cache]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = c2f(&[
        "bench",
        "reaching",
        "--objects",
        "stapler",
        "--quick",
        "--seed",
        "5",
        "--methods",
        "first-image",
        "--cache",
        cache,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("reaching.json")).unwrap()).unwrap();
    let reused = json["provenance"]["units_reused"].as_u64().unwrap();
    // f came from `c2f train` (so its D is not needed); only the episodes are new.
    let episodes = json["episodes"].as_array().unwrap().len() as u64;
    let built = json["provenance"]["units_built"].as_u64().unwrap();
    assert!(
        reused >= 1 && built == episodes,
        "bench reaching rebuilt what c2f train made ({reused} reused, {built} built)"
    );
}
