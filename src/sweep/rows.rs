//! The rows of a sweep folder, `episodes.csv`: reading them (a row cut
//! off by a crash left out, or repaired by the writer), the rows of
//! included folders, comparing and writing rows, and their canonical order.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use super::{Job, SweepManifest, EPISODES};
use crate::episode::{EpisodeRecord, LATER_FIELDS, WALL_TIME_FIELDS};
use crate::util::write_atomic;

/// Reads the rows of `episodes.csv`. A last row cut off by a crash (no
/// final newline) is left out; the folder's writer repairs the file
/// ([`run`]). Two rows of one episode are refused, naming both.
pub fn read_episodes(dir: &Path) -> anyhow::Result<Vec<EpisodeRecord>> {
    let path = dir.join(EPISODES);
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text =
        fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_episodes(&text, &path)
}

/// The rows of `dir/episodes.csv`, made elsewhere (by `wtln.evaluate` in
/// Python, or another sweep), checked to be this sweep's episodes for
/// other planners: every row on one of its maps (the same map hash as
/// its own rows there), every planner there on all of its maps once, and
/// no planner the sweep runs itself.
pub fn included_rows(
    dir: &Path,
    manifest: &SweepManifest,
    own: &[EpisodeRecord],
) -> anyhow::Result<Vec<EpisodeRecord>> {
    let path = dir.join(EPISODES);
    if !path.is_file() {
        bail!("--include {}: no {EPISODES} there", dir.display());
    }
    let rows = read_episodes(dir)?;
    // A team's map hash covers its starts: maps are told apart by team size too.
    let maps: BTreeMap<(usize, usize, usize), &str> = own
        .iter()
        .map(|r| ((r.robots, r.obstacles, r.map), r.map_hash.as_str()))
        .collect();
    let mut per_planner: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &rows {
        let at = format!("{}: {}", path.display(), Job::of(r));
        if manifest.planners.contains(&r.planner) {
            bail!(
                "{at}: `{}` is a planner of this sweep; give the included rows another name",
                r.planner
            );
        }
        match maps.get(&(r.robots, r.obstacles, r.map)) {
            None => bail!(
                "{at}: not one of this sweep's maps ({} maps of counts {:?}, teams of {:?})",
                manifest.maps,
                manifest.obstacle_counts,
                manifest.robots
            ),
            Some(hash) if *hash != r.map_hash => bail!(
                "{at}: map hash {} where this sweep's map has {hash}: made on other maps (another scenario or map seed?)",
                r.map_hash
            ),
            Some(_) => *per_planner.entry(&r.planner).or_default() += 1,
        }
    }
    for (planner, count) in per_planner {
        if count != maps.len() {
            bail!(
                "{}: planner {planner} has {count} rows for this sweep's {} episodes per planner; include complete runs only",
                path.display(),
                maps.len()
            );
        }
    }
    Ok(rows)
}

/// The sweep's rows with those of the `included` folders beside them
/// ([`included_rows`], each checked against the sweep), the manifest to
/// report them by (the sweep's, with the included planners as rows), and
/// the rows each folder lent, by planner. Rows are counted once: a folder
/// given twice, or an episode that two folders hold, is refused.
pub fn with_included(
    manifest: &SweepManifest,
    mut records: Vec<EpisodeRecord>,
    included: &[PathBuf],
) -> anyhow::Result<(SweepManifest, Vec<EpisodeRecord>, Vec<Lent>)> {
    let mut report = manifest.clone();
    let mut lent = Vec::new();
    let mut folders: HashMap<PathBuf, &Path> = HashMap::new();
    let mut lenders: HashMap<Job, &Path> = HashMap::new();
    for dir in included {
        let same = fs::canonicalize(dir).unwrap_or_else(|_| dir.clone());
        if let Some(first) = folders.insert(same, dir) {
            bail!(
                "--include names {} twice ({} and {}): each folder's rows count once",
                dir.display(),
                first.display(),
                dir.display()
            );
        }
        let rows = included_rows(dir, manifest, &records)?;
        let mut planners: BTreeMap<String, usize> = BTreeMap::new();
        for r in &rows {
            let job = Job::of(r);
            if let Some(other) = lenders.insert(job.clone(), dir) {
                bail!(
                    "episode {job} is in both {} and {}: include one of them (a copy of a folder counts its rows twice)",
                    other.join(EPISODES).display(),
                    dir.join(EPISODES).display()
                );
            }
            *planners.entry(r.planner.clone()).or_default() += 1;
            if !report.planners.contains(&r.planner) {
                report.planners.push(r.planner.clone());
            }
        }
        lent.push(Lent {
            dir: dir.clone(),
            planners,
        });
        records.extend(rows);
    }
    Ok((report, records, lent))
}

/// The rows one included folder lent a report, by planner.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lent {
    pub dir: PathBuf,
    pub planners: BTreeMap<String, usize>,
}

/// The text of `episodes.csv` up to its last complete row.
fn complete_rows(text: &str) -> &str {
    &text[..text.rfind('\n').map_or(0, |i| i + 1)]
}

