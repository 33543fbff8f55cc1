//! The benchmarks that regenerate the paper's tables: the approach trajectory shared by both,
//! `bench reaching` (Table I), `bench imitation` (Table II), its figure, and the result files'
//! provenance.

pub mod approach;
pub mod figure;
pub mod imitation;
pub mod reaching;
pub mod report;
