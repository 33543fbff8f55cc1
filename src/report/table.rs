//! What every bench's result file shares, written once: [`BenchReport`] is the report-side
//! counterpart of the engine's [`crate::bench::engine::Bench`]. A table's report (Table I's mm and
//! degrees, Table II's % success) says what its scenes, seeds, rows and episodes are, how it
//! recomputes its rows and how it lays itself out; checking a file against itself and writing it
//! (at the end of a run, or again by `c2f report`) are this trait's, for every bench alike.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::Document;
use crate::error::{Error, Result};

/// A bench's result, as written to its `.json` and rendered into `.md`, `.csv`, `.tex`, `.png`.
pub trait BenchReport: Serialize + DeserializeOwned {
    /// "imitation result": how messages name the file.
    const WHAT: &'static str;
    /// The figure's alt text, when the `.md` links its figure under the main table.
    const FIGURE_LINK: Option<&'static str>;
    /// Its scenes (tasks or objects), in order.
    fn scenes(&self) -> &[String];
    /// Its training seeds.
    fn seeds(&self) -> &[u64];
    /// Test poses per scene.
    fn poses(&self) -> usize;
    /// Its rows' method names, in table order.
    fn row_names(&self) -> Vec<String>;
    /// Each episode's (scene, seed, method).
    fn cells(&self) -> Vec<(&str, u64, &str)>;
    /// The first stored summary that its episodes, recomputed, do not give: what and where.
    fn disagreement(&self) -> Option<String>;
    /// The document (tables, findings, sections) this commit lays the result out as.
    fn document(&self) -> Result<Document>;
    /// Draws the figure into `path` (STEM.png).
    fn figure(&self, path: &Path) -> Result<()>;

    /// Checks the file against itself before it is rendered: its episodes complete (every scene,
    /// seed and method holds [`BenchReport::poses`] episodes), and every row recomputed from them
    /// equal to the stored one. A file that fails is refused, not rendered.
    fn check(&self) -> Result<()> {
        let names = self.row_names();
        check_cells(Self::WHAT, self.scenes(), self.seeds(), &names, self.poses(), self.cells().into_iter())?;
        match self.disagreement() {
            None => Ok(()),
            Some(m) => Err(Error::Invalid(format!("{}: {m}; the file does not agree with itself", Self::WHAT))),
        }
    }

    /// Writes STEM.{md,csv,tex,json} (atomically) and the figure STEM.png into `out`; `stem` is
    /// e.g. `reaching`, `imitation-thorough` or `reaching-centre`.
    fn write(&self, out: &Path, stem: &str) -> Result<()> {
        let mut doc = self.document()?;
        doc.stem = stem.to_string();
        if let Some(alt) = Self::FIGURE_LINK {
            // The figure beside this file, not another stem's (a thorough run writes its own).
            doc.after_table = format!("\n![{alt}]({stem}.png)\n");
        }
        doc.write(out)?;
        self.figure(&out.join(format!("{stem}.png")))
    }
}

/// Checks that a result file's episodes are complete: every (scene, seed, method) cell holds
/// exactly `poses` episodes, and no episode names a scene, seed or method the file does not list.
/// `cells` yields each episode's (scene, seed, method). The error names the file's first
/// disagreement.
fn check_cells<'a>(
    what: &str,
    scenes: &[String],
    seeds: &[u64],
    methods: &[String],
    poses: usize,
    cells: impl Iterator<Item = (&'a str, u64, &'a str)>,
) -> Result<()> {
    use std::collections::BTreeMap;
    let bad = |m: String| Err(Error::Invalid(format!("{what}: {m}; the file does not agree with itself")));
    if poses == 0 || scenes.is_empty() || seeds.is_empty() || methods.is_empty() {
        return bad(format!(
            "it lists {} scenes, {} seeds, {} methods and {poses} poses each: nothing to report",
            scenes.len(),
            seeds.len(),
            methods.len()
        ));
    }
    let mut n: BTreeMap<(&str, u64, &str), usize> = BTreeMap::new();
    for (sc, se, m) in cells {
        if !scenes.iter().any(|s| s == sc) || !seeds.contains(&se) || !methods.iter().any(|x| x == m) {
            return bad(format!(
                "an episode of {sc}, seed {se}, {m} is not among the listed scenes, seeds and methods"
            ));
        }
        *n.entry((sc, se, m)).or_default() += 1;
    }
    for sc in scenes {
        for &se in seeds {
            for m in methods {
                let k = n.get(&(sc.as_str(), se, m.as_str())).copied().unwrap_or(0);
                if k != poses {
                    return bad(format!("{sc}, seed {se}, {m} has {k} episodes, not the {poses} poses it claims"));
                }
            }
        }
    }
    Ok(())
}
