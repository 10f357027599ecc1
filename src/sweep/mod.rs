//! The sweep: every planner on the same maps, in parallel, with rows
//! appended as episodes finish so that nothing is lost, resumable, and
//! shardable across machines.
//!
//! Files in the output folder:
//! - `sweep.json`: what was run (scenario, planners, maps, planner configs);
//!   a rerun into the same folder must match it.
//! - `episodes.csv`: one row per episode (see [`EpisodeRecord`]).
//! - `wall.json`: who made the episodes: one [`Run`] per call that ran
//!   some (commit, machine, threads, command, count, wall time).
//! - `.writer.lock`: held (an advisory `flock`) by the one process that
//!   writes the folder, and naming it, so that a second writer is refused.

use std::collections::{BTreeMap, HashSet};
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::Scenario;
use crate::control;
use crate::episode::EpisodeRecord;
use crate::planners::{self, PlannerFiles};
use crate::provenance::{Provenance, Run};
use crate::util::{write_atomic, Fnv1a, Progress};

mod merge;
mod rows;

use crate::maps::MapSource;
pub use merge::{merge, write_merged, Merged};
pub use rows::{
    cut_off_bytes, differing_fields, episodes_csv, included_rows, parse_episodes, read_episodes,
    sort_canonically, with_included, FieldMismatch, Lent,
};
use rows::{has_current_header, repair_cut_row};

