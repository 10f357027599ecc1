//! From episode rows to the reports: `summary.csv` and `table.md`, in the
//! paper's layout for a single robot and as the team report
//! (`report/team.rs`) for teams; the statistics are in `report/stats.rs`.
//!
//! Times to an event that some episodes never reach (the coverage goal, a
//! coverage level) are reported two ways: the paper's mean over the
//! episodes that reached it, and a censoring-aware figure: the restricted
//! mean over [0, t_max], where an episode that failed counts as not
//! reaching the event by t_max, and one that ended (at the coverage goal)
//! before a coverage level is censored at its end (Kaplan–Meier). A sweep
//! over a family of buildings has a report of its own (`report/family.rs`).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::episode::{EpisodeRecord, Outcome};
use crate::provenance::Provenance;
use crate::recommender::names;
use crate::sweep::SweepManifest;
use crate::util::write_atomic;

mod comms;
mod family;
mod measures;
pub mod quotes;
mod stats;
mod team;

pub use comms::is_channel_sweep;
pub use family::{family_horizon_s, family_table_markdown, is_family_sweep};
use measures::level_cell;
pub use measures::{
    completion_or_t_max, coverage_event, distances, level_time, time_limit_s, Distances, LevelTime,
};
pub use stats::{
    kaplan_meier, km_median, mean_std_ci, quantile, restricted_mean, wilson_interval, TimeToEvent,
};
pub use team::{is_team_sweep, rows_per_team, team_row, team_table_markdown};

/// One row of the paper's Table II, per obstacle count 1, 2, 3.
pub struct PublishedRow {
    pub planner: &'static str,
    pub reward_mean: [f64; 3],
    pub reward_std: [f64; 3],
    pub failure_pct: [f64; 3],
    pub completion_time_s: [f64; 3],
    /// Mean recommender call on the authors' Python implementation, s.
    pub runtime_s: f64,
}

/// The paper's Table II (100 maps per obstacle count).
pub const PUBLISHED: [PublishedRow; 3] = [
    PublishedRow {
        planner: names::MCTS,
        reward_mean: [19.60, 18.24, 16.79],
        reward_std: [1.99, 1.09, 2.00],
        failure_pct: [1.0, 2.0, 2.0],
        completion_time_s: [46.8, 50.7, 51.7],
        runtime_s: 2.486,
    },
    PublishedRow {
        planner: names::GREEDY,
        reward_mean: [18.98, 17.50, 15.64],
        reward_std: [2.25, 2.65, 3.75],
        failure_pct: [6.0, 2.0, 8.0],
        completion_time_s: [56.7, 61.6, 65.7],
        runtime_s: 0.046,
    },
    PublishedRow {
        planner: names::LEARNED,
        reward_mean: [19.41, 18.03, 16.49],
        reward_std: [0.89, 1.17, 1.41],
        failure_pct: [0.0, 1.0, 1.0],
        completion_time_s: [53.6, 55.8, 59.6],
        runtime_s: 0.004,
    },
];

/// The published row `planner` reproduces; both learned variants stand for
/// the paper's viewpoint policy.
pub fn published(planner: &str) -> Option<&'static PublishedRow> {
    let planner = if planner == names::LEARNED_PAPER {
        names::LEARNED
    } else {
        planner
    };
    PUBLISHED.iter().find(|r| r.planner == planner)
}

/// Marks a table row with no published value (frontier exploration, random).
const BEYOND_THE_PAPER: &str = "†";

