//! The Slurm job-array scripts (`scripts/slurm/`) end to end against a stand-in `sbatch` that
//! runs the array's tasks as parallel processes and the dependent merge job after them: the
//! shards fill one cache and the merge writes the table. The shards run on one thread each (as
//! `--cpus-per-task=1` nodes would), and the merged table equals a plain 2-thread run's.

use std::path::Path;
use std::process::Command;

const FAKE_SBATCH: &str = r#"#!/usr/bin/env bash
# Stand-in for sbatch: runs the job now (an array's tasks in parallel) and prints a job id.
set -euo pipefail
array=""
while [ $# -gt 0 ]; do
    case "$1" in
        --array=*) array=${1#--array=} ;;
        --parsable | --dependency=* | --job-name=* | --output=* | -p | -A) ;;
        --*) ;;
        *) break ;;
    esac
    shift
done
script=$1
shift
echo "$script $*" >> "$FAKE_SBATCH_LOG"
if [ -n "$array" ]; then
    pids=()
    for i in $(seq "${array%-*}" "${array#*-}"); do
        SLURM_ARRAY_TASK_ID=$i bash "$script" "$@" >> "$FAKE_SBATCH_LOG.out" 2>&1 &
        pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p"; done
else
    bash "$script" "$@" >> "$FAKE_SBATCH_LOG.out" 2>&1
fi
echo "$RANDOM"
"#;

#[test]
fn slurm_array_then_merge_writes_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, FAKE_SBATCH).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&sbatch, std::fs::Permissions::from_mode(0o755)).unwrap();
    let (cache, out, log) = (dir.path().join("cache"), dir.path().join("out"), dir.path().join("sbatch.log"));
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let o = Command::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm/submit.sh"))
        .args(["imitation", "2", "--tasks", "lid", "--quick", "--seed", "4"])
        .env("PATH", path)
        .env("C2F_CACHE", &cache)
        .env("C2F_OUT", &out)
        .env("C2F_BIN", env!("CARGO_BIN_EXE_c2f"))
        .env("FAKE_SBATCH_LOG", &log)
        .env("SLURM_CPUS_PER_TASK", "1")
        .output()
        .unwrap();
    let jobs = std::fs::read_to_string(&log).unwrap_or_default();
    let output = std::fs::read_to_string(log.with_extension("log.out")).unwrap_or_default();
    assert!(
        o.status.success(),
        "{}\n{}\n{jobs}\n{output}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(jobs.contains("shard.sbatch") && jobs.contains("merge.sbatch"), "{jobs}");
    assert_eq!(output.lines().filter(|l| l.starts_with("shard ")).count(), 2, "two shards ran: {output}");
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("imitation.json")).unwrap()).unwrap();
    assert_eq!(j["episodes"].as_array().unwrap().len(), 3 * c2f::bench::imitation::ImMethod::all().len());
    assert_eq!(j["provenance"]["units_built"], 0, "the merge built units: {output}");
    // The same run in one process on 2 threads, from a cold cache: the same episodes, bit for bit
    // (the networks do not depend on the thread count).
    let (cache2, out2) = (dir.path().join("cache2"), dir.path().join("out2"));
    let o = Command::new(env!("CARGO_BIN_EXE_c2f"))
        .args(["bench", "imitation", "--tasks", "lid", "--quick", "--seed", "4", "--out"])
        .arg(&out2)
        .arg("--cache")
        .arg(&cache2)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j2: serde_json::Value = serde_json::from_slice(&std::fs::read(out2.join("imitation.json")).unwrap()).unwrap();
    assert_eq!(j["episodes"], j2["episodes"], "1-thread shards and a 2-thread run drew different episodes");
}
