//! Where a result file came from: the command, git commit, seeds, configuration, wall time,
//! cache use and machine of a run ([`Provenance`]), and of a later rendering ([`Rendered`]).

use serde::{Deserialize, Serialize};

use super::Finding;

/// Where a result file came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The command line that produced it.
    pub command: String,
    /// `git rev-parse HEAD` of the source tree (with `-dirty` if it had uncommitted changes outside
    /// `results/`, which a run regenerates).
    pub git_commit: String,
    /// The run's seed (object poses, bottlenecks; the default training seed).
    pub seed: u64,
    /// The training seeds (each its own D, E, f and g).
    pub seeds: Vec<u64>,
    /// The effective configuration.
    pub config: serde_json::Value,
    /// sha256 (16 hex) of the configuration's YAML.
    pub config_hash: String,
    /// Wall time of the whole run, s.
    pub wall_time_s: f64,
    /// Wall time per stage, s.
    pub stages: Vec<(String, f64)>,
    /// UTC date and time of the run.
    pub date: String,
    /// The machine: logical CPUs.
    pub cpus: usize,
    /// Cache units read back by this run (not rebuilt).
    pub units_reused: usize,
    /// Cache units this run built.
    pub units_built: usize,
    /// Build seconds per unit kind, summed over every unit the run used: this run's builds and,
    /// for units read back, their original builds (what the run costs from a cold cache; units
    /// built side by side each count).
    #[serde(default)]
    pub build_s: Vec<(String, f64)>,
    /// A smoke run (`--quick`): too few trajectories, epochs and poses for its verdicts to mean
    /// anything.
    #[serde(default)]
    pub smoke: bool,
    /// Set when the files were written again from the run's `.json` by `c2f report` (the numbers
    /// are the run's; the layout is the rendering commit's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rendered: Option<Rendered>,
    /// Set when the report combines runs of one ablation over other training seeds or levels
    /// (`c2f combine`): each run, in the order given.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub combined: Vec<Source>,
}

/// One of the runs a combined report was made from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// Its command line.
    pub command: String,
    /// Its git commit.
    pub git_commit: String,
    /// Its UTC date and time.
    pub date: String,
    /// Its training seeds.
    pub seeds: Vec<u64>,
    /// Its wall time, s.
    pub wall_time_s: f64,
}

/// A later rendering of a finished run's files from its `.json` (`c2f report`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rendered {
    /// The command line that rendered it.
    pub command: String,
    /// The git commit of the rendering code.
    pub git_commit: String,
    /// UTC date and time of the rendering.
    pub date: String,
}

/// The git commit of the source tree, `-dirty` when it has uncommitted changes, and a note when
/// the running binary was not built from the checkout's `src/` (a copied or stale binary: the
/// commit would not name the code that ran).
pub fn git_commit() -> String {
    let root = crate::paths::data_root().to_string_lossy().into_owned();
    let root = root.as_str();
    let out = std::process::Command::new("git").args(["-C", root, "rev-parse", "HEAD"]).output();
    let Ok(out) = out else { return "unknown (git not found)".into() };
    if !out.status.success() {
        return "unknown (not a git checkout)".into();
    }
    let mut c = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let dirty = std::process::Command::new("git")
        .args(["-C", root, "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results"])
        .output()
        .map(|o| !o.stdout.is_empty())
        .unwrap_or(false);
    if dirty {
        c.push_str("-dirty");
    }
    let other = crate::bench::units::Code::built().differences_on_disk(std::path::Path::new(root));
    if !other.is_empty() {
        c.push_str(&format!(
            " (but this binary was built from other sources: {} of src/ differ, e.g. {})",
            other.len(),
            other[0]
        ));
    }
    c
}

/// The current UTC time as `YYYY-MM-DD HH:MM:SS UTC` (no timezone database needed).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = (secs / 86400, secs % 86400);
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days as i64 + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, (rem % 3600) / 60, rem % 60)
}

/// This process's command line, as `c2f ARGS…` (whatever the binary's path).
pub fn command_line() -> String {
    if let Some(c) = COMMAND.read().unwrap_or_else(|e| e.into_inner()).clone() {
        return c;
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        "c2f".into()
    } else {
        format!("c2f {}", args.join(" "))
    }
}

impl Provenance {
    /// Provenance for a run of `cfg` with pose seed `seed` and training seeds `seeds`, started by
    /// the current process's command line.
    pub fn new(cfg: &crate::config::Config, seed: u64, seeds: &[u64]) -> Provenance {
        let command = command_line();
        let yaml = cfg.to_yaml();
        Provenance {
            command,
            git_commit: git_commit(),
            seed,
            seeds: seeds.to_vec(),
            config: serde_json::to_value(cfg).unwrap_or(serde_json::Value::Null),
            config_hash: crate::hash::sha256_hex(yaml.as_bytes())[..16].to_string(),
            wall_time_s: 0.0,
            stages: vec![],
            date: utc_now(),
            cpus: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            units_reused: 0,
            units_built: 0,
            build_s: vec![],
            smoke: false,
            rendered: None,
            combined: vec![],
        }
    }

