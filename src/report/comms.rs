//! The channel tables of a team sweep whose rows name a radio
//! (`greedy@range_m=5:line_of_sight=true`): every row against its planner
//! under the perfect channel and against independent MCTS under the same
//! channel, paired on the same maps, with what the team and each robot
//! came to know and how close the robots came.

use std::fmt::Write as _;

use super::{
    failure_interval_pct, failure_pct, paired_cell, paired_differences, rows_of, team::team_row,
};
use crate::episode::EpisodeRecord;
use crate::planners::without_channel;
use crate::recommender::names;
use crate::report::completion_or_t_max;
use crate::sweep::SweepManifest;

/// Whether some row of the sweep names a channel.
pub fn is_channel_sweep(manifest: &SweepManifest) -> bool {
    manifest.planners.iter().any(|p| channel_of(p).is_some())
}

/// How the `channel` quote names the perfect channel.
const PERFECT: &str = "perfect";

/// The channel of a row, the text after its `@`; `None` for the perfect channel.
fn channel_of(row: &str) -> Option<&str> {
    row.split_once('@').map(|(_, c)| c)
}

/// The independent planner a channel row is paired with: MCTS under the same channel.
fn independent_of(row: &str) -> String {
    match channel_of(row) {
        Some(channel) => format!("{}@{channel}", names::MCTS),
        None => names::MCTS.to_string(),
    }
}

/// The table, one row per planner row and team size (single robots
/// aside); with `channels`, only the rows under those channels (the text
/// after a row's `@`, or `perfect`).
pub(super) fn channel_tables(
    t: &mut String,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    channels: &[&str],
) {
    if !is_channel_sweep(manifest) {
        return;
    }
    let t_max = crate::report::time_limit_s(manifest, records);
    let value = move |r: &EpisodeRecord| Some(completion_or_t_max(r, t_max));
    // A family of buildings has no obstacle counts to split the gains by.
    let counts: &[usize] = if super::is_family_sweep(manifest) {
        &[]
    } else {
        &manifest.obstacle_counts
    };
    let has = |p: &str| manifest.planners.iter().any(|q| q == p);
    let limit = if super::is_family_sweep(manifest) {
        format!("the family's longest episode, {t_max:.0} s")
    } else {
        "t_max".to_string()
    };
    let _ = writeln!(t, "\n## The channel\n");
    let _ = writeln!(t, "Rows `planner@channel` run under the radio (docs/teams.md, \"The channel\"): each robot keeps its own belief and hears a teammate only over a link that stands (within `range_m`, not cut by a wall under `line_of_sight`), each beacon lost with probability `loss` and arriving `latency_periods` decision periods late; `radio` alone is the ideal radio, where everything arrives at once. Restricted completion: simulated seconds to the coverage goal, a failed episode counting at {limit} (mean). *Cost of the channel*: the row's restricted completion minus its planner's under the perfect channel, s, paired on the same maps (mean ± 95 % CI, pairs; positive: the channel costs time). *Coordination gain*: independent MCTS's restricted completion under the same channel minus the row's, s, paired, per obstacle count (random maps) and all (positive: coordinating is sooner). Coverage: the share of the free cells the team had seen at the end, and the share each robot knew of (its own and what it heard), means. Closest: the smallest distance between two robots' discs in any episode, m.\n");
    let per_count: String = counts.iter().map(|n| format!(" gain n={n} |")).collect();
    let _ = writeln!(
        t,
        "| row | restricted completion s | cost of the channel s |{per_count} gain all | coverage team / robot % | fail % | closest m |"
    );
    let _ = writeln!(
        t,
        "|---|---|---|{}---|---|---|---|",
        "---|".repeat(counts.len())
    );
    let picked =
        |row: &str| channels.is_empty() || channels.contains(&channel_of(row).unwrap_or(PERFECT));
    for row in manifest.planners.iter().filter(|r| picked(r)) {
        for &k in manifest.robots.iter().filter(|&&k| k != 1) {
            let rows = rows_of(records, row, k, None);
            if rows.is_empty() {
                continue;
            }
            let restricted = rows
                .iter()
                .map(|r| completion_or_t_max(r, t_max))
                .sum::<f64>()
                / rows.len() as f64;
            let perfect = without_channel(row);
            let cost = if channel_of(row).is_some() && has(perfect) {
                paired_cell(
                    &paired_differences(records, (row, k), (perfect, k), None, value),
                    1,
                    true,
                )
            } else {
                " – |".to_string()
            };
            let independent = independent_of(row);
            let gains: String = if independent != *row && has(&independent) {
                counts
                    .iter()
                    .map(Some)
                    .chain([None])
                    .map(|n| {
                        let d = paired_differences(
                            records,
                            (&independent, k),
                            (row, k),
                            n.copied(),
                            value,
                        );
                        paired_cell(&d, 1, true)
                    })
                    .collect()
            } else {
                " – |".repeat(counts.len() + 1)
            };
            let team_coverage = mean(
                rows.iter()
                    .map(|r| f64::from(r.coverage_curve.last().copied().unwrap_or(0)) / 10.0),
            );
            let known = rows
                .iter()
                .flat_map(|r| r.robot_coverage.iter().map(|c| 100.0 * c))
                .collect::<Vec<f64>>();
            let known = if known.is_empty() {
                "all".to_string()
            } else {
                format!("{:.1}", mean(known.into_iter()))
            };
            let (lo, hi) = failure_interval_pct(&rows);
            let closest = rows
                .iter()
                .filter_map(|r| r.min_robot_clearance_m)
                .fold(f64::INFINITY, f64::min);
            let _ = writeln!(
                t,
                "| {} | {restricted:.1} |{cost}{gains} {team_coverage:.1} / {known} | {:.1} [{lo:.1}, {hi:.1}] | {closest:.3} |",
                team_row(row, k),
                failure_pct(&rows)
            );
        }
    }
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}