/// Parses the text of an `episodes.csv`; `path` names it in errors. A
/// last row without its newline (cut off by a crash) is left out.
pub fn parse_episodes(text: &str, path: &Path) -> anyhow::Result<Vec<EpisodeRecord>> {
    let mut reader = csv::Reader::from_reader(complete_rows(text).as_bytes());
    let mut first_line: HashMap<Job, u64> = HashMap::new();
    let mut records = Vec::new();
    for (i, row) in reader.deserialize::<EpisodeRecord>().enumerate() {
        // Line 1 is the header.
        let line = i as u64 + 2;
        let record = row.with_context(|| format!("{}: row {line} is malformed", path.display()))?;
        if let Some(earlier) = first_line.insert(Job::of(&record), line) {
            bail!(
                "{}: rows {earlier} and {line} are the same episode ({}); \
                 a folder holds each episode once (two processes wrote into it?): \
                 delete one of the rows, or rerun the sweep with --rerun",
                path.display(),
                Job::of(&record)
            );
        }
        records.push(record);
    }
    Ok(records)
}

/// The bytes of a last row of `dir/episodes.csv` cut off by a crash (no
/// final newline), which readers leave out; `None` when it ends whole.
pub fn cut_off_bytes(dir: &Path) -> anyhow::Result<Option<usize>> {
    let path = dir.join(EPISODES);
    if !path.exists() {
        return Ok(None);
    }
    let text =
        fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let cut = text.len() - complete_rows(&text).len();
    Ok((cut > 0).then_some(cut))
}

/// Drops a last row cut off by a crash (no final newline) from the file,
/// so that rows appended next start on a line of their own. Only the
/// folder's writer calls it.
pub(super) fn repair_cut_row(path: &Path) -> anyhow::Result<()> {
    let Ok(text) = fs::read_to_string(path) else {
        return Ok(());
    };
    let complete = complete_rows(&text);
    if complete.len() != text.len() {
        write_atomic(path, complete.as_bytes())?;
    }
    Ok(())
}

/// The fields that differ between two rows of one episode, runtime
/// columns aside (and columns the stored row predates), compared as
/// written in `episodes.csv`.
pub fn differing_fields(
    stored: &EpisodeRecord,
    other: &EpisodeRecord,
) -> anyhow::Result<Vec<FieldMismatch>> {
    Ok(csv_fields(stored)?
        .into_iter()
        .zip(csv_fields(other)?)
        .filter(|((field, _), _)| !WALL_TIME_FIELDS.contains(&field.as_str()))
        .filter(|((field, a), _)| !(a.is_empty() && LATER_FIELDS.contains(&field.as_str())))
        .filter(|((_, a), (_, b))| a != b)
        .map(|((field, stored), (_, rerun))| FieldMismatch {
            field,
            stored,
            rerun,
        })
        .collect())
}

/// A field whose value differs between two rows of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldMismatch {
    pub field: String,
    pub stored: String,
    pub rerun: String,
}

/// The fields of a record as `episodes.csv` writes them: (column, value) in column order.
fn csv_fields(record: &EpisodeRecord) -> anyhow::Result<Vec<(String, String)>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(record)?;
    let text = String::from_utf8(w.into_inner()?)?;
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader.headers()?.clone();
    let row = reader
        .records()
        .next()
        .context("a serialised record has a row")??;
    Ok(header
        .iter()
        .zip(row.iter())
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect())
}

/// Rows as CSV text with the header.
pub fn episodes_csv(records: &[EpisodeRecord]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in records {
        w.serialize(r)?;
    }
    if records.is_empty() {
        return Ok(Vec::new());
    }
    Ok(w.into_inner()?)
}

/// Whether `path` starts with the header that [`episodes_csv`] writes
/// (`record` is any row, to write it with).
pub(super) fn has_current_header(path: &Path, record: &EpisodeRecord) -> anyhow::Result<bool> {
    let text =
        fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let written = String::from_utf8(episodes_csv(std::slice::from_ref(record))?)?;
    Ok(text.lines().next() == written.lines().next())
}

/// Sorts rows into the canonical order of `manifest.jobs()`.
pub fn sort_canonically(manifest: &SweepManifest, records: &mut [EpisodeRecord]) {
    // Where a value stands in its list of the manifest (unknown ones last).
    fn rank<T: PartialEq + ?Sized, U: std::borrow::Borrow<T>>(list: &[U], x: &T) -> usize {
        list.iter()
            .position(|v| v.borrow() == x)
            .unwrap_or(usize::MAX)
    }
    let planner_rank = |p: &str| rank::<str, String>(&manifest.planners, p);
    let count_rank = |n: usize| rank(&manifest.obstacle_counts, &n);
    let team_rank = |n: usize| rank(&manifest.robots, &n);
    records.sort_by_key(|r| {
        (
            count_rank(r.obstacles),
            r.map,
            team_rank(r.robots),
            planner_rank(&r.planner),
        )
    });
}