    /// The sentence saying that the files were rendered again from the run's `.json` (empty when
    /// the run wrote them itself).
    pub fn rendered_text(&self) -> String {
        match &self.rendered {
            None => String::new(),
            Some(r) => format!(
                "\n> Rendered again from this run's .json by `{}` at git commit `{}`, {}: the episodes, errors and \
                 findings are the run's; the layout, and what the report computes from the episodes, are that commit's.\n",
                r.command, r.git_commit, r.date
            ),
        }
    }

    /// The sentence naming the runs a combined report was made from (empty for one run).
    pub fn combined_text(&self) -> String {
        if self.combined.is_empty() {
            return String::new();
        }
        let runs: Vec<String> = self
            .combined
            .iter()
            .map(|r| {
                let seeds: Vec<String> = r.seeds.iter().map(|s| s.to_string()).collect();
                format!(
                    "`{}` at git commit `{}`, {}, training seeds {}, wall time {:.0} s",
                    r.command,
                    r.git_commit,
                    r.date,
                    seeds.join(","),
                    r.wall_time_s
                )
            })
            .collect();
        format!(
            "\n> Combined from {} runs of the same code, scenes, configuration and pose seed, whose records it reports as \
             one run over all their training seeds and levels would (every measurement they share is identical in \
             each; the wall time, stages and cache counts above are theirs, summed): {}.\n",
            self.combined.len(),
            runs.join("; ")
        )
    }

    /// How a finding reads in this run: "holds" / "does not hold" / "inconclusive", or, for a
    /// smoke run, that its verdict means nothing.
    pub fn verdict(&self, f: &Finding) -> &'static str {
        if self.smoke {
            "smoke run: verdict not meaningful"
        } else {
            f.verdict.text()
        }
    }

    /// "seed 0" for one training seed equal to the pose seed, else both.
    pub fn seeds_text(&self) -> String {
        if self.seeds == [self.seed] {
            format!("seed {}", self.seed)
        } else {
            let s: Vec<String> = self.seeds.iter().map(|s| s.to_string()).collect();
            format!("pose seed {}, training seeds {}", self.seed, s.join(","))
        }
    }

    /// For a run that read units back: what building all its units took, per kind, the datasets
    /// of its networks included ([`crate::bench::cold_seconds`]) (empty
    /// when it built everything itself, whose cost the wall time already says).
    pub fn build_cost_text(&self) -> String {
        let total: f64 = self.build_s.iter().map(|(_, t)| t).sum();
        if self.units_reused == 0 || total <= 0.0 {
            return String::new();
        }
        let kinds: Vec<String> = self.build_s.iter().map(|(k, t)| format!("{k} {t:.0} s")).collect();
        format!(
            " {} of its {} cache units were read back, not rebuilt: building all of them, with the datasets of the \
             networks among them, took {total:.0} s ({}; units built side by side each count).",
            self.units_reused,
            self.units_reused + self.units_built,
            kinds.join(", ")
        )
    }

    /// A Markdown header block.
    pub fn markdown(&self) -> String {
        let stages: Vec<String> = self.stages.iter().map(|(s, t)| format!("{s} {t:.0} s")).collect();
        format!(
            "<!-- Generated by `{}`; do not edit by hand. -->\n\
             > Generated by `{}` at git commit `{}`, {}, config hash `{}` (full configuration in the .json), \
             {} on {} CPUs; wall time {:.0} s ({}).{}{}\n{}{}",
            self.command,
            self.command,
            self.git_commit,
            self.seeds_text(),
            self.config_hash,
            self.date,
            self.cpus,
            self.wall_time_s,
            stages.join(", "),
            self.build_cost_text(),
            if self.smoke {
                " **Smoke run (`--quick`): too little data for its verdicts to mean anything.**"
            } else {
                ""
            },
            self.rendered_text(),
            self.combined_text()
        )
    }

    /// A one-line comment header for CSV / TeX (`prefix` is `#` or `%`).
    pub fn comment(&self, prefix: &str) -> String {
        let mut s = format!(
            "{prefix} Generated by `{}` at git commit {}, {}, config hash {}, {}, wall time {:.0} s; do not edit by hand.\n",
            self.command,
            self.git_commit,
            self.seeds_text(),
            self.config_hash,
            self.date,
            self.wall_time_s
        );
        if let Some(r) = &self.rendered {
            s.push_str(&format!(
                "{prefix} Rendered again from the run's .json by `{}` at git commit {}, {}.\n",
                r.command, r.git_commit, r.date
            ));
        }
        s
    }
}

/// The command line headers name when the harness runs inside another program (the Python
/// package's `python -m c2f …`), instead of the process's own arguments.
static COMMAND: std::sync::RwLock<Option<String>> = std::sync::RwLock::new(None);

/// Names the command line of the runs that follow (see [`COMMAND`]).
pub fn set_command(command: &str) {
    *COMMAND.write().unwrap_or_else(|e| e.into_inner()) = Some(command.to_string());
}