/// One row of `summary.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub planner: String,
    /// Robots in the team.
    pub robots: usize,
    pub obstacles: usize,
    pub episodes: usize,
    pub reward_mean: f64,
    pub reward_std: f64,
    pub reward_ci95: f64,
    pub failure_pct: f64,
    /// The paper's completion time: over successful episodes; empty when
    /// none succeeded.
    pub completion_time_mean_s: Option<f64>,
    /// Mean recommender call over all calls (of every robot), s.
    pub runtime_mean_s: f64,
    /// 95th percentile over episodes of the mean call, s.
    pub runtime_p95_s: f64,
    /// 95 % Wilson interval of the failure rate, %.
    pub failure_low_pct: f64,
    pub failure_high_pct: f64,
    /// Restricted completion time ([`completion_or_t_max`]): mean and 95 %
    /// half-width, s.
    pub completion_restricted_s: f64,
    pub completion_restricted_ci95_s: f64,
    /// Time to 90 % coverage ([`LevelTime`]): the share of episodes that
    /// reached it, %, its restricted mean and median, s (empty for rows
    /// written before coverage was recorded, and the times when fewer
    /// than half reached it).
    pub coverage_90_reached_pct: Option<f64>,
    pub coverage_90_restricted_s: Option<f64>,
    pub coverage_90_median_s: Option<f64>,
    /// Time to 99 % coverage, as for 90 %.
    pub coverage_99_reached_pct: Option<f64>,
    pub coverage_99_restricted_s: Option<f64>,
    pub coverage_99_median_s: Option<f64>,
    /// Distance driven per episode, m ([`Distances`]).
    pub path_total_m: f64,
    pub path_per_robot_m: f64,
    pub path_longest_m: f64,
    pub path_balance: f64,
    /// Recommender calls (of every robot) that `runtime_mean_s` averages.
    pub calls: usize,
}

/// The rows of planner `p`, team size `k` and obstacle count `n` (any
/// count for `None`).
fn rows_of<'r>(
    records: &'r [EpisodeRecord],
    p: &str,
    k: usize,
    n: Option<usize>,
) -> Vec<&'r EpisodeRecord> {
    records
        .iter()
        .filter(|r| r.planner == p && r.robots == k && n.is_none_or(|n| r.obstacles == n))
        .collect()
}

pub fn summarize(manifest: &SweepManifest, records: &[EpisodeRecord]) -> Vec<Summary> {
    let t_max = time_limit_s(manifest, records);
    let mut out = Vec::new();
    for p in &manifest.planners {
        for (&k, &n) in manifest
            .robots
            .iter()
            .flat_map(|k| manifest.obstacle_counts.iter().map(move |n| (k, n)))
        {
            let rows = rows_of(records, p, k, Some(n));
            if rows.is_empty() {
                continue;
            }
            let rewards: Vec<f64> = rows.iter().map(|r| r.reward).collect();
            let (mean, std, ci) = mean_std_ci(&rewards);
            let times: Vec<f64> = rows
                .iter()
                .filter_map(|r| r.outcome.completion_time_s())
                .collect();
            let restricted: Vec<f64> = rows.iter().map(|r| completion_or_t_max(r, t_max)).collect();
            let (restricted_mean, _, restricted_ci) = mean_std_ci(&restricted);
            let per_episode: Vec<f64> = rows.iter().map(|r| r.runtime_mean_s).collect();
            let (failure_low, failure_high) = failure_interval_pct(&rows);
            let levels = [0, 1].map(|l| level_time(&rows, l, t_max));
            let d = distances(&rows);
            out.push(Summary {
                planner: p.clone(),
                robots: k,
                obstacles: n,
                episodes: rows.len(),
                reward_mean: mean,
                reward_std: std,
                reward_ci95: ci,
                failure_pct: failure_pct(&rows),
                completion_time_mean_s: (!times.is_empty())
                    .then(|| times.iter().sum::<f64>() / times.len() as f64),
                runtime_mean_s: mean_call_runtime_s(&rows),
                calls: rows.iter().map(|r| calls_of(r)).sum(),
                runtime_p95_s: quantile(&per_episode, 0.95),
                failure_low_pct: failure_low,
                failure_high_pct: failure_high,
                completion_restricted_s: restricted_mean,
                completion_restricted_ci95_s: restricted_ci,
                coverage_90_reached_pct: levels[0].map(|l| l.reached_pct),
                coverage_90_restricted_s: levels[0].and_then(|l| l.restricted_mean_s),
                coverage_90_median_s: levels[0].and_then(|l| l.median_s),
                coverage_99_reached_pct: levels[1].map(|l| l.reached_pct),
                coverage_99_restricted_s: levels[1].and_then(|l| l.restricted_mean_s),
                coverage_99_median_s: levels[1].and_then(|l| l.median_s),
                path_total_m: d.total_m,
                path_per_robot_m: d.per_robot_m,
                path_longest_m: d.longest_m,
                path_balance: d.balance,
            });
        }
    }
    out
}

