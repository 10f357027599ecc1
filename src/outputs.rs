//! What the tool owns in a results folder, recorded in `outputs.json`: the
//! files its report wrote beside the rows (summary, table, each figure),
//! the digest of the rows they were made from, whether the report ran to
//! its end, and where included rows came from. `--rerun` deletes only
//! what is owned, a report deletes only the figures of the report before
//! it, and `table` rebuilds a report that is missing, cut off or older
//! than its rows; a user's own files in the folder are never touched.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::provenance::Provenance;
use crate::sweep::{self, EPISODES, MANIFEST};
use crate::util::{write_atomic, Fnv1a};

pub const OUTPUTS: &str = "outputs.json";

/// The report files every folder has, besides its figures.
pub const SUMMARY: &str = "summary.csv";
pub const TABLE: &str = "table.md";
pub const PLOTS: &str = "plots";

/// A folder's record of its report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// FNV-1a of `episodes.csv` as the report read it (hex).
    pub rows: String,
    /// False from the report's first file to its last: a report that was
    /// interrupted stays marked unfinished.
    pub complete: bool,
    /// The report's files, relative to the folder, `/`-separated.
    pub files: BTreeSet<String>,
    /// The folders whose rows the report shows beside the sweep's own.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub included: Vec<IncludedSource>,
}

/// Where included rows came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IncludedSource {
    /// The folder as it was given to `--include`.
    pub folder: String,
    /// The rows it lent, by planner.
    pub planners: BTreeMap<String, usize>,
    /// The commits of the runs that made them (its `wall.json`), if recorded.
    pub commits: Vec<String>,
    /// Fingerprints of the planner files that made them (its `sweep.json`), if recorded.
    pub planner_configs: BTreeMap<String, String>,
}

impl IncludedSource {
    /// The record of what a folder lent, with its runs and planner files.
    pub fn of(lent: &sweep::Lent) -> anyhow::Result<Self> {
        let dir = lent.dir.as_path();
        let mut commits: Vec<String> = Vec::new();
        for run in Provenance::read(dir)?.runs {
            if !commits.contains(&run.commit) {
                commits.push(run.commit);
            }
        }
        let planner_configs = sweep::read_manifest(dir)?
            .map(|m| m.planner_configs)
            .unwrap_or_default();
        Ok(Self {
            folder: dir.display().to_string(),
            planners: lent.planners.clone(),
            commits,
            planner_configs,
        })
    }
}

/// How a folder's report stands against its rows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReportState {
    Current,
    /// Why it must be rebuilt, in words.
    Outdated(String),
}

/// Reads `dir/outputs.json`, if there is one; a damaged one is named.
pub fn read(dir: &Path) -> anyhow::Result<Option<Outputs>> {
    let path = dir.join(OUTPUTS);
    if !path.exists() {
        return Ok(None);
    }
    let text =
        fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    parse(&text, &path).map(Some)
}

/// Parses the text of an `outputs.json`; `path` names it in errors. A
/// listed file must lie inside the folder: the record says what
/// `--rerun` may delete.
pub fn parse(text: &str, path: &Path) -> anyhow::Result<Outputs> {
    let damaged = || {
        format!(
            "{} is damaged; delete it and the next `table` rebuilds the report",
            path.display()
        )
    };
    let outputs: Outputs = serde_json::from_str(text).with_context(damaged)?;
    let outside = |f: &String| {
        f.is_empty()
            || Path::new(f)
                .components()
                .any(|c| !matches!(c, std::path::Component::Normal(_)))
    };
    if let Some(f) = outputs.files.iter().find(|f| outside(f)) {
        anyhow::bail!(
            "{}: it lists `{f}`, which is not a file inside the folder",
            damaged()
        );
    }
    Ok(outputs)
}

/// FNV-1a of `dir/episodes.csv` (hex); of nothing when there is none.
pub fn rows_digest(dir: &Path) -> anyhow::Result<String> {
    let path = dir.join(EPISODES);
    let bytes = if path.exists() {
        fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?
    } else {
        Vec::new()
    };
    let mut h = Fnv1a::default();
    h.write(&bytes);
    Ok(h.hex())
}

/// Whether `dir`'s report was made, to its end, from the rows it holds
/// now, and every file of it is still there.
pub fn state(dir: &Path) -> anyhow::Result<ReportState> {
    let outdated = |why: &str| Ok(ReportState::Outdated(why.to_string()));
    let Some(outputs) = read(dir)? else {
        return outdated("no record of a report (outputs.json)");
    };
    if !outputs.complete {
        return outdated("its report was interrupted");
    }
    if outputs.rows != rows_digest(dir)? {
        return outdated("its report is older than its rows");
    }
    match outputs.files.iter().find(|f| !dir.join(f).exists()) {
        Some(missing) => outdated(&format!("{missing} of its report is missing")),
        None => Ok(ReportState::Current),
    }
}

/// Starts a report in `dir`: deletes the files of the report before (none
/// of which a user made) and records this one as unfinished, until
/// [`finish`] lists what it wrote.
pub fn begin(dir: &Path) -> anyhow::Result<()> {
    let previous = read(dir)?.unwrap_or_default();
    remove_files(dir, &previous.files)?;
    write(
        dir,
        &Outputs {
            rows: previous.rows,
            complete: false,
            files: BTreeSet::new(),
            included: previous.included,
        },
    )
}

