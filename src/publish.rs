//! What a finished sweep leaves in its folder besides the rows: the
//! summary, the table and the figures, with traced reruns of map 0 for the
//! trajectory figures and animations of the rows [`DrawnRows`] picks.

use std::path::{Path, PathBuf};

use crate::config::ExperimentConfig;
use crate::control;
use crate::episode::EpisodeRecord;
use crate::outputs::{self, IncludedSource};
use crate::planners::{self, PlannerFiles};
use crate::provenance::Provenance;
use crate::sweep::SweepManifest;
use crate::util::write_atomic;
use crate::world::Scene;
use crate::{plots, report};

pub use crate::outputs::{PLOTS, SUMMARY, TABLE};

/// Where a traced episode is drawn: a PNG (with an SVG beside it) of its
/// end, a GIF of its policy steps, or both.
#[derive(Debug, Clone, Copy, Default)]
pub struct Drawings<'a> {
    pub figure: Option<&'a Path>,
    pub animation: Option<&'a Path>,
}

/// Which rows of a sweep get trajectory figures and animations of map 0:
/// a study of many variants of one planner would otherwise fill its
/// folder with drawings nobody needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum DrawnRows {
    /// Rows without settings: the shipped planners and policy files
    /// (`mcts`, `greedy`, `mine`), not `mcts:iterations=25`.
    #[default]
    Plain,
    /// Every row, variants included.
    All,
    /// No row: the charts only.
    None,
}

impl DrawnRows {
    /// Whether row `row` is drawn.
    pub fn includes(self, row: &str) -> bool {
        match self {
            Self::Plain => planners::planner_of(row) == row,
            Self::All => true,
            Self::None => false,
        }
    }
}

/// Runs `planner` on `scene` with the MPC, tracing it, and draws it;
/// returns its record and the files drawn.
pub fn draw_episode(
    scene: &Scene,
    config: &ExperimentConfig,
    planner: &str,
    files: &PlannerFiles,
    drawings: Drawings<'_>,
) -> anyhow::Result<(EpisodeRecord, Vec<PathBuf>)> {
    let (record, trace) =
        planners::run_episode(planner, control::names::MPC, files, scene, config, true)?;
    let trace = trace.expect("the episode was traced");
    let title = format!(
        "{planner}, {}: reward {:.2}, {}",
        scene.label,
        record.reward,
        record.outcome_in_words()
    );
    for path in [drawings.figure, drawings.animation].into_iter().flatten() {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)?;
        }
    }
    let mut drawn = Vec::new();
    if let Some(png) = drawings.figure {
        drawn.extend(plots::episode_figure(
            &png.with_extension(""),
            scene,
            &config.robot,
            &trace,
            &title,
        )?);
    }
    if let Some(gif) = drawings.animation {
        let short = format!("{planner}, {}", scene.label);
        plots::episode_animation(gif, scene, &config.robot, &trace, &short)?;
        drawn.push(gif.to_path_buf());
    }
    Ok((record, drawn))
}

/// Writes summary.csv, table.md and the figures of a finished sweep: the
/// sweep charts, and for the rows `drawn` picks (of those it can rerun)
/// the trajectory of map 0 of every obstacle count (as in the paper's
/// figures) and an animation of map 0 of the highest obstacle count.
/// Rows lent by the `included` folders get no drawings: their planner is
/// not the one here. What it writes is recorded in `outputs.json`
/// ([`outputs`]), and the figures of the report before are deleted first.
pub fn write_report(
    dir: &Path,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    files: &PlannerFiles,
    drawn: DrawnRows,
    included: Vec<IncludedSource>,
) -> anyhow::Result<()> {
    outputs::begin(dir)?;
    let lent: Vec<&str> = included
        .iter()
        .flat_map(|s| s.planners.keys().map(String::as_str))
        .collect();
    let own = Own {
        files,
        drawn,
        lent: &lent,
    };
    let mut written = vec![dir.join(SUMMARY), dir.join(TABLE)];
    let summaries = report::summarize(manifest, records);
    report::write_summary(&dir.join(SUMMARY), &summaries)?;
    let provenance = Provenance::read(dir)?;
    let plots_dir = dir.join(PLOTS);
    let family = report::is_family_sweep(manifest);
    if family || report::is_team_sweep(manifest) {
        // One row per planner and team size, for the charts and the team table.
        let (flat_manifest, flat_records) = report::rows_per_team(manifest, records);
        let flat_summaries = report::summarize(&flat_manifest, &flat_records);
        let flat = (
            &flat_manifest,
            flat_records.as_slice(),
            flat_summaries.as_slice(),
        );
        let table = if family {
            report::family_table_markdown(manifest, records, &provenance)
        } else {
            report::team_table_markdown(manifest, records, flat, &provenance)
        };
        write_atomic(&dir.join(TABLE), table.as_bytes())?;
        // A channel sweep's chart replaces the per-row charts, except the
        // coverage curves of a family of buildings.
        let channel = report::is_channel_sweep(manifest);
        if channel {
            written.extend(plots::channel_figures(&plots_dir, manifest, records)?);
        }
        if family || !channel {
            written.extend(plots::sweep_figures(
                &plots_dir,
                &flat_manifest,
                &flat_records,
                &flat_summaries,
            )?);
        }
        written.extend(if family {
            draw_family_episodes(&plots_dir, manifest, &own)?
        } else {
            draw_team_episodes(&plots_dir, manifest, &own)?
        });
    } else {
        write_atomic(
            &dir.join(TABLE),
            report::table_markdown(manifest, records, &summaries, &provenance).as_bytes(),
        )?;
        written.extend(plots::sweep_figures(
            &plots_dir, manifest, records, &summaries,
        )?);
        let counts = &manifest.obstacle_counts;
        let animated = counts.iter().max().copied();
        let figures = counts.iter().map(|&n| (1, n, animated == Some(n)));
        written.extend(draw_map0(
            &plots_dir,
            manifest,
            &own,
            figures,
            |p, _, n| format!("{p}_n{n}_map0"),
        )?);
    }
    outputs::finish(dir, &written, included)
}