/// Percentage of `rows` that failed (collision or timeout).
fn failure_pct(rows: &[&EpisodeRecord]) -> f64 {
    100.0 * failures(rows) as f64 / rows.len() as f64
}

fn failures(rows: &[&EpisodeRecord]) -> usize {
    rows.iter().filter(|r| !r.outcome.succeeded()).count()
}

/// The 95 % Wilson interval of the failure rate of `rows`, %.
fn failure_interval_pct(rows: &[&EpisodeRecord]) -> (f64, f64) {
    let (lo, hi) = wilson_interval(failures(rows), rows.len());
    (100.0 * lo, 100.0 * hi)
}

/// The recommender calls of an episode: one per robot and policy step.
fn calls_of(r: &EpisodeRecord) -> usize {
    r.policy_steps * r.robots
}

/// Mean time of one recommender call over every call of `rows` (one
/// per robot and policy step), s (0 without calls).
fn mean_call_runtime_s(rows: &[&EpisodeRecord]) -> f64 {
    let calls: usize = rows.iter().map(|r| calls_of(r)).sum();
    let total: f64 = rows
        .iter()
        .map(|r| r.runtime_mean_s * calls_of(r) as f64)
        .sum();
    if calls == 0 {
        0.0
    } else {
        total / calls as f64
    }
}

pub fn write_summary(path: &Path, summaries: &[Summary]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for s in summaries {
        w.serialize(s)?;
    }
    write_atomic(path, &w.into_inner()?)
}

/// The values `value` of rows `a` and `b` (planner, team size) on the
/// maps (of count `obstacles`, or every count) where both ran and both
/// have a value.
pub fn pairs_by_map(
    records: &[EpisodeRecord],
    a: (&str, usize),
    b: (&str, usize),
    obstacles: Option<usize>,
    value: impl Fn(&EpisodeRecord) -> Option<f64>,
) -> Vec<(f64, f64)> {
    let b_rows: HashMap<(usize, usize), &EpisodeRecord> = rows_of(records, b.0, b.1, obstacles)
        .into_iter()
        .map(|y| ((y.obstacles, y.map), y))
        .collect();
    rows_of(records, a.0, a.1, obstacles)
        .into_iter()
        .filter_map(|x| {
            let y = b_rows.get(&(x.obstacles, x.map))?;
            Some((value(x)?, value(y)?))
        })
        .collect()
}

/// Per-map differences `a − b` of `value` ([`pairs_by_map`]).
pub fn paired_differences(
    records: &[EpisodeRecord],
    a: (&str, usize),
    b: (&str, usize),
    obstacles: Option<usize>,
    value: impl Fn(&EpisodeRecord) -> Option<f64>,
) -> Vec<f64> {
    pairs_by_map(records, a, b, obstacles, value)
        .iter()
        .map(|(x, y)| x - y)
        .collect()
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// A failure rate as a table cell: the percentage and its 95 % Wilson interval.
fn failure_cell(s: &Summary) -> String {
    format!(
        "{:.1} [{:.1}, {:.1}]",
        s.failure_pct, s.failure_low_pct, s.failure_high_pct
    )
}

/// A paired difference as a table cell: mean ± 95 % CI, with the number
/// of pairs when `count`.
fn paired_cell(d: &[f64], digits: usize, count: bool) -> String {
    if d.is_empty() {
        return " – |".into();
    }
    let (m, _, ci) = mean_std_ci(d);
    let pairs = if count {
        format!(" ({})", d.len())
    } else {
        String::new()
    };
    format!(" {m:+.digits$} ± {ci:.digits$}{pairs} |")
}

/// One per-count column group of the main table: its label, our value
/// from a summary, and the published value for count index 0..3 (none
/// for figures the paper does not give).
struct ColumnGroup {
    label: &'static str,
    ours: fn(&Summary) -> String,
    theirs: Option<fn(&PublishedRow, usize) -> String>,
}

const COLUMN_GROUPS: [ColumnGroup; 4] = [
    ColumnGroup {
        label: "reward",
        ours: |s| format!("{:.2} ± {:.2}", s.reward_mean, s.reward_std),
        theirs: Some(|r, i| format!("{:.2} ± {:.2}", r.reward_mean[i], r.reward_std[i])),
    },
    ColumnGroup {
        label: "fail %",
        ours: |s| format!("{:.0}", s.failure_pct),
        theirs: Some(|r, i| format!("{:.0}", r.failure_pct[i])),
    },
    ColumnGroup {
        label: "completion s",
        ours: |s| fmt_opt(s.completion_time_mean_s, 1),
        theirs: Some(|r, i| format!("{:.1}", r.completion_time_s[i])),
    },
    ColumnGroup {
        label: "restricted completion s",
        ours: |s| format!("{:.1}", s.completion_restricted_s),
        theirs: None,
    },
];

/// What the columns of the main table mean, for the line under its title.
const MAIN_TABLE_LEGEND: &str = "Reward: sum of normalised step rewards, mean ± std. Failure: collision or no coverage goal by t_max. Completion: simulated seconds to the coverage goal, the paper's rule: mean over the successful episodes only. Restricted completion: the same time with every failed episode counted at t_max, a mean that a planner cannot improve by failing (the paper gives none). Runtime: time of one recommender call (MPC excluded), mean: the calling thread's CPU time (wall time in rows made before commit 5efa88c).";

/// The summary of planner `p` at obstacle count `n`.
fn summary_of<'s>(summaries: &'s [Summary], p: &str, n: usize) -> Option<&'s Summary> {
    summaries
        .iter()
        .find(|s| s.planner == p && s.obstacles == n)
}