/// Ends a report in `dir` that wrote `files` (paths inside `dir`) from
/// its rows as they are now, with rows included from `included`.
pub fn finish(dir: &Path, files: &[PathBuf], included: Vec<IncludedSource>) -> anyhow::Result<()> {
    let files = files
        .iter()
        .map(|f| {
            let within = f.strip_prefix(dir).unwrap_or(f);
            within
                .iter()
                .map(|c| c.to_string_lossy())
                .collect::<Vec<_>>()
                .join("/")
        })
        .collect();
    write(
        dir,
        &Outputs {
            rows: rows_digest(dir)?,
            complete: true,
            files,
            included,
        },
    )
}

fn write(dir: &Path, outputs: &Outputs) -> anyhow::Result<()> {
    write_atomic(
        &dir.join(OUTPUTS),
        serde_json::to_string_pretty(outputs)?.as_bytes(),
    )
}

/// Deletes everything the tool wrote into `dir` (rows, manifest, run
/// record, report, figures) and nothing else; `plots/` goes too if that
/// leaves it empty. A folder from before `outputs.json` is cleared by the
/// names its report writes. Returns how many files went.
pub fn remove_owned(dir: &Path) -> anyhow::Result<usize> {
    let mut owned: BTreeSet<String> = [MANIFEST, EPISODES, Provenance::FILE, SUMMARY, TABLE]
        .iter()
        .map(|f| f.to_string())
        .collect();
    match read(dir)? {
        Some(outputs) => owned.extend(outputs.files),
        None => owned.extend(figures_by_name(&dir.join(PLOTS))?),
    }
    owned.insert(OUTPUTS.to_string());
    let removed = remove_files(dir, &owned)?;
    let plots = dir.join(PLOTS);
    if plots.is_dir() && fs::read_dir(&plots)?.next().is_none() {
        fs::remove_dir(&plots).with_context(|| format!("cannot delete {}", plots.display()))?;
    }
    Ok(removed)
}

/// The figures in `plots` that a report of any kind names so (charts,
/// `trajectory_*`, `episode_*`), as paths inside the folder.
fn figures_by_name(plots: &Path) -> anyhow::Result<Vec<String>> {
    const CHARTS: [&str; 6] = [
        "coverage",
        "runtime",
        "reward",
        "failure",
        "completion_time",
        "compute",
    ];
    if !plots.is_dir() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for entry in fs::read_dir(plots).with_context(|| format!("cannot read {}", plots.display()))? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        let Some((stem, extension)) = name.rsplit_once('.') else {
            continue;
        };
        let figure = matches!(extension, "png" | "svg")
            && (CHARTS.contains(&stem) || stem.starts_with("trajectory_"));
        let animation = extension == "gif" && stem.starts_with("episode_");
        if figure || animation {
            out.push(format!("{PLOTS}/{name}"));
        }
    }
    Ok(out)
}

fn remove_files(dir: &Path, files: &BTreeSet<String>) -> anyhow::Result<usize> {
    let mut removed = 0;
    for f in files {
        let path = dir.join(f);
        if path.is_file() {
            fs::remove_file(&path).with_context(|| format!("cannot delete {}", path.display()))?;
            removed += 1;
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_tools_files_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        fs::create_dir_all(d.join(PLOTS)).unwrap();
        for f in [
            "sweep.json",
            "episodes.csv",
            "table.md",
            "notes.txt",
            "plots/coverage.png",
            "plots/thesis_fig.png",
            "plots/trajectory_greedy_n1_map0.svg",
        ] {
            fs::write(d.join(f), "x").unwrap();
        }
        // A folder from before outputs.json: by the names a report writes.
        assert_eq!(remove_owned(d).unwrap(), 5);
        assert!(d.join("notes.txt").exists() && d.join("plots/thesis_fig.png").exists());
        // With a record: what it lists, and plots/ goes once empty.
        fs::remove_file(d.join("plots/thesis_fig.png")).unwrap();
        fs::write(d.join("plots/reward.png"), "x").unwrap();
        finish(d, &[d.join("plots/reward.png")], Vec::new()).unwrap();
        assert_eq!(state(d).unwrap(), ReportState::Current);
        fs::write(d.join(EPISODES), "changed").unwrap();
        assert!(matches!(state(d).unwrap(), ReportState::Outdated(why) if why.contains("older")));
        assert_eq!(remove_owned(d).unwrap(), 3);
        assert!(!d.join(PLOTS).exists() && d.join("notes.txt").exists());
    }

    #[test]
    fn a_record_listing_files_outside_the_folder_is_refused() {
        let path = Path::new("r/outputs.json");
        for bad in ["../thesis.tex", "/etc/passwd", "plots/../../x", ""] {
            let text = format!(r#"{{"rows": "", "complete": true, "files": ["{bad}"]}}"#);
            let e = parse(&text, path).unwrap_err().to_string();
            assert!(
                e.contains("r/outputs.json") && e.contains("not a file inside"),
                "{bad}: {e}"
            );
        }
        let ok = r#"{"rows": "", "complete": true, "files": ["plots/a..b.png"]}"#;
        assert!(parse(ok, path).is_ok());
    }

    #[test]
    fn an_interrupted_report_is_outdated_and_its_predecessors_files_are_gone() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        fs::create_dir_all(d.join(PLOTS)).unwrap();
        fs::write(d.join("plots/old.png"), "x").unwrap();
        fs::write(d.join("plots/mine.png"), "x").unwrap();
        finish(d, &[d.join("plots/old.png")], Vec::new()).unwrap();
        begin(d).unwrap();
        assert!(!d.join("plots/old.png").exists() && d.join("plots/mine.png").exists());
        assert!(
            matches!(state(d).unwrap(), ReportState::Outdated(why) if why.contains("interrupted"))
        );
    }
}
