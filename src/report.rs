//! From episode rows to the paper-style report: `summary.csv` and `table.md`.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::episode::{EpisodeRecord, Outcome};
use crate::provenance::Provenance;
use crate::recommender::names;
use crate::sweep::SweepManifest;
use crate::util::write_atomic;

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

/// Normal quantile of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// Mean, sample standard deviation and 95 % half-width of the mean.
pub fn mean_std_ci(xs: &[f64]) -> (f64, f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, 0.0, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let std = var.sqrt();
    (mean, std, Z95 * std / n.sqrt())
}

/// The `q`-quantile (0..1) by linear interpolation.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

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
    /// Over successful episodes; empty when none succeeded.
    pub completion_time_mean_s: Option<f64>,
    /// Mean recommender call over all calls (of every robot), s.
    pub runtime_mean_s: f64,
    /// 95th percentile over episodes of the mean call, s.
    pub runtime_p95_s: f64,
}

pub fn summarize(manifest: &SweepManifest, records: &[EpisodeRecord]) -> Vec<Summary> {
    let mut out = Vec::new();
    for p in &manifest.planners {
        for (&k, &n) in manifest
            .robots
            .iter()
            .flat_map(|k| manifest.obstacle_counts.iter().map(move |n| (k, n)))
        {
            let rows: Vec<&EpisodeRecord> = records
                .iter()
                .filter(|r| &r.planner == p && r.robots == k && r.obstacles == n)
                .collect();
            if rows.is_empty() {
                continue;
            }
            let rewards: Vec<f64> = rows.iter().map(|r| r.reward).collect();
            let (mean, std, ci) = mean_std_ci(&rewards);
            let times: Vec<f64> = rows
                .iter()
                .filter_map(|r| r.outcome.completion_time_s())
                .collect();
            let per_episode: Vec<f64> = rows.iter().map(|r| r.runtime_mean_s).collect();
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
                runtime_p95_s: quantile(&per_episode, 0.95),
            });
        }
    }
    out
}

/// Percentage of `rows` that failed (collision or timeout).
fn failure_pct(rows: &[&EpisodeRecord]) -> f64 {
    100.0 * rows.iter().filter(|r| !r.outcome.succeeded()).count() as f64 / rows.len() as f64
}

/// Mean wall time of one recommender call over every call of `rows` (one
/// per robot and policy step), s (0 without calls).
fn mean_call_runtime_s(rows: &[&EpisodeRecord]) -> f64 {
    let calls_of = |r: &EpisodeRecord| r.policy_steps * r.robots;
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

/// Per-map reward differences `planner − baseline` on the maps both ran.
pub fn paired_differences(
    records: &[EpisodeRecord],
    planner: &str,
    baseline: &str,
    obstacles: usize,
) -> Vec<f64> {
    records
        .iter()
        .filter(|r| r.planner == planner && r.obstacles == obstacles)
        .filter_map(|r| {
            records
                .iter()
                .find(|b| b.planner == baseline && b.obstacles == obstacles && b.map == r.map)
                .map(|b| r.reward - b.reward)
        })
        .collect()
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// One per-count column group of the main table: its label, our value
/// from a summary, and the published value for count index 0..3.
struct ColumnGroup {
    label: &'static str,
    ours: fn(&Summary) -> String,
    theirs: fn(&PublishedRow, usize) -> String,
}

const COLUMN_GROUPS: [ColumnGroup; 3] = [
    ColumnGroup {
        label: "reward",
        ours: |s| format!("{:.2} ± {:.2}", s.reward_mean, s.reward_std),
        theirs: |r, i| format!("{:.2} ± {:.2}", r.reward_mean[i], r.reward_std[i]),
    },
    ColumnGroup {
        label: "fail %",
        ours: |s| format!("{:.0}", s.failure_pct),
        theirs: |r, i| format!("{:.0}", r.failure_pct[i]),
    },
    ColumnGroup {
        label: "completion s",
        ours: |s| fmt_opt(s.completion_time_mean_s, 1),
        theirs: |r, i| format!("{:.1}", r.completion_time_s[i]),
    },
];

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
    let _ = writeln!(t, "Ours first, the paper's published value in parentheses. Reward: sum of normalised step rewards, mean ± std. Failure: collision or no coverage by t_max. Completion: simulated seconds to the coverage goal, mean over successes. Runtime: wall time of one recommender call (MPC excluded), mean.\n");
    main_table(&mut t, manifest, summaries);
    let _ = writeln!(t, "\n## What the paper does not report\n");
    confidence_intervals(&mut t, manifest, summaries);
    paired_differences_to_baseline(&mut t, manifest, records);
    reward_against_compute(&mut t, manifest, records);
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
                    .map_or(String::new(), |(r, i)| {
                        format!(" ({})", (group.theirs)(r, i))
                    });
                let _ = write!(line, " {ours}{theirs} |");
            }
        }
        let rows: Vec<&Summary> = summaries.iter().filter(|s| &s.planner == p).collect();
        let calls: f64 = rows.iter().map(|s| s.episodes as f64).sum();
        let runtime = rows
            .iter()
            .map(|s| s.runtime_mean_s * s.episodes as f64)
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