/// One of N disjoint slices of a sweep (K counted from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s.split_once('/').ok_or("expected K/N, e.g. 2/8")?;
        let index: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("`{k}` is not a shard number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{n}` is not a shard count"))?;
        if count == 0 || index == 0 || index > count {
            return Err(format!("shard {index}/{count}: need 1 ≤ K ≤ N"));
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Everything that determines the rows of a sweep. Stored as `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepManifest {
    pub scenario: Scenario,
    pub planners: Vec<String>,
    pub obstacle_counts: Vec<usize>,
    /// Team sizes to sweep; left out of the file when it is the single
    /// robot, so that manifests written before teams read unchanged.
    #[serde(default = "single_robot", skip_serializing_if = "is_single_robot")]
    pub robots: Vec<usize>,
    pub maps: usize,
    /// Fingerprint of each file that defines a planner (configs, weights),
    /// so that a changed file is not mixed into old rows.
    pub planner_configs: BTreeMap<String, String>,
    /// Policy files run as planners of their own name (`--planners mine=path`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub policy_files: BTreeMap<String, PathBuf>,
    pub shard: Option<Shard>,
    /// Where the maps come from; left out of the file for the paper's
    /// random maps, so that manifests written before read unchanged.
    #[serde(default, skip_serializing_if = "MapSource::is_random")]
    pub source: MapSource,
}

fn single_robot() -> Vec<usize> {
    vec![1]
}

fn is_single_robot(robots: &[usize]) -> bool {
    robots == [1]
}

impl SweepManifest {
    /// The episodes of this sweep (this shard only), in canonical order,
    /// made one at a time as they are taken so that a sweep of any size
    /// costs no memory up front.
    pub fn jobs(&self) -> impl Iterator<Item = Job> + Send + '_ {
        let shard = self.shard;
        self.obstacle_counts
            .iter()
            .enumerate()
            .flat_map(move |(count_index, &obstacles)| {
                (0..self.maps)
                    .filter(move |&map| {
                        let slot = count_index * self.maps + map;
                        shard.is_none_or(|s| slot % s.count == s.index - 1)
                    })
                    .flat_map(move |map| {
                        self.robots.iter().flat_map(move |&robots| {
                            self.planners.iter().map(move |planner| Job {
                                planner: planner.clone(),
                                robots,
                                obstacles,
                                map,
                            })
                        })
                    })
            })
    }

    /// Whether `job` is one of [`SweepManifest::jobs`] (of this shard).
    pub fn holds(&self, job: &Job) -> bool {
        let Some(count_index) = self
            .obstacle_counts
            .iter()
            .position(|&n| n == job.obstacles)
        else {
            return false;
        };
        let slot = count_index * self.maps + job.map;
        belongs(self, job) && self.shard.is_none_or(|s| slot % s.count == s.index - 1)
    }

    /// How many episodes [`SweepManifest::jobs`] makes; `None` when the
    /// count does not fit in 64 bits.
    pub fn job_count(&self) -> Option<u64> {
        let slots = (self.obstacle_counts.len() as u64).checked_mul(self.maps as u64)?;
        let mine = match self.shard {
            None => slots,
            // Slots s < `slots` with s mod N = K − 1.
            Some(s) => {
                let (k, n) = (s.index as u64 - 1, s.count as u64);
                if slots > k {
                    (slots - k).div_ceil(n)
                } else {
                    0
                }
            }
        };
        mine.checked_mul(self.planners.len() as u64)?
            .checked_mul(self.robots.len() as u64)
    }

    /// Where the sweep's planners are defined: `dir` (or the built-in
    /// files) and the named policy files.
    pub fn planner_files(&self, dir: Option<&Path>) -> anyhow::Result<PlannerFiles> {
        Ok(PlannerFiles::dir_or_built_in(dir)?.with_policies(self.policy_files.clone()))
    }

    /// The same sweep without its shard, for merging.
    pub fn unsharded(&self) -> SweepManifest {
        SweepManifest {
            shard: None,
            ..self.clone()
        }
    }
}

/// One episode of a sweep.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Job {
    pub planner: String,
    /// Robots in the team.
    pub robots: usize,
    pub obstacles: usize,
    pub map: usize,
}

impl std::fmt::Display for Job {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "planner {}", self.planner)?;
        if self.robots > 1 {
            write!(f, ", {} robots", self.robots)?;
        }
        write!(f, ", {} obstacles, map {}", self.obstacles, self.map)
    }
}

impl Job {
    pub fn of(r: &EpisodeRecord) -> Job {
        Job {
            planner: r.planner.clone(),
            robots: r.robots,
            obstacles: r.obstacles,
            map: r.map,
        }
    }
}

pub const MANIFEST: &str = "sweep.json";
pub const EPISODES: &str = "episodes.csv";

/// Reads a folder's manifest, if it has one.
pub fn read_manifest(dir: &Path) -> anyhow::Result<Option<SweepManifest>> {
    let path = dir.join(MANIFEST);
    if !path.exists() {
        return Ok(None);
    }
    let text =
        fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_manifest(&text, &path).map(Some)
}

/// Parses the text of a `sweep.json`; `path` names it in errors.
pub fn parse_manifest(text: &str, path: &Path) -> anyhow::Result<SweepManifest> {
    let m: SweepManifest = serde_json::from_str(text).with_context(|| {
        format!(
            "{} is not a sweep manifest (damaged, or not written by wtln): restore it, or start the folder over with `table --rerun`",
            path.display()
        )
    })?;
    // A manifest is written by `table` from a validated scenario; one that
    // fails validation was edited by hand or is damaged.
    m.scenario
        .validate()
        .map_err(|e| e.in_file(path))
        .context("the manifest's scenario is not one `table` would run")?;
    Ok(m)
}

/// What [`run`] did: every episode of the sweep, and how many of them this
/// call ran (0 when the folder already held them all).
pub struct SweepOutcome {
    pub records: Vec<EpisodeRecord>,
    pub ran: usize,
}

/// How to run a sweep's episodes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads; the rows do not depend on it.
    pub threads: usize,
    /// A progress bar on stderr when it is a terminal.
    pub progress: bool,
    /// The command line, recorded with the run in `wall.json`.
    pub command: String,
}

/// The file of a results folder that its one writer holds locked.
pub const LOCK: &str = ".writer.lock";

/// The right to write a results folder: an advisory lock (`flock`) on its
/// [`LOCK`] file, held until this is dropped. The OS drops it when the
/// process ends, however it ends, so a killed writer never leaves the
/// folder locked. The file names the holder (pid and command) for the
/// message a second writer gets.
#[derive(Debug)]
pub struct WriterLock {
    _file: File,
}

impl WriterLock {
    /// Takes `dir` (created if missing) for writing, or refuses at once,
    /// naming the process that holds it. `command` is what a refused
    /// writer is told this process is doing.
    pub fn acquire(dir: &Path, command: &str) -> anyhow::Result<Self> {
        fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join(LOCK);
        // Not truncated on opening: until locked, the text names the holder.
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                // A holder that has not written its name yet reads as empty.
                let _ = file.read_to_string(&mut holder);
                let holder = match holder.trim() {
                    "" => "another process".to_string(),
                    named => named.to_string(),
                };
                bail!(
                    "{} is being written by {holder}; one process writes a results folder at a time. \
                     Wait for it to end, or write into another folder (reading the folder, e.g. `wtln verify`, works meanwhile)",
                    dir.display()
                );
            }
            Err(fs4::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock {}", path.display()))
            }
        }
        file.set_len(0)
            .and_then(|()| {
                writeln!(
                    file,
                    "process {} (`{}`)",
                    std::process::id(),
                    command.trim()
                )
            })
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self { _file: file })
    }
}

/// A lower bound on the bytes of one row of `episodes.csv`: the map hash
/// alone is 16 hex digits, with 17 commas and a newline, and at least one
/// character in 16 of the other 17 columns (the completion time may be
/// empty). Shortest row of the committed results: 178 bytes.
const ROW_BYTES_AT_LEAST: u64 = 16 + 17 + 1 + 16;

/// Refuses a sweep whose rows cannot fit: more episodes than 64 bits
/// count, or more rows than the free space of `dir`'s filesystem holds.
fn check_fits(manifest: &SweepManifest, dir: &Path, stored: usize) -> anyhow::Result<()> {
    let Some(count) = manifest.job_count() else {
        bail!(
            "{} maps × {} obstacle counts × {} planners is more episodes than can be counted; \
             give a smaller --maps",
            manifest.maps,
            manifest.obstacle_counts.len(),
            manifest.planners.len()
        );
    };
    let needed = count
        .saturating_sub(stored as u64)
        .saturating_mul(ROW_BYTES_AT_LEAST);
    let free = fs4::available_space(dir)
        .with_context(|| format!("cannot tell the free space of {}", dir.display()))?;
    if needed > free {
        let gb = |b: u64| b as f64 / 1e9;
        bail!(
            "{count} episodes ({} maps) need at least {:.1} GB for their rows in {}, \
             but its filesystem has {:.1} GB free; give a smaller --maps",
            manifest.maps,
            gb(needed),
            dir.join(EPISODES).display(),
            gb(free)
        );
    }
    Ok(())
}

/// Runs the sweep's missing episodes into `dir`, which the caller holds
/// for writing; returns all its rows in canonical order. A folder that
/// holds them all is left untouched. Jobs are made as the workers take
/// them, so memory does not grow with the sweep's size until the end,
/// when the rows are read back to be sorted.
pub fn run(
    manifest: &SweepManifest,
    files: &PlannerFiles,
    dir: &Path,
    _writer: &WriterLock,
    options: &RunOptions,
) -> anyhow::Result<SweepOutcome> {
    let threads = options.threads.max(1);
    let path = dir.join(EPISODES);
    open_folder(manifest, files, dir)?;
    let stored = read_sweep_rows(manifest, dir)?;
    check_fits(manifest, dir, stored.len())?;
    let done: HashSet<Job> = stored.iter().map(Job::of).collect();
    let pending = || manifest.jobs().filter(|j| !done.contains(j));
    if pending().next().is_none() {
        // Nothing to run: leave every file as it is, unless a run that
        // ended early (a full disk) could not put the rows in order.
        let mut records = stored;
        let file_order: Vec<Job> = records.iter().map(Job::of).collect();
        sort_canonically(manifest, &mut records);
        if !records.iter().map(Job::of).eq(file_order) {
            write_atomic(&path, &episodes_csv(&records)?)?;
        }
        return Ok(SweepOutcome { records, ran: 0 });
    }
    check_planners_load(manifest, files)?;
    // Rows written before a column was added are read with its default;
    // rewritten with today's columns, so that appended rows line up.
    if let Some(first) = stored.first() {
        if !has_current_header(&path, first)? {
            write_atomic(&path, &episodes_csv(&stored)?)?;
        }
    }
    // The run is on record before its first episode and after each, so
    // that a run that is killed is still credited with the rows it wrote.
    let mut provenance = Provenance::read(dir)?;
    provenance
        .runs
        .push(Run::here(options.command.clone(), threads, 0, 0.0));
    provenance.write(dir)?;
    let started = Instant::now();
    let mut record = RunRecord {
        dir: dir.to_path_buf(),
        provenance,
        started,
    };
    let result = run_jobs(
        manifest,
        files,
        &path,
        pending(),
        done.len(),
        options,
        &mut record,
    );
    // Rows written before a failure count too: they are in the file.
    let mut records = read_episodes(dir)?;
    let ran = records.len() - done.len();
    let recorded = record.update(ran);
    // The episodes' failure (a full disk, say) is the news; recording the
    // run may fail for the same reason.
    result?;
    recorded?;
    sort_canonically(manifest, &mut records);
    write_atomic(&path, &episodes_csv(&records)?)?;
    Ok(SweepOutcome { records, ran })
}

/// The rows of `dir`, each checked to be an episode of `manifest`: a row
/// added by hand for a map, planner or team outside the sweep is refused
/// rather than counted.
pub fn read_sweep_rows(manifest: &SweepManifest, dir: &Path) -> anyhow::Result<Vec<EpisodeRecord>> {
    let stored = read_episodes(dir)?;
    if let Some(stray) = stored.iter().map(Job::of).find(|j| !manifest.holds(j)) {
        bail!(
            "{}: episode {stray} is not one of this sweep's ({} maps of counts {:?}, teams of {:?}, planners {:?}{}); \
             delete that row, or rerun the sweep with --rerun",
            dir.join(EPISODES).display(),
            manifest.maps,
            manifest.obstacle_counts,
            manifest.robots,
            manifest.planners,
            manifest.shard.map(|s| format!(", shard {s}")).unwrap_or_default()
        );
    }
    Ok(stored)
}

/// Creates `dir` with the sweep's manifest, or checks that the manifest it
/// holds is this sweep's and repairs a row cut off by an interruption.
fn open_folder(manifest: &SweepManifest, files: &PlannerFiles, dir: &Path) -> anyhow::Result<()> {
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path = dir.join(EPISODES);
    match read_manifest(dir)? {
        Some(existing) if existing != *manifest => bail!(
            "{} holds results of a different sweep ({}); rerun with the same arguments to resume it, or choose another --out",
            dir.display(),
            describe_difference(&existing, manifest)
        ),
        Some(_) => repair_cut_row(&path),
        None => {
            if path.exists() {
                bail!("{} has an episodes.csv but no sweep.json; choose another --out", dir.display());
            }
            check_fits(manifest, dir, 0)?;
            // A planner that cannot load must not leave a manifest behind:
            // its fixed files would no longer match it.
            check_planners_load(manifest, files)?;
            write_atomic(&dir.join(MANIFEST), serde_json::to_string_pretty(manifest)?.as_bytes())
        }
    }
}

/// Runs `jobs` on `options.threads` workers, appending each row to
/// `path` (`episodes.csv`, holding `stored` rows) as its episode ends.
fn run_jobs(
    manifest: &SweepManifest,
    files: &PlannerFiles,
    path: &Path,
    jobs: impl Iterator<Item = Job> + Send,
    stored: usize,
    options: &RunOptions,
    record: &mut RunRecord,
) -> anyhow::Result<()> {
    let total = manifest.job_count().unwrap_or(u64::MAX);
    let bar = if options.progress {
        Progress::new(total, stored as u64, "episodes")
    } else {
        Progress::hidden()
    };
    let needs_header = !path.exists() || fs::metadata(path)?.len() == 0;
    let out = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("cannot open {}", path.display()))?;
    let writer = Mutex::new(RowWriter {
        file: out,
        needs_header,
        record,
        written: 0,
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.max(1))
        .build()?;
    // par_bridge hands the jobs out in canonical order as workers free up;
    // the rows do not depend on which worker runs which.
    let result = pool.install(|| {
        jobs.par_bridge().try_for_each(|job| {
            let record = run_job(manifest, files, &job)?;
            writer
                .lock()
                .expect("writer lock")
                .append(&record)
                .with_context(|| {
                    format!(
                        "cannot append to {}; every finished row is kept: make room and rerun the same command to resume",
                        path.display()
                    )
                })?;
            bar.inc();
            Ok(())
        })
    });
    bar.finish();
    result
}

/// Checks that every planner of the sweep loads, before any time is spent
/// on episodes.
fn check_planners_load(manifest: &SweepManifest, files: &PlannerFiles) -> anyhow::Result<()> {
    for p in &manifest.planners {
        let experiment = planners::row_experiment(p, &manifest.scenario.experiment)?;
        planners::recommender(p, files, &experiment)?;
    }
    Ok(())
}

/// Appends rows to `episodes.csv`, whole or not at all.
struct RowWriter<'r> {
    file: File,
    needs_header: bool,
    /// The run's entry in `wall.json`, rewritten after every row.
    record: &'r mut RunRecord,
    /// Rows this run has appended.
    written: usize,
}

/// This run's entry in a folder's `wall.json`: the last of `provenance`'s runs.
struct RunRecord {
    dir: PathBuf,
    provenance: Provenance,
    started: Instant,
}

impl RunRecord {
    /// Credits the run with `episodes` episodes and its wall time so far.
    fn update(&mut self, episodes: usize) -> anyhow::Result<()> {
        if let Some(run) = self.provenance.runs.last_mut() {
            run.episodes = episodes;
            run.wall_s = self.started.elapsed().as_secs_f64();
        }
        self.provenance.write(&self.dir)
    }
}

impl RowWriter<'_> {
    fn append(&mut self, record: &EpisodeRecord) -> anyhow::Result<()> {
        let mut text = csv::WriterBuilder::new()
            .has_headers(self.needs_header)
            .from_writer(Vec::new());
        text.serialize(record)?;
        let text = text.into_inner()?;
        let before = self.file.metadata()?.len();
        let written = self.file.write_all(&text).and_then(|()| self.file.flush());
        if let Err(e) = written {
            // A full disk can take part of the row: cut it off again, so
            // that the file ends at its last whole row (truncating needs
            // no space).
            self.file.set_len(before)?;
            return Err(e.into());
        }
        self.needs_header = false;
        self.written += 1;
        self.record
            .update(self.written)
            .context("cannot record the run in wall.json")
    }
}

fn describe_difference(a: &SweepManifest, b: &SweepManifest) -> String {
    let mut d = Vec::new();
    if a.scenario != b.scenario {
        d.push("scenario".to_string());
    }
    if a.planners != b.planners {
        d.push(format!("planners {:?} vs {:?}", a.planners, b.planners));
    }
    if a.obstacle_counts != b.obstacle_counts {
        d.push(format!(
            "obstacle counts {:?} vs {:?}",
            a.obstacle_counts, b.obstacle_counts
        ));
    }
    if a.robots != b.robots {
        d.push(format!("team sizes {:?} vs {:?}", a.robots, b.robots));
    }
    if a.maps != b.maps {
        d.push(format!("{} vs {} maps", a.maps, b.maps));
    }
    if a.planner_configs != b.planner_configs || a.policy_files != b.policy_files {
        d.push("planner configuration or weights files".into());
    }
    if a.shard != b.shard {
        d.push("shard".into());
    }
    if a.source != b.source {
        d.push(a.source.difference(&b.source));
    }
    d.join(", ")
}

/// Runs one episode of the sweep.
pub fn run_job(
    manifest: &SweepManifest,
    files: &PlannerFiles,
    job: &Job,
) -> anyhow::Result<EpisodeRecord> {
    let s = &manifest.scenario;
    let scene = manifest
        .source
        .scene(s, job.obstacles, job.map, job.robots)
        .with_context(|| job.to_string())?;
    let (record, _) = planners::run_episode(
        &job.planner,
        control::names::MPC,
        files,
        &scene,
        &s.experiment,
        false,
    )
    .with_context(|| job.to_string())?;
    Ok(record)
}

/// Fingerprints (FNV-1a of the bytes) of the files that define `planners`,
/// for the manifest, named as [`PlannerFiles::fingerprint_name`] names
/// them: a folder's files as `planners/…`, like the repository's.
pub fn planner_configs(
    planner_names: &[String],
    files: &PlannerFiles,
) -> anyhow::Result<BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    for p in planner_names {
        for path in planners::defining_files(p, files)? {
            let bytes = fs::read(&path).with_context(|| {
                format!("cannot read {} (needed by planner `{p}`)", path.display())
            })?;
            let mut h = Fnv1a::default();
            h.write(&bytes);
            out.insert(files.fingerprint_name(&path).display().to_string(), h.hex());
        }
    }
    Ok(out)
}

/// Whether `job` is an episode of the (unsharded) sweep.
fn belongs(manifest: &SweepManifest, job: &Job) -> bool {
    manifest.planners.contains(&job.planner)
        && manifest.robots.contains(&job.robots)
        && manifest.obstacle_counts.contains(&job.obstacles)
        && job.map < manifest.maps
}
