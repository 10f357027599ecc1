//! `merge`: shard folders combined into one sweep, checked to hold every
//! episode once, on the manifest's maps, before anything is written.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use rayon::prelude::*;

use super::{
    belongs, describe_difference, differing_fields, episodes_csv, read_episodes, read_manifest,
    sort_canonically, Job, SweepManifest, WriterLock, EPISODES, MANIFEST,
};
use crate::episode::EpisodeRecord;
use crate::provenance::Provenance;
use crate::util::write_atomic;

/// Shard folders combined, checked, not yet written.
pub struct Merged {
    manifest: SweepManifest,
    records: Vec<EpisodeRecord>,
    provenance: Provenance,
}

/// Combines shard folders for `out`: their rows, checked to form the whole
/// sweep exactly once. Shards that overlap must agree on every row they
/// share (runtime columns aside), and the rows of one map on its hash.
/// Refused: a folder given twice, `out` among the shards, and an `out`
/// that holds another sweep unless `replace`.
pub fn merge(shards: &[PathBuf], out: &Path, replace: bool) -> anyhow::Result<Merged> {
    let same = |p: &Path| fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let out_path = same(out);
    let mut seen: HashMap<PathBuf, &Path> = HashMap::new();
    for dir in shards {
        let path = same(dir);
        if path == out_path {
            bail!(
                "--out {} is one of the shards: merge into another folder, so that no input is overwritten",
                out.display()
            );
        }
        if let Some(first) = seen.insert(path, dir) {
            bail!(
                "{} is given twice ({} and {}): name each shard once",
                dir.display(),
                first.display(),
                dir.display()
            );
        }
    }
    let mut manifest: Option<SweepManifest> = None;
    let mut records = Vec::new();
    let mut from: HashMap<Job, (usize, &Path)> = HashMap::new();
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
        let manifest = manifest.as_ref().expect("set above");
        for r in read_episodes(dir)? {
            let job = Job::of(&r);
            if !belongs(manifest, &job) {
                bail!(
                    "{}: episode {job} does not belong to the sweep",
                    dir.join(EPISODES).display()
                );
            }
            if let Some(&(i, other)) = from.get(&job) {
                let differ = differing_fields(&records[i], &r)?;
                if let Some(d) = differ.first() {
                    bail!(
                        "{} and {} both hold episode {job}, with different rows ({}: {} vs {}, {} fields in all); \
                         overlapping shards must come from the same code and files: rerun one of them",
                        other.display(),
                        dir.display(),
                        d.field,
                        d.stored,
                        d.rerun,
                        differ.len()
                    );
                }
                continue;
            }
            from.insert(job, (records.len(), dir.as_path()));
            records.push(r);
        }
        provenance.runs.extend(Provenance::read(dir)?.runs);
    }
    let manifest = manifest.context("merge needs at least one folder")?;
    check_map_hashes(&manifest, &records, |r| from[&Job::of(r)].1)?;
    let expected = manifest.job_count().unwrap_or(u64::MAX);
    if records.len() as u64 != expected {
        bail!(
            "the shards hold {} of the sweep's {expected} episodes; finish every shard first",
            records.len(),
        );
    }
    if !replace {
        let held = match read_manifest(out)? {
            Some(existing) if existing != manifest => Some(format!(
                "a different sweep ({})",
                describe_difference(&existing, &manifest)
            )),
            None if out.join(EPISODES).exists() => {
                Some(format!("an {EPISODES} without a {MANIFEST}"))
            }
            _ => None,
        };
        if let Some(held) = held {
            bail!(
                "{} holds {held}; merge into an empty folder, or pass --replace to replace what the tool wrote there",
                out.display()
            );
        }
    }
    Ok(Merged {
        manifest,
        records,
        provenance,
    })
}

/// Checks every row's map hash against the map the manifest makes: rows
/// made on other maps (by another build, or from an edited map file) are
/// refused, naming the folder `origin` gives for the row.
fn check_map_hashes<'a>(
    manifest: &SweepManifest,
    records: &'a [EpisodeRecord],
    origin: impl Fn(&'a EpisodeRecord) -> &'a Path,
) -> anyhow::Result<()> {
    // A team's map hash covers its starts: maps are told apart by team size too.
    let mut first: BTreeMap<(usize, usize, usize), &EpisodeRecord> = BTreeMap::new();
    for r in records {
        first.entry((r.robots, r.obstacles, r.map)).or_insert(r);
    }
    let s = &manifest.scenario;
    let hashes: Vec<String> = first
        .par_iter()
        .map(|(&(robots, obstacles, map), _)| {
            Ok(manifest
                .source
                .scene(s, obstacles, map, robots)?
                .content_hash())
        })
        .collect::<anyhow::Result<_>>()?;
    let made: BTreeMap<_, _> = first.keys().copied().zip(hashes).collect();
    for r in records {
        let hash = &made[&(r.robots, r.obstacles, r.map)];
        if *hash != r.map_hash {
            bail!(
                "{}: episode {} has map hash {} where the sweep's map has {hash}: \
                 made on other maps (another build, scenario or map file?); rerun that shard",
                origin(r).join(EPISODES).display(),
                Job::of(r),
                r.map_hash
            );
        }
    }
    Ok(())
}

/// Writes the merged sweep into `out`, which the caller holds for writing.
pub fn write_merged(
    out: &Path,
    _writer: &WriterLock,
    merged: Merged,
) -> anyhow::Result<(SweepManifest, Vec<EpisodeRecord>)> {
    let Merged {
        manifest,
        mut records,
        provenance,
    } = merged;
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