/// Renders `table.md`.
pub fn table_markdown(
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    summaries: &[Summary],
    provenance: &Provenance,
) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Table II reproduced: {} maps per obstacle count\n",
        manifest.maps
    );
    let _ = writeln!(
        t,
        "Ours first, the paper's published value in parentheses. {MAIN_TABLE_LEGEND}\n"
    );
    main_table(&mut t, manifest, summaries);
    let _ = writeln!(t, "\n## What the paper does not report\n");
    intervals(&mut t, manifest, summaries);
    paired_differences_to_baseline(&mut t, manifest, records);
    coverage_times(&mut t, manifest, summaries);
    against_compute(&mut t, manifest, records);
    safety_line(&mut t, records);
    run_section(&mut t, manifest, provenance);
    t
}

/// Header and rule of a table with one column per obstacle count.
fn per_count_header(t: &mut String, counts: &[usize]) {
    let cells: String = counts.iter().map(|n| format!(" n={n} |")).collect();
    let _ = writeln!(t, "| method |{cells}");
    let _ = writeln!(t, "|---|{}", "---|".repeat(counts.len()));
}

/// A table with one row per planner and one cell per obstacle count.
fn per_count_table(
    t: &mut String,
    manifest: &SweepManifest,
    summaries: &[Summary],
    cell: impl Fn(&Summary) -> String,
) {
    per_count_header(t, &manifest.obstacle_counts);
    for p in &manifest.planners {
        let cells: String = manifest
            .obstacle_counts
            .iter()
            .map(|&n| {
                format!(
                    " {} |",
                    summary_of(summaries, p, n).map_or("–".into(), &cell)
                )
            })
            .collect();
        let _ = writeln!(t, "| {p} |{cells}");
    }
}

