//! The team report: the per-row tables with one row per planner and team
//! size, then what teams and coordination buy, paired on the same maps,
//! and what each robot drove.

use std::fmt::Write as _;

use super::{
    against_compute, completion_or_t_max, coverage_times, distances, failure_interval_pct,
    failure_pct, intervals, main_table, paired_cell, paired_differences, pairs_by_map, rows_of,
    run_section, safety_line, Summary,
};
use crate::episode::EpisodeRecord;
use crate::provenance::Provenance;
use crate::recommender::names;
use crate::sweep::SweepManifest;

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
            robot_path_lengths_m: r.robot_paths_m(),
            ..r.clone()
        })
        .collect();
    (flat, rows)
}

/// Renders `table.md` of a team sweep: the per-row tables with one row per
/// planner and team size (`flat`, from [`rows_per_team`]), then what teams
/// and coordination buy, paired on the same maps, and the distances.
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
    let _ = writeln!(t, "Row `planner ×k`: a team of k robots, each with its own recommender and MPC, sharing one belief (docs/teams.md). Reward: the team's, the sum of normalised step rewards of the union of the robots' views (each step's information clipped as a single robot's), mean ± std. Failure: a collision (with an obstacle, a wall or a teammate) or no coverage goal by t_max. Completion: simulated seconds until the team reaches the coverage goal, mean over the successful episodes (the paper's rule). Restricted completion: the same with every failed episode counted at t_max. Runtime: time of one recommender call of one robot, mean: the calling thread's CPU time (wall time in rows made before commit 5efa88c).\n");
    main_table(&mut t, flat_manifest, flat_summaries);
    team_speedups(&mut t, manifest, records);
    coordination_gains(&mut t, manifest, records);
    super::comms::channel_tables(&mut t, manifest, records, &[]);
    distance_table(&mut t, manifest, records);
    let _ = writeln!(t, "\n## Every row\n");
    intervals(&mut t, flat_manifest, flat_summaries);
    coverage_times(&mut t, flat_manifest, flat_summaries);
    against_compute(&mut t, flat_manifest, flat_records);
    safety_line(&mut t, records);
    run_section(&mut t, manifest, provenance);
    t
}

/// The restricted completion time of a row ([`completion_or_t_max`]).
fn restricted(manifest: &SweepManifest) -> impl Fn(&EpisodeRecord) -> Option<f64> + Copy {
    let t_max = manifest.scenario.experiment.episode.t_max_s;
    move |r| Some(completion_or_t_max(r, t_max))
}

