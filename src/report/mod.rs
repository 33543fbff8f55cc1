//! The result files, one writer for both benches: a bench's findings, rows and paper numbers
//! are described as data ([`Document`]: a main table, findings, sections, per-episode rows, the
//! full JSON) and written as `.md`, `.csv`, `.tex` and `.json` with their provenance (command,
//! git commit, seeds, configuration hash, wall time). The paper's tables are data files
//! (`assets/paper/table1.yaml`, `table2.yaml`, embedded at build time).
//!
//! Nothing here shapes a cache unit: editing a writer rebuilds no dataset, network or episode.

pub mod ablation;
pub mod combine;
mod document;
pub mod equivalence;
pub mod figure;
pub mod imitation;
pub mod paper;
pub mod provenance;
pub mod reaching;
pub mod readings;
mod rerender;
pub mod stats;
mod table;

pub use document::*;
pub use provenance::*;
pub use rerender::*;
pub use table::BenchReport;