/// The paper's Table II layout: ours beside the published value.
fn main_table(t: &mut String, manifest: &SweepManifest, summaries: &[Summary]) {
    let counts = &manifest.obstacle_counts;
    let published_index = |n: usize| (1..=3).contains(&n).then(|| n - 1);
    let mut header = String::from("| method |");
    let mut rule = String::from("|---|");
    for group in &COLUMN_GROUPS {
        for n in counts {
            let _ = write!(header, " {} n={n} |", group.label);
            rule.push_str("---|");
        }
    }
    header.push_str(" runtime s |");
    rule.push_str("---|");
    let _ = writeln!(t, "{header}\n{rule}");
    for p in &manifest.planners {
        let pubrow = published(p);
        let mut line = match pubrow {
            Some(_) => format!("| {p} |"),
            None => format!("| {p} {BEYOND_THE_PAPER} |"),
        };
        for group in &COLUMN_GROUPS {
            for &n in counts {
                let ours = summary_of(summaries, p, n).map_or("–".into(), group.ours);
                let theirs = pubrow
                    .zip(published_index(n))
                    .zip(group.theirs)
                    .map_or(String::new(), |((r, i), theirs)| {
                        format!(" ({})", theirs(r, i))
                    });
                let _ = write!(line, " {ours}{theirs} |");
            }
        }
        // The mean over every call of the row, as the compute table's.
        let rows: Vec<&Summary> = summaries.iter().filter(|s| &s.planner == p).collect();
        let calls: f64 = rows.iter().map(|s| s.calls as f64).sum();
        let runtime = rows
            .iter()
            .map(|s| s.runtime_mean_s * s.calls as f64)
            .sum::<f64>()
            / calls.max(1.0);
        let theirs = pubrow.map_or(String::new(), |r| format!(" ({})", r.runtime_s));
        let _ = writeln!(line, " {runtime:.2e}{theirs} |");
        t.push_str(&line);
    }
    if manifest.planners.iter().any(|p| published(p).is_none()) {
        let _ = writeln!(
            t,
            "\n{BEYOND_THE_PAPER} Beyond the paper's table: no published value."
        );
    }
}

/// The intervals of the reward, the failure rate and the restricted
/// completion time.
fn intervals(t: &mut String, manifest: &SweepManifest, summaries: &[Summary]) {
    let _ = writeln!(
        t,
        "95 % confidence interval of the mean reward (normal approximation):\n"
    );
    per_count_table(t, manifest, summaries, |s| {
        format!("{:.2} ± {:.2}", s.reward_mean, s.reward_ci95)
    });
    let _ = writeln!(t, "\nFailure rate, % [95 % Wilson interval]:\n");
    per_count_table(t, manifest, summaries, failure_cell);
    let _ = writeln!(
        t,
        "\nRestricted completion time (a failed episode counts at t_max), s, mean ± 95 % CI:\n"
    );
    per_count_table(t, manifest, summaries, |s| {
        format!(
            "{:.1} ± {:.1}",
            s.completion_restricted_s, s.completion_restricted_ci95_s
        )
    });
}

/// Paired reward and restricted completion-time differences to MCTS (or
/// the first planner) on shared maps.
fn paired_differences_to_baseline(
    t: &mut String,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
) {
    let Some(base) = manifest
        .planners
        .iter()
        .find(|p| *p == names::MCTS)
        .or(manifest.planners.first())
    else {
        return;
    };
    let t_max = time_limit_s(manifest, records);
    let counts = &manifest.obstacle_counts;
    type Value = Box<dyn Fn(&EpisodeRecord) -> Option<f64>>;
    let tables: [(String, usize, Value); 2] = [
        (
            format!("Paired reward difference to `{base}` on the same maps (mean ± 95 % CI; positive: more reward than `{base}`):"),
            2,
            Box::new(|r| Some(r.reward)),
        ),
        (
            format!("Paired restricted completion-time difference to `{base}` on the same maps, s (a failed episode counts at t_max; mean ± 95 % CI; negative: sooner than `{base}`):"),
            1,
            Box::new(move |r| Some(completion_or_t_max(r, t_max))),
        ),
    ];
    for (title, digits, value) in &tables {
        let _ = writeln!(t, "\n{title}\n");
        per_count_header(t, counts);
        for p in manifest.planners.iter().filter(|p| *p != base) {
            let cells: String = counts
                .iter()
                .map(|&n| {
                    let d = paired_differences(records, (p, 1), (base, 1), Some(n), value);
                    paired_cell(&d, *digits, false)
                })
                .collect();
            let _ = writeln!(t, "| {p} |{cells}");
        }
    }
}