/// Which rows of a report get drawings: those `drawn` picks that the
/// planner files here can rerun, and not the rows lent by another folder.
struct Own<'a> {
    files: &'a PlannerFiles,
    drawn: DrawnRows,
    lent: &'a [&'a str],
}

impl Own<'_> {
    fn draws(&self, row: &str) -> bool {
        self.files.knows(row) && self.drawn.includes(row) && !self.lent.contains(&row)
    }
}

/// Reruns map 0 of every row `own` draws for each (team size, obstacle
/// count, animated) of `which`, drawing its end (`trajectory_NAME.png`)
/// and, where asked, its animation (`episode_NAME.gif`), NAME from
/// `name(planner, robots, obstacles)`; returns the files drawn.
fn draw_map0(
    plots_dir: &Path,
    manifest: &SweepManifest,
    own: &Own<'_>,
    which: impl Iterator<Item = (usize, usize, bool)>,
    name: impl Fn(&str, usize, usize) -> String,
) -> anyhow::Result<Vec<PathBuf>> {
    let s = &manifest.scenario;
    let mut written = Vec::new();
    for (robots, n, animated) in which {
        let scene = manifest.source.scene(s, n, 0, robots)?;
        let rows = manifest.planners.iter().filter(|p| own.draws(p));
        for p in rows {
            let stem = name(p, robots, n);
            let figure = plots_dir.join(format!("trajectory_{stem}.png"));
            let animation = plots_dir.join(format!("episode_{stem}.gif"));
            let drawings = Drawings {
                figure: Some(&figure),
                animation: animated.then_some(animation.as_path()),
            };
            written.extend(draw_episode(&scene, &s.experiment, p, own.files, drawings)?.1);
        }
    }
    Ok(written)
}

/// The drawings of a team sweep: for every team size, map 0 of the
/// highest obstacle count, its end as a figure and, for the largest team,
/// its animation, every robot in its own colour.
fn draw_team_episodes(
    plots_dir: &Path,
    manifest: &SweepManifest,
    own: &Own<'_>,
) -> anyhow::Result<Vec<PathBuf>> {
    let Some(&n) = manifest.obstacle_counts.iter().max() else {
        return Ok(Vec::new());
    };
    let largest = manifest.robots.iter().max().copied();
    let figures = manifest.robots.iter().map(|&k| (k, n, largest == Some(k)));
    draw_map0(plots_dir, manifest, own, figures, |p, k, n| {
        format!("{p}_r{k}_n{n}_map0")
    })
}

/// The drawings of a family sweep: map 0 with every team size, its end as
/// a figure (an animation of a building is `render --animate`'s to make).
fn draw_family_episodes(
    plots_dir: &Path,
    manifest: &SweepManifest,
    own: &Own<'_>,
) -> anyhow::Result<Vec<PathBuf>> {
    let figures = manifest.robots.iter().map(|&k| (k, 0, false));
    draw_map0(plots_dir, manifest, own, figures, |p, k, _| {
        format!("{p}_r{k}_map0")
    })
}
