//! The benchmarks that regenerate the paper's tables: the approach trajectory shared by both,
//! `bench reaching` (Table I) and the result files' provenance.

pub mod approach;
pub mod reaching;
pub mod report;
