//! The report of a sweep over a family of buildings (a map file's draws or
//! a floor-plan family): the measures exploration benchmarks report, per
//! planner and team size. Times and distances to a coverage level are
//! censored (Kaplan–Meier): each map has its own timeout, growing with
//! the area to cover, and an episode that timed out without the level is
//! censored there, not dropped.

use std::fmt::Write as _;

use super::measures::level_cell;
use super::stats::{km_median, restricted_mean, wilson_interval, TimeToEvent};
use super::team::team_row;
use super::{mean_call_runtime_s, mean_std_ci, run_section, safety_line, LevelTime};
use crate::episode::{EpisodeRecord, Outcome, COVERAGE_LEVELS};
use crate::provenance::Provenance;
use crate::sweep::SweepManifest;

/// Whether a sweep is reported as a family of buildings.
pub fn is_family_sweep(manifest: &SweepManifest) -> bool {
    !manifest.source.is_random()
}

/// The horizon of the restricted means, s: the longest episode of the
/// family, so that every row of the table is measured over one interval.
pub fn family_horizon_s(records: &[EpisodeRecord]) -> f64 {
    records.iter().map(|r| r.sim_time_s).fold(0.0, f64::max)
}

/// Time to coverage level `level` of one episode: observed when reached;
/// otherwise censored at the episode's end, its own timeout for a timeout
/// (later coverage is unknown), and at the horizon for a collision (it
/// will never cover more).
fn time_event(r: &EpisodeRecord, level: usize, horizon_s: f64) -> TimeToEvent {
    match r.coverage_times_s[level] {
        Some(time_s) => TimeToEvent {
            time_s,
            observed: true,
        },
        None => TimeToEvent {
            time_s: if r.outcome == Outcome::Collided {
                horizon_s
            } else {
                r.sim_time_s
            },
            observed: false,
        },
    }
}

/// The team's distance driven to coverage level `level`: observed when
/// reached, otherwise censored at the distance driven by the episode's
/// end (collisions alike: no distance bound is known), m.
fn path_event(r: &EpisodeRecord, level: usize) -> TimeToEvent {
    match r.coverage_paths_m[level] {
        Some(path_m) => TimeToEvent {
            time_s: path_m,
            observed: true,
        },
        None => TimeToEvent {
            time_s: r.path_length_m,
            observed: false,
        },
    }
}

/// [`LevelTime`] of censored `events`: the share observed, the
/// Kaplan–Meier median and the restricted mean to `horizon`, both left
/// out when fewer than half reached the level.
fn level_of(events: &[TimeToEvent], horizon: f64) -> Option<LevelTime> {
    if events.is_empty() {
        return None;
    }
    let reached = events.iter().filter(|e| e.observed).count();
    let median_s = km_median(events);
    Some(LevelTime {
        reached_pct: 100.0 * reached as f64 / events.len() as f64,
        median_s,
        restricted_mean_s: median_s.map(|_| restricted_mean(events, horizon)),
    })
}

/// The Kaplan–Meier median time to coverage level `level` of `rows`, s
/// (censored as in the family's table); `None` when fewer than half
/// reached it.
pub(super) fn median_time_s(rows: &[&EpisodeRecord], level: usize, horizon_s: f64) -> Option<f64> {
    let events: Vec<TimeToEvent> = rows
        .iter()
        .map(|r| time_event(r, level, horizon_s))
        .collect();
    level_of(&events, horizon_s)?.median_s
}

/// The Kaplan–Meier median distance to a level, total and per robot, m;
/// left out, as the times are, when fewer than half reached the level.
fn path_cell(rows: &[&EpisodeRecord], level: usize, robots: usize) -> String {
    let events: Vec<TimeToEvent> = rows.iter().map(|r| path_event(r, level)).collect();
    let reached = events.iter().filter(|e| e.observed).count();
    match km_median(&events) {
        Some(m) if 2 * reached >= events.len() => format!("{m:.0} / {:.0}", m / robots as f64),
        _ => "–".into(),
    }
}

