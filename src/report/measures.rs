//! What the reports measure of each episode and of a row's episodes:
//! completion time with failures counted at t_max, times to a coverage
//! level (censored, Kaplan–Meier), and the distances the robots drove.

use serde::Serialize;

use super::stats::{km_median, restricted_mean, TimeToEvent};
use crate::episode::EpisodeRecord;
use crate::sweep::SweepManifest;

/// The time a failed episode counts at in restricted times, s: the
/// scenario's t_max, or, on maps whose timeout grows with the area to
/// cover (a family of buildings), the longest episode's end, so that every
/// row is measured over one interval.
pub fn time_limit_s(manifest: &SweepManifest, records: &[EpisodeRecord]) -> f64 {
    let longest = records.iter().map(|r| r.sim_time_s).fold(0.0, f64::max);
    manifest.scenario.experiment.episode.t_max_s.max(longest)
}

/// The restricted completion time of an episode, s: its time to the
/// coverage goal, or `t_max_s` when it failed (collision or timeout).
pub fn completion_or_t_max(r: &EpisodeRecord, t_max_s: f64) -> f64 {
    r.outcome
        .completion_time_s()
        .unwrap_or(t_max_s)
        .min(t_max_s)
}

/// The episode's time to coverage level `COVERAGE_LEVELS[level]`: seen
/// when it got there; censored at t_max when it failed without, and at
/// its end when it reached the coverage goal first. `None` for a row
/// written before coverage was recorded.
pub fn coverage_event(r: &EpisodeRecord, level: usize, t_max_s: f64) -> Option<TimeToEvent> {
    if r.coverage_curve.is_empty() {
        return None;
    }
    Some(match r.coverage_times_s[level] {
        Some(t) => TimeToEvent {
            time_s: t,
            observed: true,
        },
        None => TimeToEvent {
            time_s: if r.outcome.succeeded() {
                r.sim_time_s
            } else {
                t_max_s
            },
            observed: false,
        },
    })
}

/// The time to a coverage level of some rows, s: the share that reached
/// it, the Kaplan–Meier median, and the restricted mean to t_max. Both
/// times are left out (`None`) when fewer than half the episodes reached
/// the level: the estimate would then rest on the episodes' ends (where
/// the coverage goal stopped them) rather than on their coverage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LevelTime {
    pub reached_pct: f64,
    pub median_s: Option<f64>,
    pub restricted_mean_s: Option<f64>,
}

/// [`LevelTime`] of `rows` at `COVERAGE_LEVELS[level]`, over the rows
/// that recorded coverage; `None` when none did.
pub fn level_time(rows: &[&EpisodeRecord], level: usize, t_max_s: f64) -> Option<LevelTime> {
    let events: Vec<TimeToEvent> = rows
        .iter()
        .filter_map(|r| coverage_event(r, level, t_max_s))
        .collect();
    if events.is_empty() {
        return None;
    }
    let reached = events.iter().filter(|e| e.observed).count();
    let median_s = km_median(&events);
    Some(LevelTime {
        reached_pct: 100.0 * reached as f64 / events.len() as f64,
        median_s,
        restricted_mean_s: median_s.map(|_| restricted_mean(&events, t_max_s)),
    })
}

/// A [`LevelTime`] as a table cell: "restricted mean (median)", or the
/// share that reached the level when fewer than half did.
pub(super) fn level_cell(l: Option<LevelTime>) -> String {
    match l {
        None => "–".into(),
        Some(LevelTime {
            restricted_mean_s: Some(mean),
            median_s: Some(median),
            ..
        }) => format!("{mean:.1} ({median:.1})"),
        Some(l) => format!("– ({:.0} % reached)", l.reached_pct),
    }
}

/// What a row's robots drove, over its episodes, m: the mean of the
/// team's total, of one robot's path, of the longest robot path (the
/// team's makespan in distance), and of the balance of work (longest
/// over mean path: 1 when the robots drove alike).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Distances {
    pub total_m: f64,
    pub per_robot_m: f64,
    pub longest_m: f64,
    pub balance: f64,
}

pub fn distances(rows: &[&EpisodeRecord]) -> Distances {
    let paths: Vec<Vec<f64>> = rows.iter().map(|r| r.robot_paths_m()).collect();
    let paths: Vec<&Vec<f64>> = paths.iter().filter(|p| !p.is_empty()).collect();
    let n = paths.len().max(1) as f64;
    let mean_of = |f: &dyn Fn(&[f64]) -> f64| paths.iter().map(|p| f(p)).sum::<f64>() / n;
    let total = |p: &[f64]| p.iter().sum::<f64>();
    let longest = |p: &[f64]| p.iter().copied().fold(0.0, f64::max);
    let per_robot = |p: &[f64]| total(p) / p.len() as f64;
    let balanced: Vec<f64> = paths
        .iter()
        .filter(|p| per_robot(p) > 0.0)
        .map(|p| longest(p) / per_robot(p))
        .collect();
    Distances {
        total_m: mean_of(&total),
        per_robot_m: mean_of(&per_robot),
        longest_m: mean_of(&longest),
        balance: balanced.iter().sum::<f64>() / balanced.len().max(1) as f64,
    }
}