fn confidence_intervals(t: &mut String, manifest: &SweepManifest, summaries: &[Summary]) {
    let counts = &manifest.obstacle_counts;
    let _ = writeln!(
        t,
        "95 % confidence interval of the mean reward (normal approximation):\n"
    );
    per_count_header(t, counts);
    for p in &manifest.planners {
        let cells: String = counts
            .iter()
            .map(|&n| {
                summary_of(summaries, p, n).map_or(" – |".into(), |s| {
                    format!(" {:.2} ± {:.2} |", s.reward_mean, s.reward_ci95)
                })
            })
            .collect();
        let _ = writeln!(t, "| {p} |{cells}");
    }
}

/// Paired reward differences to MCTS (or the first planner) on shared maps.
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
    let counts = &manifest.obstacle_counts;
    let _ = writeln!(t, "\nPaired reward difference to `{base}` on the same maps (mean ± 95 % CI; positive: better than `{base}`):\n");
    per_count_header(t, counts);
    for p in manifest.planners.iter().filter(|p| *p != base) {
        let cells: String = counts
            .iter()
            .map(|&n| {
                let d = paired_differences(records, p, base, n);
                if d.is_empty() {
                    " – |".to_string()
                } else {
                    let (m, _, ci) = mean_std_ci(&d);
                    format!(" {m:+.2} ± {ci:.2} |")
                }
            })
            .collect();
        let _ = writeln!(t, "| {p} |{cells}");
    }
}

/// What a row buys with its compute: its quality over all its episodes
/// (every obstacle count) against the wall time of its recommender calls.
#[derive(Debug, Clone, PartialEq)]
pub struct ComputePoint {
    pub planner: String,
    pub episodes: usize,
    /// Mean wall time of one recommender call, over all calls, s.
    pub runtime_mean_s: f64,
    pub reward_mean: f64,
    /// 95 % half-width of the mean reward (normal approximation).
    pub reward_ci95: f64,
    pub failure_pct: f64,
    /// 95 % half-width of the failure rate (normal approximation), points.
    pub failure_ci95_pct: f64,
}

/// One [`ComputePoint`] per row of the sweep that has episodes, in table order.
pub fn compute_points(manifest: &SweepManifest, records: &[EpisodeRecord]) -> Vec<ComputePoint> {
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
            let failure_pct = failure_pct(&rows);
            let failed = failure_pct / 100.0;
            Some(ComputePoint {
                planner: p.clone(),
                episodes: rows.len(),
                runtime_mean_s: mean_call_runtime_s(&rows),
                reward_mean,
                reward_ci95,
                failure_pct,
                failure_ci95_pct: 100.0
                    * Z95
                    * (failed * (1.0 - failed) / rows.len() as f64).sqrt(),
            })
        })
        .collect()
}