/// Renders the `table.md` of a family sweep.
pub fn family_table_markdown(
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    provenance: &Provenance,
) -> String {
    let s = &manifest.scenario;
    let family = manifest.source.family(s);
    let horizon_s = family_horizon_s(records);
    let goal_pct = 100.0 * s.experiment.episode.coverage_goal;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Exploring {family}: {} maps, teams of {:?}\n",
        manifest.maps, manifest.robots
    );
    let _ = writeln!(
        t,
        "Row `planner ×k`: a team of k robots (docs/teams.md) started by the rule `{}`, on {}. \
         Success: the coverage goal ({goal_pct:.0} % of the cells that a reachable pose sees, and the paper's entropy rule) \
         before the map's timeout, which grows with the area to cover. \
         Failure: a collision or a timeout, with the 95 % Wilson interval. \
         Time to 90 % / 99 % coverage (the share of the cells to cover seen at least once), s: the Kaplan–Meier restricted mean over [0, {horizon_s:.0} s] (the family's longest episode) \
         with the median in parentheses; an episode that timed out first is censored at its timeout, one that collided counts as never covering more; \
         where fewer than half the episodes reached the level, the share that did. \
         Distance to 99 %: the team's total and per robot, m, Kaplan–Meier median (censored at the distance driven). \
         Reward: the sum of normalised step rewards, mean ± std. Planning: time of one recommender call of one robot, mean: the calling thread's CPU time (wall time in rows made before commit 5efa88c).\n",
        s.experiment.team.start_rule.name(),
        family
    );
    family_table(&mut t, manifest, records);
    super::comms::channel_tables(&mut t, manifest, records, &[]);
    let _ = writeln!(
        t,
        "\n`plots/coverage.png`: the share covered against time, per row, its mean and the 10–90 % band over the maps, one panel per team size."
    );
    safety_line(&mut t, records);
    run_section(&mut t, manifest, provenance);
    t
}

/// The family's table: a row per planner and team size.
pub(super) fn family_table(t: &mut String, manifest: &SweepManifest, records: &[EpisodeRecord]) {
    let horizon_s = family_horizon_s(records);
    let _ = writeln!(
        t,
        "| method | episodes | fail % | collisions | time to 90 % s | time to 99 % s | distance to 99 % m | reward | planning ms |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|");
    for p in &manifest.planners {
        for &k in &manifest.robots {
            let rows: Vec<&EpisodeRecord> = records
                .iter()
                .filter(|r| r.planner == *p && r.robots == k)
                .collect();
            if rows.is_empty() {
                continue;
            }
            let failed = rows.iter().filter(|r| !r.outcome.succeeded()).count();
            let collided = rows
                .iter()
                .filter(|r| r.outcome == Outcome::Collided)
                .count();
            let (low, high) = wilson_interval(failed, rows.len());
            let times: Vec<String> = (0..COVERAGE_LEVELS.len())
                .map(|l| {
                    let events: Vec<TimeToEvent> =
                        rows.iter().map(|r| time_event(r, l, horizon_s)).collect();
                    level_cell(level_of(&events, horizon_s))
                })
                .collect();
            let rewards: Vec<f64> = rows.iter().map(|r| r.reward).collect();
            let (reward, std, _) = mean_std_ci(&rewards);
            let _ = writeln!(
                t,
                "| {} | {} | {:.0} [{:.0}, {:.0}] | {collided} | {} | {} | {} | {reward:.1} ± {std:.1} | {:.2} |",
                team_row(p, k),
                rows.len(),
                100.0 * failed as f64 / rows.len() as f64,
                100.0 * low,
                100.0 * high,
                times[0],
                times[1],
                path_cell(&rows, COVERAGE_LEVELS.len() - 1, k),
                1e3 * mean_call_runtime_s(&rows),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timeout_is_censored_at_its_own_end_and_a_collision_at_the_horizon() {
        let base = |outcome, sim_time_s| EpisodeRecord {
            outcome,
            sim_time_s,
            coverage_times_s: [None, None],
            ..super::super::tests::row("frontier", 0, 0, 1.0)
        };
        let timeout = time_event(&base(Outcome::TimedOut, 300.0), 1, 900.0);
        assert_eq!((timeout.time_s, timeout.observed), (300.0, false));
        let collision = time_event(&base(Outcome::Collided, 40.0), 1, 900.0);
        assert_eq!((collision.time_s, collision.observed), (900.0, false));
        let mut reached = base(Outcome::TimedOut, 300.0);
        reached.coverage_times_s[0] = Some(120.0);
        reached.coverage_paths_m[0] = Some(95.0);
        assert_eq!(time_event(&reached, 0, 900.0).time_s, 120.0);
        let path = path_event(&reached, 0);
        assert_eq!((path.time_s, path.observed), (95.0, true));
    }

    #[test]
    fn the_median_distance_is_shared_out_per_robot() {
        let row = |path| EpisodeRecord {
            coverage_paths_m: [None, Some(path)],
            ..super::super::tests::row("frontier", 0, 0, 1.0)
        };
        let rows = [row(90.0), row(120.0), row(150.0)];
        let refs: Vec<&EpisodeRecord> = rows.iter().collect();
        assert_eq!(path_cell(&refs, 1, 3), "120 / 40");
        // Two of three never reached it: no median distance.
        let unreached = EpisodeRecord {
            coverage_paths_m: [None, None],
            ..rows[0].clone()
        };
        let refs = [&rows[0], &unreached, &unreached];
        assert_eq!(path_cell(&refs, 1, 3), "–");
    }
}
