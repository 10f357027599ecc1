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

use std::collections::{BTreeMap, HashSet};
use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::Scenario;
use crate::control;
use crate::episode::EpisodeRecord;
use crate::generator;
use crate::planners::{self, PlannerFiles};
use crate::provenance::{Provenance, Run};
use crate::util::{write_atomic, Fnv1a, Progress};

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
    pub maps: usize,
    /// Fingerprint of each file that defines a planner (configs, weights),
    /// so that a changed file is not mixed into old rows.
    pub planner_configs: BTreeMap<String, String>,
    /// Policy files run as planners of their own name (`--planners mine=path`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub policy_files: BTreeMap<String, PathBuf>,
    pub shard: Option<Shard>,
}

impl SweepManifest {
    /// The episodes of this sweep (this shard only), in canonical order.
    pub fn jobs(&self) -> Vec<Job> {
        let mut jobs = Vec::new();
        let mut slot = 0;
        for &obstacles in &self.obstacle_counts {
            for map in 0..self.maps {
                let mine = self.shard.is_none_or(|s| slot % s.count == s.index - 1);
                slot += 1;
                if mine {
                    for planner in &self.planners {
                        jobs.push(Job {
                            planner: planner.clone(),
                            obstacles,
                            map,
                        });
                    }
                }
            }
        }
        jobs
    }

    /// Where the sweep's planners are defined: `dir` and the named policy files.
    pub fn planner_files(&self, dir: &Path) -> PlannerFiles {
        PlannerFiles::new(dir).with_policies(self.policy_files.clone())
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
    pub obstacles: usize,
    pub map: usize,
}

impl Job {
    pub fn of(r: &EpisodeRecord) -> Job {
        Job {
            planner: r.planner.clone(),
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
    let m = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a sweep manifest; remove it or choose another --out",
            path.display()
        )
    })?;
    Ok(Some(m))
}

/// Reads the rows of `episodes.csv`. A last row cut off by a crash (no
/// final newline) is dropped and the file repaired.
pub fn read_episodes(dir: &Path) -> anyhow::Result<Vec<EpisodeRecord>> {
    let path = dir.join(EPISODES);
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut text =
        fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    if !text.is_empty() && !text.ends_with('\n') {
        let keep = text.rfind('\n').map_or(0, |i| i + 1);
        text.truncate(keep);
        write_atomic(&path, text.as_bytes())?;
    }
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    reader
        .deserialize()
        .enumerate()
        .map(|(i, row)| {
            row.with_context(|| format!("{}: row {} is malformed", path.display(), i + 2))
        })
        .collect()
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

/// Sorts rows into the canonical order of `manifest.jobs()`.
pub fn sort_canonically(manifest: &SweepManifest, records: &mut [EpisodeRecord]) {
    let planner_rank = |p: &str| {
        manifest
            .planners
            .iter()
            .position(|q| q == p)
            .unwrap_or(usize::MAX)
    };
    let count_rank = |n: usize| {
        manifest
            .obstacle_counts
            .iter()
            .position(|&m| m == n)
            .unwrap_or(usize::MAX)
    };
    records.sort_by_key(|r| (count_rank(r.obstacles), r.map, planner_rank(&r.planner)));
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

/// Runs the sweep's missing episodes into `dir`; returns all its rows in
/// canonical order. A folder that holds them all is left untouched.
pub fn run(
    manifest: &SweepManifest,
    files: &PlannerFiles,
    dir: &Path,
    options: &RunOptions,
) -> anyhow::Result<SweepOutcome> {
    let threads = options.threads.max(1);
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    match read_manifest(dir)? {
        Some(existing) if existing != *manifest => bail!(
            "{} holds results of a different sweep ({}); rerun with the same arguments to resume it, or choose another --out",
            dir.display(),
            describe_difference(&existing, manifest)
        ),
        Some(_) => {}
        None => {
            if dir.join(EPISODES).exists() {
                bail!("{} has an episodes.csv but no sweep.json; choose another --out", dir.display());
            }
            write_atomic(&dir.join(MANIFEST), serde_json::to_string_pretty(manifest)?.as_bytes())?;
        }
    }
    let stored = read_episodes(dir)?;
    let done: HashSet<Job> = stored.iter().map(Job::of).collect();
    let pending: Vec<Job> = manifest
        .jobs()
        .into_iter()
        .filter(|j| !done.contains(j))
        .collect();
    if pending.is_empty() {
        // Nothing to run: leave every file as it is.
        let mut records = stored;
        sort_canonically(manifest, &mut records);
        return Ok(SweepOutcome { records, ran: 0 });
    }

    // Check every planner loads before spending time on episodes.
    for p in &manifest.planners {
        planners::recommender(p, files, &manifest.scenario.experiment)?;
    }
    let bar = if options.progress {
        Progress::new(pending.len() as u64, 0, "episodes")
    } else {
        Progress::hidden()
    };
    let path = dir.join(EPISODES);
    let needs_header = !path.exists() || fs::metadata(&path)?.len() == 0;
    let out = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .with_context(|| format!("cannot open {}", path.display()))?;
    let writer = Mutex::new((out, needs_header));
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let result: anyhow::Result<()> = pool.install(|| {
        pending.par_iter().try_for_each(|job| {
            let record = run_job(manifest, files, job)?;
            let mut row = csv::WriterBuilder::new()
                .has_headers(false)
                .from_writer(Vec::new());
            row.serialize(&record)?;
            let row = row.into_inner()?;
            let mut guard = writer.lock().expect("writer lock");
            let (file, header) = &mut *guard;
            if *header {
                let mut h = csv::Writer::from_writer(Vec::new());
                h.serialize(&record)?;
                let text = String::from_utf8(h.into_inner()?)?;
                let first = text.lines().next().unwrap_or_default();
                writeln!(file, "{first}")?;
                *header = false;
            }
            file.write_all(&row)?;
            file.flush()?;
            drop(guard);
            bar.inc();
            Ok(())
        })
    });
    bar.finish();
    let elapsed = started.elapsed().as_secs_f64();
    // Rows written before a failure count too: they are in the file.
    let mut records = read_episodes(dir)?;
    let ran = records.len() - done.len();
    let mut provenance = Provenance::read(dir)?;
    provenance
        .runs
        .push(Run::here(options.command.clone(), threads, ran, elapsed));
    provenance.write(dir)?;
    result?;
    sort_canonically(manifest, &mut records);
    write_atomic(&path, &episodes_csv(&records)?)?;
    Ok(SweepOutcome { records, ran })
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
    if a.maps != b.maps {
        d.push(format!("{} vs {} maps", a.maps, b.maps));
    }
    if a.planner_configs != b.planner_configs || a.policy_files != b.policy_files {
        d.push("planner configuration or weights files".into());
    }
    if a.shard != b.shard {
        d.push("shard".into());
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
    let scene = generator::generate(&s.experiment, s.seed, job.obstacles, job.map)?;
    let (record, _) = planners::run_episode(
        &job.planner,
        control::names::MPC,
        files,
        &scene,
        &s.experiment,
        false,
    )
    .with_context(|| {
        format!(
            "{} on map {} with {} obstacles",
            job.planner, job.map, job.obstacles
        )
    })?;
    Ok(record)
}

/// Fingerprints (FNV-1a of the bytes) of the files that define `planners`, for the manifest.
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
            out.insert(path.display().to_string(), format!("{:016x}", h.0));
        }
    }
    Ok(out)
}

