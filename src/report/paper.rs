//! The paper's reported numbers, read from the data files `assets/paper/table1.yaml` (Table I)
//! and `assets/paper/table2.yaml` (Table II), embedded at build time.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::error::{Error, Result};

/// One method of Table I: position (mm) and orientation (°) error as [mean, min, max].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReachRow {
    /// Method name, as in the paper.
    pub method: String,
    /// Position error [mean, min, max], mm.
    pub pos_mm: [f64; 3],
    /// Orientation error [mean, min, max], degrees.
    pub ori_deg: [f64; 3],
}

/// One method of Table II: % success per task.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImitationRow {
    /// Method name, as in the paper.
    pub method: String,
    /// % success per task name.
    pub success: BTreeMap<String, f64>,
}

impl ImitationRow {
    /// Mean % success over those of `tasks` the paper ran (NaN if none).
    pub fn average(&self, tasks: &[String]) -> f64 {
        let v: Vec<f64> = tasks.iter().filter_map(|t| self.success.get(t).copied()).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    }
}

/// A paper table: where it comes from, and its rows.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperTable<R> {
    /// The citation, for the report.
    pub source: String,
    /// The rows.
    pub rows: Vec<R>,
}

impl<R> PaperTable<R> {
    /// The row whose method is `name`.
    pub fn row(&self, name: &str) -> Option<&R>
    where
        R: Named,
    {
        self.rows.iter().find(|r| r.name() == name)
    }
}

/// A row with a method name.
pub trait Named {
    /// The method.
    fn name(&self) -> &str;
}

impl Named for ReachRow {
    fn name(&self) -> &str {
        &self.method
    }
}

impl Named for ImitationRow {
    fn name(&self) -> &str {
        &self.method
    }
}

fn parse<R: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<PaperTable<R>> {
    serde_yaml::from_str(text).map_err(|e| Error::Invalid(format!("{file}: {e}")))
}

/// Table I.
pub fn table1() -> Result<PaperTable<ReachRow>> {
    parse(include_str!("../../assets/paper/table1.yaml"), "assets/paper/table1.yaml")
}

/// Table II.
pub fn table2() -> Result<PaperTable<ImitationRow>> {
    parse(include_str!("../../assets/paper/table2.yaml"), "assets/paper/table2.yaml")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_tables_parse_with_every_method() {
        let t1 = table1().unwrap();
        assert_eq!(t1.rows.len(), 11);
        assert_eq!(t1.row("Filtering (Prior)").unwrap().pos_mm, [5.2, 1.9, 9.5]);
        let t2 = table2().unwrap();
        assert_eq!(t2.rows.len(), 4);
        let all: Vec<String> = crate::tasks::names();
        // The paper's averages (Table II): 35.6, 65.0, 44.4, 70.0.
        let avg: Vec<f64> = t2.rows.iter().map(|r| (r.average(&all) * 10.0).round() / 10.0).collect();
        assert_eq!(avg, vec![35.6, 65.0, 44.4, 70.0]);
        assert_eq!(t2.row("Filtering").unwrap().average(&["bottle".into(), "lid".into()]), 85.0);
    }
}
