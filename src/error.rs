//! The library's one error type: every failure a user can cause or meet, with the data needed to
//! say what went wrong and how to fix it. `anyhow` is used only in the command line layer.

use std::path::PathBuf;

/// Result alias used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in the harness.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene (or task) name that is not registered.
    #[error("unknown scene '{name}'; available: {}", available.join(", "))]
    UnknownScene {
        /// The name asked for.
        name: String,
        /// Every registered name.
        available: Vec<String>,
    },
    /// An imitation task name that is not registered.
    #[error("unknown task '{name}'; available: {}", available.join(", "))]
    UnknownTask {
        /// The name asked for.
        name: String,
        /// Every registered task name.
        available: Vec<String>,
    },
    /// MuJoCo refused a model file.
    #[error("MuJoCo could not load {}: {message}", path.display())]
    ModelLoad {
        /// The MJCF file.
        path: PathBuf,
        /// MuJoCo's own message.
        message: String,
    },
    /// A name the harness needs is missing from a model.
    #[error("model {model} has no {kind} named '{name}'")]
    MissingName {
        /// The model's name.
        model: String,
        /// "site", "joint", "body", ...
        kind: &'static str,
        /// The missing name.
        name: String,
    },
    /// The offscreen renderer could not start or render.
    #[error("offscreen rendering failed: {message}\n{hint}")]
    Render {
        /// What failed, with the source chain.
        message: String,
        /// How to fix it.
        hint: String,
    },
    /// A configuration file or value is wrong.
    #[error("configuration error in {source_name}: {message}")]
    Config {
        /// The file (or "defaults").
        source_name: String,
        /// What is wrong, naming the key (and line, where known).
        message: String,
    },
    /// A demonstration file is malformed (missing field, non-finite number, wrong rate, ...).
    #[error("demo file {source_name}: {message}")]
    Demo {
        /// The file.
        source_name: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// Bad user input (arguments, files) that is not configuration.
    #[error("{0}")]
    Invalid(String),
    /// A motion could not be executed (IK failed, joint limits, ...).
    #[error("motion failed: {0}")]
    Motion(String),
    /// A file operation failed (the OS error is part of the message, not a separate cause, so
    /// it is printed once).
    #[error("{op} {}: {error}", path.display())]
    Io {
        /// What was being done ("reading", "writing", ...).
        op: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS error.
        error: std::io::Error,
    },
    /// A tensor operation failed in candle.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

impl Error {
    /// Wraps an I/O error with the operation and file it concerns.
    pub fn io(op: &'static str, path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |error| Error::Io { op, path, error }
    }
}