/// Combines shard folders into `out`: their rows, checked to form the whole
/// sweep exactly once.
pub fn merge(
    shards: &[PathBuf],
    out: &Path,
) -> anyhow::Result<(SweepManifest, Vec<EpisodeRecord>)> {
    let mut manifest: Option<SweepManifest> = None;
    let mut records = Vec::new();
    let mut provenance = Provenance::default();
    for dir in shards {
        let m = read_manifest(dir)?
            .with_context(|| format!("{} has no {MANIFEST}: not a sweep folder", dir.display()))?;
        let whole = m.unsharded();
        match &manifest {
            Some(first) if *first != whole => bail!(
                "{} is a shard of a different sweep ({})",
                dir.display(),
                describe_difference(first, &whole)
            ),
            Some(_) => {}
            None => manifest = Some(whole),
        }
        records.extend(read_episodes(dir)?);
        provenance.runs.extend(Provenance::read(dir)?.runs);
    }
    let manifest = manifest.context("merge needs at least one folder")?;
    let expected: HashSet<Job> = manifest.jobs().into_iter().collect();
    let mut seen = HashSet::new();
    for r in &records {
        let j = Job::of(r);
        if !expected.contains(&j) || !seen.insert(j.clone()) {
            bail!(
                "episode {} / {} obstacles / map {} appears twice or does not belong to the sweep",
                j.planner,
                j.obstacles,
                j.map
            );
        }
    }
    if seen.len() != expected.len() {
        bail!(
            "the shards hold {} of the sweep's {} episodes; finish every shard first",
            seen.len(),
            expected.len()
        );
    }
    sort_canonically(&manifest, &mut records);
    fs::create_dir_all(out)?;
    write_atomic(
        &out.join(MANIFEST),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    write_atomic(&out.join(EPISODES), &episodes_csv(&records)?)?;
    provenance.write(out)?;
    Ok((manifest, records))
}
