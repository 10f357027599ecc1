//! Checking a results folder: rerun some of its episodes and compare them
//! with the stored rows, field by field, runtime columns aside.

use std::path::Path;

use anyhow::{bail, Context};
use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::planners::PlannerFiles;
use crate::sweep::{self, FieldMismatch, Job, SweepManifest};

/// One rerun episode and what differed.
#[derive(Debug, Clone)]
pub struct Checked {
    pub job: Job,
    pub mismatches: Vec<FieldMismatch>,
    /// Whether the planner runs a network on libtorch (its kernels may
    /// round differently on another CPU).
    pub libtorch: bool,
}

/// What [`verify`] found.
#[derive(Debug, Clone)]
pub struct Verification {
    pub checked: Vec<Checked>,
    /// Rows in the folder.
    pub stored: usize,
    /// Episodes of the sweep the folder lacks.
    pub missing: usize,
    /// Bytes of a last row cut off by an interruption, left out of the rows.
    pub cut_off_bytes: Option<usize>,
}

impl Verification {
    pub fn differing(&self) -> impl Iterator<Item = &Checked> {
        self.checked.iter().filter(|c| !c.mismatches.is_empty())
    }
}

/// Which episodes of a folder to rerun.
#[derive(Debug, Clone)]
pub struct Draw {
    /// How many, drawn without replacement.
    pub episodes: usize,
    pub seed: u64,
    /// Only rows of these planners (all when empty).
    pub planners: Vec<String>,
}

/// Reruns episodes of the sweep in `dir` drawn as `draw` says, and
/// compares each with its stored row. The planners are built from
/// `planners_dir` (or the built-in files) and the sweep's named policy files, which must be the
/// files the sweep ran with.
pub fn verify(
    dir: &Path,
    planners_dir: Option<&Path>,
    draw: &Draw,
    threads: usize,
) -> anyhow::Result<Verification> {
    let manifest = sweep::read_manifest(dir)?.with_context(|| {
        format!(
            "{} has no {}: not a results folder of `table`",
            dir.display(),
            sweep::MANIFEST
        )
    })?;
    let files = manifest.planner_files(planners_dir)?;
    check_same_files(&manifest, &files)?;
    manifest.source.check_unchanged()?;
    if draw.episodes == 0 {
        bail!("--episodes 0 would check nothing; give at least 1");
    }
    if let Some(p) = draw
        .planners
        .iter()
        .find(|p| !manifest.planners.contains(p))
    {
        bail!(
            "planner `{p}` is not in the sweep of {}; it ran {}",
            dir.display(),
            manifest.planners.join(", ")
        );
    }
    let stored = sweep::read_sweep_rows(&manifest, dir)?;
    let candidates: Vec<usize> = (0..stored.len())
        .filter(|&i| draw.planners.is_empty() || draw.planners.contains(&stored[i].planner))
        .collect();
    if candidates.is_empty() {
        bail!("{} holds no episodes to verify", dir.display());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(draw.seed);
    let mut picked: Vec<usize> = sample(
        &mut rng,
        candidates.len(),
        draw.episodes.min(candidates.len()),
    )
    .into_iter()
    .map(|i| candidates[i])
    .collect();
    picked.sort_unstable();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()?;
    let checked = pool.install(|| {
        picked
            .par_iter()
            .map(|&i| {
                let row = &stored[i];
                let job = Job::of(row);
                let rerun = sweep::run_job(&manifest, &files, &job)?;
                Ok(Checked {
                    libtorch: files.runs_libtorch(&job.planner),
                    mismatches: sweep::differing_fields(row, &rerun)?,
                    job,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    let done: std::collections::HashSet<Job> = stored.iter().map(Job::of).collect();
    Ok(Verification {
        checked,
        stored: stored.len(),
        missing: manifest.jobs().filter(|j| !done.contains(j)).count(),
        cut_off_bytes: sweep::cut_off_bytes(dir)?,
    })
}

/// Refuses to verify against planner files other than the sweep's: the
/// rows would differ for a reason verification cannot tell apart.
fn check_same_files(manifest: &SweepManifest, files: &PlannerFiles) -> anyhow::Result<()> {
    let now = sweep::planner_configs(&manifest.planners, files)?;
    let changed: Vec<&String> = manifest
        .planner_configs
        .iter()
        .filter(|(path, fingerprint)| now.get(*path) != Some(fingerprint))
        .map(|(path, _)| path)
        .collect();
    if !changed.is_empty() {
        bail!(
            "the sweep ran with other planner files than these: {} changed since; \
             verify on a checkout of the commit that made the folder (see its table.md)",
            changed
                .iter()
                .map(|p| p.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(())
}