/// Times to 90 % and 99 % coverage per planner and obstacle count.
fn coverage_times(t: &mut String, manifest: &SweepManifest, summaries: &[Summary]) {
    if summaries
        .iter()
        .all(|s| s.coverage_90_reached_pct.is_none())
    {
        return;
    }
    let level = |reached: Option<f64>, mean, median| {
        level_cell(reached.map(|reached_pct| LevelTime {
            reached_pct,
            median_s: median,
            restricted_mean_s: mean,
        }))
    };
    let _ = writeln!(t, "\nTime to 90 % / 99 % coverage (the share of the free belief cells seen at least once), s: restricted mean over [0, t_max] with the median in parentheses, both Kaplan–Meier (an episode that failed counts as not covered by t_max; one that reached the coverage goal first, and so stopped, is censored at its end); where fewer than half the episodes reached the level, the share that did. `plots/coverage.png` draws the curves:\n");
    per_count_table(t, manifest, summaries, |s| {
        format!(
            "{} / {}",
            level(
                s.coverage_90_reached_pct,
                s.coverage_90_restricted_s,
                s.coverage_90_median_s
            ),
            level(
                s.coverage_99_reached_pct,
                s.coverage_99_restricted_s,
                s.coverage_99_median_s
            )
        )
    });
}

/// What a row buys with its compute: its quality over all its episodes
/// (every obstacle count) against the time of its recommender calls.
#[derive(Debug, Clone, PartialEq)]
pub struct ComputePoint {
    pub planner: String,
    pub episodes: usize,
    /// Mean time of one recommender call, over all calls, s.
    pub runtime_mean_s: f64,
    pub reward_mean: f64,
    /// 95 % half-width of the mean reward (normal approximation).
    pub reward_ci95: f64,
    /// Restricted completion time ([`completion_or_t_max`]), mean and
    /// 95 % half-width, s.
    pub completion_restricted_s: f64,
    pub completion_restricted_ci95_s: f64,
    pub failure_pct: f64,
    /// 95 % Wilson interval of the failure rate, %.
    pub failure_low_pct: f64,
    pub failure_high_pct: f64,
}

/// One [`ComputePoint`] per row of the sweep that has episodes, in table order.
pub fn compute_points(manifest: &SweepManifest, records: &[EpisodeRecord]) -> Vec<ComputePoint> {
    let t_max = time_limit_s(manifest, records);
    manifest
        .planners
        .iter()
        .filter_map(|p| {
            let rows: Vec<&EpisodeRecord> = records.iter().filter(|r| &r.planner == p).collect();
            if rows.is_empty() {
                return None;
            }
            let rewards: Vec<f64> = rows.iter().map(|r| r.reward).collect();
            let (reward_mean, _, reward_ci95) = mean_std_ci(&rewards);
            let restricted: Vec<f64> = rows.iter().map(|r| completion_or_t_max(r, t_max)).collect();
            let (completion, _, completion_ci) = mean_std_ci(&restricted);
            let (failure_low_pct, failure_high_pct) = failure_interval_pct(&rows);
            Some(ComputePoint {
                planner: p.clone(),
                episodes: rows.len(),
                runtime_mean_s: mean_call_runtime_s(&rows),
                reward_mean,
                reward_ci95,
                completion_restricted_s: completion,
                completion_restricted_ci95_s: completion_ci,
                failure_pct: failure_pct(&rows),
                failure_low_pct,
                failure_high_pct,
            })
        })
        .collect()
}

fn against_compute(t: &mut String, manifest: &SweepManifest, records: &[EpisodeRecord]) {
    let _ = writeln!(t, "\nReward and restricted completion time against compute, every obstacle count pooled (runtime: mean time of one recommender call, the calling thread's CPU time (wall time in rows made before commit 5efa88c); reward and completion ± 95 % CI; failure [95 % Wilson interval]; `plots/compute.png`):\n");
    let _ = writeln!(
        t,
        "| method | episodes | runtime per call s | reward | restricted completion s | failure % |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|");
    for c in compute_points(manifest, records) {
        let _ = writeln!(
            t,
            "| {} | {} | {:.2e} | {:.2} ± {:.2} | {:.1} ± {:.1} | {:.1} [{:.1}, {:.1}] |",
            c.planner,
            c.episodes,
            c.runtime_mean_s,
            c.reward_mean,
            c.reward_ci95,
            c.completion_restricted_s,
            c.completion_restricted_ci95_s,
            c.failure_pct,
            c.failure_low_pct,
            c.failure_high_pct
        );
    }
}

