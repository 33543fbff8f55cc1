//! The `c2f` command line: subcommands over the library. The only layer that uses `anyhow`
//! and prints; library errors become one clear message and a non-zero exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::config::Config;

mod bench;
mod learn;
mod robot;
mod tasks;
mod watchdog;

/// Coarse-to-fine imitation learning (Johns, ICRA 2021) reproduced in MuJoCo.
#[derive(Debug, Parser)]
#[command(name = "c2f", version, about, long_about = None)]
pub struct Cli {
    /// YAML file overriding the default configuration (see `c2f config`); unknown keys are errors.
    #[arg(long, global = true, value_name = "FILE.yaml")]
    pub config: Option<PathBuf>,
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print every scene name, one per line.
    List,
    /// Render the wrist camera (wrist.png) and a third-person view (scene.png) of a scene.
    Render {
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Scene name (see `c2f list`).
        #[arg(long, default_value = "arm")]
        scene: String,
        /// A user's own reaching object (MJCF, see README): writes its wrist view from the start
        /// height and at its artificial bottleneck, and a third-person view, before any run.
        #[arg(long, value_name = "FILE.xml", conflicts_with = "scene")]
        object: Option<PathBuf>,
        /// Cache directory whose `objects/` holds the object's generated wrapper scene (default:
        /// `$C2F_CACHE`, else the build checkout's `cache/`), as for `bench reaching --object`.
        #[arg(long, requires = "object")]
        cache: Option<PathBuf>,
    },
    /// Check reachability of the task space, IK + servo accuracy, and straight-line tracking.
    CheckRobot {
        /// Random poses for the reachability and accuracy checks.
        #[arg(long, default_value_t = 100, value_parser = poses_count)]
        poses: usize,
        /// Seed of the random poses.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Print the effective configuration as YAML.
    Config,
    /// Run each task's scripted demonstrator at the training pose and write its demo file.
    RecordDemo {
        /// Comma-separated task names, or `all`.
        #[arg(long, default_value = "all")]
        tasks: String,
        /// Output directory (default: assets/demos).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The first axiom: replay each task's demo from the true bottleneck on seeded object poses;
    /// prints `TASK: k/n` and fails if any task has fewer than 19 of 20 (n − n/20) successes.
    Oracle {
        /// Comma-separated task names, or `all`.
        #[arg(long, default_value = "all")]
        tasks: String,
        /// Object poses per task.
        #[arg(long, default_value_t = 20, value_parser = poses_count)]
        poses: usize,
        /// Seed of the object poses.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Directory of the demo files (default: assets/demos).
        #[arg(long)]
        demos: Option<PathBuf>,
        /// Print every episode's outcome and the time per episode.
        #[arg(long, short)]
        verbose: bool,
    },
    /// Regenerate results/tasks.md and results/tasks/*.png (images, oracle and null checks).
    TasksReport {
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Object poses per task.
        #[arg(long, default_value_t = 20, value_parser = poses_count)]
        poses: usize,
        /// Seed of the object poses.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Regenerate one of the paper's tables in simulation.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Write a table from a cache that `bench ... --shard i/n` runs filled (every unit must be
    /// there; nothing is trained or rerun). Takes the same options as the bench, minus --shard.
    #[command(subcommand)]
    Merge(MergeCommand),
    /// Write a finished run's files (.md, .csv, .tex, .png, .json) again from its .json, with this
    /// commit's layout: nothing is simulated or trained; the header says both commits.
    Report {
        /// A result's JSON (e.g. results/imitation.json).
        #[arg(value_name = "RESULT.json")]
        json: PathBuf,
        /// Output directory (default: the JSON's own; the files keep its stem).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Do two Table I runs measure the same errors? Paired two one-sided tests per method
    /// (episodes matched by object, seed, pose and method) → OUT/STEM.md and .json.
    Equivalence {
        /// The old run's JSON (e.g. results/reaching-thorough.json).
        #[arg(value_name = "OLD.json")]
        old: PathBuf,
        /// The new run's JSON.
        #[arg(value_name = "NEW.json")]
        new: PathBuf,
        /// Margin on the position error, mm.
        #[arg(long, default_value_t = 1.0)]
        margin_mm: f64,
        /// Margin on the yaw error, degrees.
        #[arg(long, default_value_t = 1.0)]
        margin_deg: f64,
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// File stem of the report.
        #[arg(long, default_value = "equivalence")]
        stem: String,
    },
    /// Runs of one ablation over other training seeds, objects or levels (each with its own cache, e.g. on
    /// another machine) made into the report one run over all of them would write, from their
    /// .json: nothing is simulated or trained → OUT/ablations.{md,csv,json,png}.
    Combine {
        /// Two or more `bench ablation` results (ablations.json).
        #[arg(value_name = "ABLATIONS.json", required = true, num_args = 2..)]
        inputs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// The findings of two runs of the same bench side by side (e.g. Table I under
    /// `--pose-range inside` and `centre`) → OUT/STEM.md, .csv and .json.
    Readings {
        /// The first run's JSON (e.g. results/reaching.json).
        #[arg(value_name = "A.json")]
        a: PathBuf,
        /// The second run's JSON (e.g. results/reaching-centre.json).
        #[arg(value_name = "B.json")]
        b: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// File stem of the comparison.
        #[arg(long, default_value = "readings")]
        stem: String,
    },
    /// Collect the self-supervised datasets D (for f) and E (for g) of a scene (cached).
    Collect {
        /// Scene name: a reaching object (see `c2f list`).
        #[arg(long)]
        scene: String,
        /// Which datasets: d, e or both.
        #[arg(long, default_value = "both")]
        kind: String,
        #[command(flatten)]
        common: LearnArgs,
    },
    /// Train f on D and g on E for a scene (datasets and networks are cached).
    Train {
        /// Scene name: a reaching object (see `c2f list`).
        #[arg(long)]
        scene: String,
        /// Which networks: f (on D), g (on E) or both.
        #[arg(long, default_value = "both")]
        net: String,
        #[command(flatten)]
        common: LearnArgs,
    },
}

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Table I: the eleven bottleneck estimators on the seven reaching objects.
    Reaching(bench::ReachingArgs),
    /// Table II: the full method on the eight tasks (the project's main job).
    Imitation(bench::ImitationArgs),
    /// One factor at a time on the reaching objects (D size, schedule, budget, width, jitter, K,
    /// E size, input, D's start sampling, realism): results/ablations.{md,csv,json,png}.
    Ablation(bench::AblationArgs),
}

/// The benches a sharded run can be merged for (an ablation runs in one process).
#[derive(Debug, Subcommand)]
pub enum MergeCommand {
    /// Table I from the shards' units.
    Reaching(bench::ReachingArgs),
    /// Table II from the shards' units.
    Imitation(bench::ImitationArgs),
}

/// Most test poses per scene a command takes: past it a run is a typo, not an experiment.
pub const MAX_POSES: usize = 10_000;

/// Most trajectories per dataset (the configuration's own bound, `collect.trajectories_d`).
pub const MAX_TRAJECTORIES: usize = 100_000;

/// A whole number within `1..=max` for the flag that counts `what`.
fn count(s: &str, max: usize, what: &str) -> Result<usize, String> {
    let n: u64 = s.trim().parse().map_err(|_| format!("'{s}' is not a whole number of {what}"))?;
    if n == 0 {
        return Err(format!("at least 1 {what} is needed"));
    }
    if n > max as u64 {
        return Err(format!("{n} {what} is above the limit of {max}; a run that size is almost surely a typo"));
    }
    Ok(n as usize)
}

/// `--poses`: 1 to [`MAX_POSES`].
pub fn poses_count(s: &str) -> Result<usize, String> {
    count(s, MAX_POSES, "poses")
}

/// `--trajectories`: 1 to [`MAX_TRAJECTORIES`].
pub fn trajectories_count(s: &str) -> Result<usize, String> {
    count(s, MAX_TRAJECTORIES, "trajectories")
}

/// Options shared by the learning commands.
#[derive(Debug, clap::Args)]
pub struct LearnArgs {
    /// Seed of trajectories, bottlenecks, test poses, initialisation and dropout (with --seeds:
    /// of the bottlenecks and test poses only).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Training seeds: a count N (seeds S … S+N−1 for --seed S) or a list (0,3,7; `2,` is seed 2
    /// alone); each seed collects its own datasets and trains its own networks (default: just
    /// --seed).
    #[arg(long, value_name = "N|LIST")]
    pub seeds: Option<String>,
    /// Trajectories per dataset (overrides collect.trajectories_d and _e; at most 100000).
    #[arg(long, value_parser = trajectories_count)]
    pub trajectories: Option<usize>,
    /// Smoke-run preset: at most 8 trajectories per dataset and 4 epochs (`bench`: also at most 2
    /// reaching / 3 imitation poses).
    #[arg(long)]
    pub quick: bool,
    /// Cache directory for datasets and networks (default: $C2F_CACHE when set and not empty, else
    /// `cache/` in the checkout this binary was built from, wherever it is run).
    #[arg(long)]
    pub cache: Option<PathBuf>,
}

impl LearnArgs {
    /// Applies the options to a configuration; returns the cache directory.
    pub fn apply(&self, cfg: &mut Config) -> anyhow::Result<PathBuf> {
        if let Some(n) = self.trajectories {
            cfg.collect.trajectories_d = n;
            cfg.collect.trajectories_e = n;
        }
        // After --trajectories, so the smoke preset's cap holds whatever was asked.
        if self.quick {
            learn::quick(cfg);
        }
        Ok(self.cache.clone().unwrap_or_else(crate::cache::default_dir))
    }

    /// The training seeds (`--seeds`, else just `--seed`).
    pub fn seeds(&self) -> crate::Result<crate::bench::plan::Seeds> {
        match &self.seeds {
            Some(s) => crate::bench::plan::Seeds::parse(s, self.seed),
            None => Ok(crate::bench::plan::Seeds::one(self.seed)),
        }
    }
}

fn kinds(s: &str, d: &str, e: &str) -> anyhow::Result<Vec<crate::learn::dataset::Kind>> {
    use crate::learn::dataset::Kind;
    match s.to_ascii_lowercase().as_str() {
        x if x == d => Ok(vec![Kind::D]),
        x if x == e => Ok(vec![Kind::E]),
        "both" => Ok(vec![Kind::D, Kind::E]),
        other => anyhow::bail!("unknown choice '{other}'; use {d}, {e} or both"),
    }
}

/// Loads the configuration named by `--config`, or the defaults.
pub fn load_config(path: Option<&PathBuf>) -> crate::Result<Config> {
    match path {
        Some(p) => Config::from_yaml_file(p),
        None => Ok(Config::default()),
    }
}

/// The command line as clap parses it, with the options a subcommand refuses hidden from its
/// help (`merge` takes a bench's options but never `--shard`).
pub fn command() -> clap::Command {
    use clap::CommandFactory;
    Cli::command().mut_subcommand("merge", |m| {
        ["reaching", "imitation"].iter().fold(m, |m, b| m.mut_subcommand(*b, |c| c.mut_arg("shard", |a| a.hide(true))))
    })
}

/// Parses the process's arguments with [`command`].
fn parse() -> Result<Cli, clap::Error> {
    use clap::FromArgMatches;
    Cli::from_arg_matches(&command().try_get_matches()?)
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let cfg = load_config(cli.config.as_ref())?;
    match cli.command {
        Command::List => {
            for name in crate::sim::scene::list()? {
                println!("{name}");
            }
            Ok(())
        }
        Command::Render { out, object: Some(file), cache, .. } => {
            let cache = cache.unwrap_or_else(crate::cache::default_dir);
            crate::cache::ensure_writable(&cache)?;
            robot::render_object(&cfg, &file, &out, &cache.join("objects"))
        }
        Command::Render { out, scene, .. } if crate::tasks::find(&scene).is_ok() => {
            tasks::render_task(&cfg, &scene, &out)
        }
        Command::Render { out, scene, .. } => robot::render(&cfg, &scene, &out),
        Command::CheckRobot { poses, seed } => robot::check(&cfg, poses, seed),
        Command::RecordDemo { tasks, out } => tasks::record_demo(&cfg, &tasks, out.as_deref()),
        Command::Oracle { tasks, poses, seed, demos, verbose } => {
            tasks::oracle(&cfg, &tasks::OracleArgs { tasks, poses, seed, demos, verbose, min_success: None })
        }
        Command::TasksReport { out, poses, seed } => tasks::report(&cfg, &out, poses, seed),
        Command::Bench(BenchCommand::Reaching(args)) => bench::reaching(cfg, &args, false),
        Command::Bench(BenchCommand::Imitation(args)) => bench::imitation(cfg, &args, false),
        Command::Merge(MergeCommand::Reaching(args)) => bench::reaching(cfg, &args, true),
        Command::Merge(MergeCommand::Imitation(args)) => bench::imitation(cfg, &args, true),
        Command::Bench(BenchCommand::Ablation(args)) => bench::ablation(cfg, &args),
        Command::Report { json, out } => {
            let out = out.unwrap_or_else(|| json.parent().map(PathBuf::from).unwrap_or_default());
            let rendered = crate::report::Rendered {
                command: crate::report::command_line(),
                git_commit: crate::report::git_commit(),
                date: crate::report::utc_now(),
            };
            let (kind, stem) = crate::report::rerender(&json, &out, rendered)?;
            eprintln!("rendered {kind:?} result {} → {}/{stem}.*", json.display(), out.display());
            Ok(())
        }
        Command::Combine { inputs, out } => {
            let r = crate::report::combine::ablations(&inputs)?;
            crate::report::ablation::write(&r, &out, "ablations")?;
            let seeds: Vec<String> = r.seeds.iter().map(|s| s.to_string()).collect();
            eprintln!(
                "combined {} runs (training seeds {}) → {}/ablations.{{md,csv,json,png}}",
                inputs.len(),
                seeds.join(","),
                out.display()
            );
            Ok(())
        }
        Command::Equivalence { old, new, margin_mm, margin_deg, out, stem } => {
            let margins = crate::report::equivalence::Margins { mm: margin_mm, deg: margin_deg };
            let eq = crate::report::equivalence::compare(&old, &new, margins)?;
            eq.write(&out, &stem)?;
            for t in eq.tests.iter().filter(|t| t.method == "all methods") {
                eprintln!(
                    "{}: {:+.2} [{:+.2}, {:+.2}] over {} pairs: {}",
                    t.metric,
                    t.difference,
                    t.interval.0,
                    t.interval.1,
                    t.pairs,
                    if t.equivalent { "equivalent" } else { "not shown equivalent" }
                );
            }
            eprintln!("wrote {}/{stem}.md, .csv and .json", out.display());
            Ok(())
        }
        Command::Readings { a, b, out, stem } => {
            let r = crate::report::readings::compare(&a, &b)?;
            r.write(&out, &stem)?;
            eprintln!("wrote {}/{stem}.md, .csv and .json", out.display());
            Ok(())
        }
        Command::Collect { scene, kind, common } => {
            let mut cfg = cfg;
            let cache = crate::cache::Cache::new(common.apply(&mut cfg)?).with_notify(Box::new(|m| eprintln!("{m}")));
            learn::collect(&cfg, &scene, &kinds(&kind, "d", "e")?, common.seed, &cache)
        }
        Command::Train { scene, net, common } => {
            let mut cfg = cfg;
            let cache = crate::cache::Cache::new(common.apply(&mut cfg)?).with_notify(Box::new(|m| eprintln!("{m}")));
            learn::train(&cfg, &scene, &kinds(&net, "f", "g")?, common.seed, &cache)
        }
        Command::Config => {
            print!("{}", cfg.to_yaml());
            Ok(())
        }
    }
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    if run_args(None) == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// Ends the process now with `code`, while a run's threads may still be rendering and stepping:
/// the stall watchdog's stop, and Ctrl-C in a run from Python. Not `std::process::exit`, whose
/// atexit handlers (Mesa's, MuJoCo's) tear down under those threads and corrupted the heap
/// (glibc abort or SIGSEGV, not `code`). Nothing needs flushing: cached units are atomic on disk
/// and stderr is unbuffered (a caller with buffered streams of its own flushes them first).
pub fn exit_now(code: i32) -> ! {
    // SAFETY: `_exit` takes no pointers and does not return; no Rust state is used after it.
    unsafe { libc::_exit(code) }
}

/// Runs a command line (`args` without the program name; `None`: the process's own) and
/// returns the exit status, after printing any error: the binary's `main`, and `python -m c2f`.
pub fn run_args(args: Option<Vec<String>>) -> i32 {
    use clap::FromArgMatches;
    let parsed = match args {
        None => parse(),
        Some(a) => command()
            .try_get_matches_from(std::iter::once("c2f".to_string()).chain(a))
            .and_then(|m| Cli::from_arg_matches(&m)),
    };
    // Bad arguments exit with 1 like every other bad input (clap would use 2); help and version 0.
    let cli = match parsed {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return i32::from(e.use_stderr());
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            1
        }
    }
}