fn reward_against_compute(t: &mut String, manifest: &SweepManifest, records: &[EpisodeRecord]) {
    let _ = writeln!(t, "\nReward against compute, every obstacle count pooled (runtime: mean wall time of one recommender call; ± 95 % CI, normal approximation; `plots/compute.png`):\n");
    let _ = writeln!(
        t,
        "| method | episodes | runtime per call s | reward | failure % |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|");
    for c in compute_points(manifest, records) {
        let _ = writeln!(
            t,
            "| {} | {} | {:.2e} | {:.2} ± {:.2} | {:.1} ± {:.1} |",
            c.planner,
            c.episodes,
            c.runtime_mean_s,
            c.reward_mean,
            c.reward_ci95,
            c.failure_pct,
            c.failure_ci95_pct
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

/// Whether a sweep's report is the team report: it sweeps a team size
/// other than the single robot.
pub fn is_team_sweep(manifest: &SweepManifest) -> bool {
    manifest.robots != [1]
}

/// The name of planner row `planner` with a team of `robots` in the
/// team report's tables and charts.
pub fn team_row(planner: &str, robots: usize) -> String {
    format!("{planner} ×{robots}")
}

/// The sweep seen with one row per planner and team size
/// ([`team_row`]), each as if it were a planner of its own, so that the
/// per-row tables and charts read teams unchanged.
pub fn rows_per_team(
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
) -> (SweepManifest, Vec<EpisodeRecord>) {
    let planners = manifest
        .planners
        .iter()
        .flat_map(|p| manifest.robots.iter().map(move |&k| team_row(p, k)))
        .collect();
    let flat = SweepManifest {
        planners,
        robots: vec![1],
        ..manifest.clone()
    };
    let rows = records
        .iter()
        .map(|r| EpisodeRecord {
            planner: team_row(&r.planner, r.robots),
            robots: 1,
            ..r.clone()
        })
        .collect();
    (flat, rows)
}

/// The completion times of rows `a` and `b` (planner, team size), s, on
/// the maps (of count `obstacles`, or every count) where both reached the goal.
fn completion_pairs(
    records: &[EpisodeRecord],
    a: (&str, usize),
    b: (&str, usize),
    obstacles: Option<usize>,
) -> Vec<(f64, f64)> {
    let row = |r: &EpisodeRecord, (p, k): (&str, usize)| {
        r.planner == p && r.robots == k && obstacles.is_none_or(|n| r.obstacles == n)
    };
    let b_rows: HashMap<(usize, usize), &EpisodeRecord> = records
        .iter()
        .filter(|y| row(y, b))
        .map(|y| ((y.obstacles, y.map), y))
        .collect();
    records
        .iter()
        .filter(|x| row(x, a))
        .filter_map(|x| {
            let y = b_rows.get(&(x.obstacles, x.map))?;
            Some((
                x.outcome.completion_time_s()?,
                y.outcome.completion_time_s()?,
            ))
        })
        .collect()
}

/// Paired completion-time differences `a − b`, s ([`completion_pairs`]).
fn paired_completion(
    records: &[EpisodeRecord],
    a: (&str, usize),
    b: (&str, usize),
    obstacles: Option<usize>,
) -> Vec<f64> {
    completion_pairs(records, a, b, obstacles)
        .iter()
        .map(|(x, y)| x - y)
        .collect()
}

/// A paired difference as a table cell: mean ± 95 % CI and how many pairs.
fn paired_cell(d: &[f64]) -> String {
    if d.is_empty() {
        return " – |".into();
    }
    let (m, _, ci) = mean_std_ci(d);
    format!(" {m:+.1} ± {ci:.1} ({}) |", d.len())
}

/// Renders `table.md` of a team sweep: the per-row tables with one row per
/// planner and team size (`flat`, from [`rows_per_team`]), then what teams
/// and coordination buy, paired on the same maps.
pub fn team_table_markdown(
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    flat: (&SweepManifest, &[EpisodeRecord], &[Summary]),
    provenance: &Provenance,
) -> String {
    let (flat_manifest, flat_records, flat_summaries) = flat;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Teams of robots: {} maps per obstacle count, teams of {:?}\n",
        manifest.maps, manifest.robots
    );
    let _ = writeln!(t, "Row `planner ×k`: a team of k robots, each with its own recommender and MPC, sharing one belief (docs/teams.md). Reward: the team's, the sum of normalised step rewards of the union of the robots' views, mean ± std. Failure: a collision (with an obstacle, a wall or a teammate) or no coverage by t_max. Completion: simulated seconds until the team reaches the coverage goal, mean over successes. Runtime: wall time of one recommender call of one robot, mean.\n");
    main_table(&mut t, flat_manifest, flat_summaries);
    team_speedups(&mut t, manifest, records);
    coordination_gains(&mut t, manifest, records);
    let _ = writeln!(t, "\n## Every row\n");
    confidence_intervals(&mut t, flat_manifest, flat_summaries);
    reward_against_compute(&mut t, flat_manifest, flat_records);
    safety_line(&mut t, records);
    run_section(&mut t, manifest, provenance);
    t
}

/// Each planner's completion-time gain of every team over the single
/// robot, paired on the same maps (when the sweep has single robots).
fn team_speedups(t: &mut String, manifest: &SweepManifest, records: &[EpisodeRecord]) {
    if !manifest.robots.contains(&1) {
        return;
    }
    let counts = &manifest.obstacle_counts;
    let _ = writeln!(t, "\n## What a team buys\n");
    let _ = writeln!(t, "Completion time of the single robot minus the team's, s, paired on the maps where both reached the goal (mean ± 95 % CI, pairs; positive: the team is sooner), the ratio of their mean completion times over those pairs, and the failure rates over all maps:\n");
    let cells: String = counts.iter().map(|n| format!(" n={n} |")).collect();
    let _ = writeln!(t, "| method |{cells} all | speed-up | fail % ×1 → ×k |");
    let _ = writeln!(t, "|---|{}---|---|---|", "---|".repeat(counts.len()));
    for p in &manifest.planners {
        for &k in manifest.robots.iter().filter(|&&k| k != 1) {
            let (single, team) = ((p.as_str(), 1), (p.as_str(), k));
            let cells: String = counts
                .iter()
                .map(|&n| paired_cell(&paired_completion(records, single, team, Some(n))))
                .collect();
            let pairs = completion_pairs(records, single, team, None);
            let all: Vec<f64> = pairs.iter().map(|(x, y)| x - y).collect();
            let n = pairs.len().max(1) as f64;
            let mean_single = pairs.iter().map(|p| p.0).sum::<f64>() / n;
            let mean_team = pairs.iter().map(|p| p.1).sum::<f64>() / n;
            let fail = |key: (&str, usize)| {
                let rows: Vec<&EpisodeRecord> = records
                    .iter()
                    .filter(|r| r.planner == key.0 && r.robots == key.1)
                    .collect();
                if rows.is_empty() {
                    f64::NAN
                } else {
                    failure_pct(&rows)
                }
            };
            let _ = writeln!(
                t,
                "| {} |{cells}{} ×{:.2} | {:.1} → {:.1} |",
                team_row(p, k),
                paired_cell(&all),
                mean_single / mean_team,
                fail(single),
                fail(team)
            );
        }
    }
}

/// The pairs (uncoordinated row, coordinated row) of a sweep: every row
/// that is another row with settings changed (an ablation, e.g.
/// `frontier:assignment=none` against `frontier`), and independent MCTS
/// against Dec-MCTS.
fn coordination_pairs(manifest: &SweepManifest) -> Vec<(&str, &str)> {
    let has = |p: &str| manifest.planners.iter().any(|q| q == p);
    let ablations = manifest.planners.iter().filter_map(|row| {
        let base = crate::planners::planner_of(row);
        (base != row && has(base)).then_some((row.as_str(), base))
    });
    let dec_mcts =
        (has(names::MCTS) && has(names::DEC_MCTS)).then_some((names::MCTS, names::DEC_MCTS));
    ablations.chain(dec_mcts).collect()
}

/// For every pair of [`coordination_pairs`], the completion time the
/// uncoordinated row loses against the coordinated one at each team size,
/// paired on the same maps.
fn coordination_gains(t: &mut String, manifest: &SweepManifest, records: &[EpisodeRecord]) {
    let ablations = coordination_pairs(manifest);
    if ablations.is_empty() {
        return;
    }
    let counts = &manifest.obstacle_counts;
    let _ = writeln!(t, "\n## What coordination buys\n");
    let _ = writeln!(t, "Completion time of the uncoordinated row minus the coordinated one's, s, at the same team size, paired on the maps where both reached the goal (mean ± 95 % CI, pairs; positive: coordination is sooner):\n");
    let cells: String = counts.iter().map(|n| format!(" n={n} |")).collect();
    let _ = writeln!(t, "| method | against |{cells} all |");
    let _ = writeln!(t, "|---|---|{}---|", "---|".repeat(counts.len()));
    for (row, base) in ablations {
        for &k in manifest.robots.iter().filter(|&&k| k != 1) {
            let (a, b) = ((row, k), (base, k));
            let cells: String = counts
                .iter()
                .map(|&n| paired_cell(&paired_completion(records, a, b, Some(n))))
                .collect();
            let all = paired_cell(&paired_completion(records, a, b, None));
            let _ = writeln!(
                t,
                "| {} | {} |{cells}{all}",
                team_row(row, k),
                team_row(base, k)
            );
        }
    }
}

/// The scenario and every run that made the episodes.
fn run_section(t: &mut String, manifest: &SweepManifest, provenance: &Provenance) {
    let s = &manifest.scenario;
    let _ = writeln!(t, "\n## Run\n");
    let _ = writeln!(
        t,
        "- scenario: `{}`, seed {}, obstacle counts {:?}, {} maps each, t_max {} s, β {}",
        s.name,
        s.seed,
        manifest.obstacle_counts,
        manifest.maps,
        s.experiment.episode.t_max_s,
        s.experiment.episode.coverage_beta
    );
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

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn mean_std_and_interval_match_hand_values() {
        // Mean 5, squared deviations 32 over n − 1 = 7.
        let (mean, std, ci) = mean_std_ci(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!(close(mean, 5.0));
        assert!(close(std, (32.0f64 / 7.0).sqrt()));
        assert!(close(
            ci,
            1.959_963_984_540_054 * (32.0f64 / 7.0).sqrt() / 8.0f64.sqrt()
        ));
        assert!((ci - 1.481_593_509).abs() < 1e-9);
        assert_eq!(mean_std_ci(&[3.0]), (3.0, 0.0, 0.0));
        assert!(mean_std_ci(&[]).0.is_nan());
    }

    #[test]
    fn quantiles_interpolate_between_sorted_values() {
        let xs = [4.0, 1.0, 3.0, 2.0];
        for (q, want) in [
            (0.0, 1.0),
            (0.25, 1.75),
            (0.5, 2.5),
            (0.95, 3.85),
            (1.0, 4.0),
        ] {
            assert!(
                close(quantile(&xs, q), want),
                "q = {q}: {}",
                quantile(&xs, q)
            );
        }
        assert!(quantile(&[], 0.5).is_nan());
    }

    fn row(planner: &str, obstacles: usize, map: usize, reward: f64) -> EpisodeRecord {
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
        assert_eq!(
            paired_differences(&records, "greedy", "mcts", 1),
            [-1.5, 0.5]
        );
        assert_eq!(
            paired_differences(&records, "greedy", "mcts", 2),
            Vec::<f64>::new()
        );
    }
}
