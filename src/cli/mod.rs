//! The `c2f` command line: subcommands over the library. The only layer that uses `anyhow`
//! and prints; library errors become one clear message and a non-zero exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::config::Config;

mod robot;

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
    },
    /// Check reachability of the task space, IK + servo accuracy, and straight-line tracking.
    CheckRobot {
        /// Random poses for the reachability and accuracy checks.
        #[arg(long, default_value_t = 100)]
        poses: usize,
        /// Seed of the random poses.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Print the effective configuration as YAML.
    Config,
}

/// Loads the configuration named by `--config`, or the defaults.
pub fn load_config(path: Option<&PathBuf>) -> crate::Result<Config> {
    match path {
        Some(p) => Config::from_yaml_file(p),
        None => Ok(Config::default()),
    }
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
        Command::Render { out, scene } => robot::render(&cfg, &scene, &out),
        Command::CheckRobot { poses, seed } => robot::check(&cfg, poses, seed),
        Command::Config => {
            print!("{}", cfg.to_yaml());
            Ok(())
        }
    }
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}