fn safety_line(t: &mut String, records: &[EpisodeRecord]) {
    let collisions = records
        .iter()
        .filter(|r| r.outcome == Outcome::Collided)
        .count();
    let min_clearance = records
        .iter()
        .map(|r| r.min_clearance_m)
        .fold(f64::INFINITY, f64::min);
    let fallbacks: usize = records.iter().map(|r| r.mpc_fallbacks).sum();
    let mpc_mean = records.iter().map(|r| r.mpc_mean_s).sum::<f64>() / records.len().max(1) as f64;
    let mpc_iterations =
        records.iter().map(|r| r.mpc_iterations_mean).sum::<f64>() / records.len().max(1) as f64;
    let between_robots = records
        .iter()
        .filter_map(|r| r.min_robot_clearance_m)
        .reduce(f64::min)
        .map_or(String::new(), |c| format!(" (between robots: {c:.3} m)"));
    let _ = writeln!(t, "\nSafety: {collisions} collisions in {} episodes; smallest clearance {min_clearance:.3} m{between_robots}; {fallbacks} MPC fallbacks; mean MPC solve {:.2} ms ({mpc_iterations:.1} interior-point iterations per QP).", records.len(), mpc_mean * 1e3);
}

/// The scenario and every run that made the episodes.
fn run_section(t: &mut String, manifest: &SweepManifest, provenance: &Provenance) {
    let s = &manifest.scenario;
    let e = &s.experiment.episode;
    let _ = writeln!(t, "\n## Run\n");
    if manifest.source.is_random() {
        let _ = writeln!(
            t,
            "- scenario: `{}`, seed {}, obstacle counts {:?}, {} maps each, t_max {} s, β {}",
            s.name, s.seed, manifest.obstacle_counts, manifest.maps, e.t_max_s, e.coverage_beta
        );
    } else {
        let _ = writeln!(
            t,
            "- scenario: `{}`, seed {}, {} maps of {}, t_max {} s per {} m² to cover, β {}",
            s.name,
            s.seed,
            manifest.maps,
            manifest.source.family(s),
            e.t_max_s,
            e.t_max_reference_area_m2,
            e.coverage_beta
        );
    }
    let _ = writeln!(
        t,
        "- episodes made by (a sweep resumed across commits or machines lists each run):\n"
    );
    let _ = writeln!(
        t,
        "| commit | machine | threads | episodes | wall s | command |\n|---|---|---|---|---|---|"
    );
    for r in &provenance.runs {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {:.1} | `{}` |",
            r.commit, r.cpu, r.threads, r.episodes, r.wall_s, r.command
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn row(planner: &str, obstacles: usize, map: usize, reward: f64) -> EpisodeRecord {
        EpisodeRecord {
            planner: planner.into(),
            robots: 1,
            obstacles,
            map,
            map_hash: format!("{map:016x}"),
            outcome: Outcome::Succeeded {
                completion_time_s: 50.0,
            },
            reward,
            sim_time_s: 50.0,
            policy_steps: 100,
            runtime_mean_s: 0.0,
            runtime_max_s: 0.0,
            mpc_mean_s: 0.0,
            mpc_iterations_mean: 0.0,
            mpc_fallbacks: 0,
            entropy_ratio: 0.1,
            min_clearance_m: 0.1,
            min_robot_clearance_m: None,
            path_length_m: 10.0,
            robot_path_lengths_m: vec![10.0],
            coverage_times_s: [Some(40.0), None],
            coverage_paths_m: [Some(30.0), None],
            coverage_curve: Vec::new(),
            entropy_curve: Vec::new(),
            robot_coverage: Vec::new(),
        }
    }

    #[test]
    fn paired_differences_pair_the_same_map_only() {
        let records = [
            row("mcts", 1, 0, 20.0),
            row("greedy", 1, 0, 18.5),
            row("mcts", 1, 1, 19.0),
            row("greedy", 1, 1, 19.5),
            // No mcts episode on map 2, and another obstacle count: not paired.
            row("greedy", 1, 2, 10.0),
            row("mcts", 2, 0, 5.0),
        ];
        let reward = |r: &EpisodeRecord| Some(r.reward);
        let d = |n| paired_differences(&records, ("greedy", 1), ("mcts", 1), Some(n), reward);
        assert_eq!(d(1), [-1.5, 0.5]);
        assert_eq!(d(2), Vec::<f64>::new());
    }
}