/// Each planner's restricted completion-time gain of every team over the
/// single robot, paired on the same maps (when the sweep has single robots).
pub(super) fn team_speedups(t: &mut String, manifest: &SweepManifest, records: &[EpisodeRecord]) {
    if !manifest.robots.contains(&1) {
        return;
    }
    let counts = &manifest.obstacle_counts;
    let value = restricted(manifest);
    let _ = writeln!(t, "\n## What a team buys\n");
    let _ = writeln!(t, "Restricted completion time of the single robot minus the team's, s, paired on the same maps, a failed episode counting at t_max (mean ± 95 % CI, pairs; positive: the team is sooner); the ratio of their restricted means (speed-up); and the failure rates, % [95 % Wilson interval]:\n");
    let cells: String = counts.iter().map(|n| format!(" n={n} |")).collect();
    let _ = writeln!(
        t,
        "| method |{cells} all | speed-up | fail % ×1 | fail % ×k |"
    );
    let _ = writeln!(t, "|---|{}---|---|---|---|", "---|".repeat(counts.len()));
    for p in &manifest.planners {
        for &k in manifest.robots.iter().filter(|&&k| k != 1) {
            let (single, team) = ((p.as_str(), 1), (p.as_str(), k));
            let cells: String = counts
                .iter()
                .map(|&n| {
                    paired_cell(
                        &paired_differences(records, single, team, Some(n), value),
                        1,
                        true,
                    )
                })
                .collect();
            let pairs = pairs_by_map(records, single, team, None, value);
            let all: Vec<f64> = pairs.iter().map(|(x, y)| x - y).collect();
            let mean_single: f64 = pairs.iter().map(|p| p.0).sum();
            let mean_team: f64 = pairs.iter().map(|p| p.1).sum();
            let fail = |(p, k): (&str, usize)| {
                let rows = rows_of(records, p, k, None);
                if rows.is_empty() {
                    return "–".to_string();
                }
                let (lo, hi) = failure_interval_pct(&rows);
                format!("{:.1} [{lo:.1}, {hi:.1}]", failure_pct(&rows))
            };
            let _ = writeln!(
                t,
                "| {} |{cells}{} ×{:.2} | {} | {} |",
                team_row(p, k),
                paired_cell(&all, 1, true),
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
/// against Dec-MCTS; rows under a radio are the channel tables' instead.
fn coordination_pairs(manifest: &SweepManifest) -> Vec<(&str, &str)> {
    let has = |p: &str| manifest.planners.iter().any(|q| q == p);
    let ablations = manifest.planners.iter().filter_map(|row| {
        let base = crate::planners::planner_of(row);
        let perfect = crate::planners::without_channel(row) == row;
        (base != row && perfect && has(base)).then_some((row.as_str(), base))
    });
    let dec_mcts =
        (has(names::MCTS) && has(names::DEC_MCTS)).then_some((names::MCTS, names::DEC_MCTS));
    ablations.chain(dec_mcts).collect()
}

/// For every pair of [`coordination_pairs`], the restricted completion
/// time the uncoordinated row loses against the coordinated one at each
/// team size, paired on the same maps.
pub(super) fn coordination_gains(
    t: &mut String,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
) {
    let ablations = coordination_pairs(manifest);
    if ablations.is_empty() {
        return;
    }
    let counts = &manifest.obstacle_counts;
    let value = restricted(manifest);
    let _ = writeln!(t, "\n## What coordination buys\n");
    let _ = writeln!(t, "Restricted completion time of the uncoordinated row minus the coordinated one's, s, at the same team size, paired on the same maps, a failed episode counting at t_max (mean ± 95 % CI, pairs; positive: coordination is sooner):\n");
    let cells: String = counts.iter().map(|n| format!(" n={n} |")).collect();
    let _ = writeln!(t, "| method | against |{cells} all |");
    let _ = writeln!(t, "|---|---|{}---|", "---|".repeat(counts.len()));
    for (row, base) in ablations {
        for &k in manifest.robots.iter().filter(|&&k| k != 1) {
            let (a, b) = ((row, k), (base, k));
            let cells: String = counts
                .iter()
                .map(|&n| paired_cell(&paired_differences(records, a, b, Some(n), value), 1, true))
                .collect();
            let all = paired_cell(&paired_differences(records, a, b, None, value), 1, true);
            let _ = writeln!(
                t,
                "| {} | {} |{cells}{all}",
                team_row(row, k),
                team_row(base, k)
            );
        }
    }
}

/// What each row's robots drove, every obstacle count pooled, beside its
/// restricted completion time.
pub(super) fn distance_table(t: &mut String, manifest: &SweepManifest, records: &[EpisodeRecord]) {
    let t_max = manifest.scenario.experiment.episode.t_max_s;
    let _ = writeln!(t, "\n## What the robots drove\n");
    let _ = writeln!(t, "Per episode, every obstacle count pooled, means: the team's total distance, one robot's, the longest robot path (the makespan in distance), the balance of work (longest over mean robot path; 1: all drove alike), the total over the single robot's (when the sweep has one), and the restricted completion time:\n");
    let _ = writeln!(t, "| method | total m | per robot m | longest m | balance | total / ×1 | restricted completion s |");
    let _ = writeln!(t, "|---|---|---|---|---|---|---|");
    for p in &manifest.planners {
        let single = rows_of(records, p, 1, None);
        let single_total = (!single.is_empty()).then(|| distances(&single).total_m);
        for &k in &manifest.robots {
            let rows = rows_of(records, p, k, None);
            if rows.is_empty() {
                continue;
            }
            let d = distances(&rows);
            let ratio = single_total.map_or("–".to_string(), |s| format!("{:.2}", d.total_m / s));
            let completion = rows
                .iter()
                .map(|r| completion_or_t_max(r, t_max))
                .sum::<f64>()
                / rows.len() as f64;
            let _ = writeln!(
                t,
                "| {} | {:.1} | {:.1} | {:.1} | {:.2} | {ratio} | {completion:.1} |",
                team_row(p, k),
                d.total_m,
                d.per_robot_m,
                d.longest_m,
                d.balance
            );
        }
    }
}
