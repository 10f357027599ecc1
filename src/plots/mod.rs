//! Figures of a sweep (PNG and SVG, with `plotters`) and of single episodes
//! in the style of the paper's Figs. 3–4.

use std::path::Path;
use std::sync::Once;

use anyhow::anyhow;
use plotters::prelude::*;

use plotters::coord::Shift;

mod gif;
use gif::GifWriter;

use crate::belief::{entropy_bits, probability, BeliefMap};
use crate::config::RobotConfig;
use crate::episode::{EpisodeRecord, Frame, Trace};
use crate::geometry::Vec2;
use crate::report::{published, quantile, Summary};
use crate::sweep::SweepManifest;
use crate::world::Scene;

static FONT: Once = Once::new();

/// Text is drawn with a font shipped in the repository, so figures look the
/// same on machines without system fonts.
pub fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .unwrap_or_else(|_| panic!("the shipped font is a valid TTF"));
    });
}

const SIZE: (u32, u32) = (900, 560);
const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Draws the chart macro `$draw` into `$stem.png` and `$stem.svg`.
macro_rules! both {
    ($stem:expr, $size:expr, $draw:ident) => {{
        register_font();
        let png = $stem.with_extension("png");
        {
            let root = BitMapBackend::new(&png, $size).into_drawing_area();
            let drawn: DrawResult<BitMapBackend<'_>> = (|| $draw!(&root))();
            drawn.map_err(|e| anyhow!("cannot draw {}: {e}", png.display()))?;
            root.present()
                .map_err(|e| anyhow!("cannot write {}: {e}", png.display()))?;
        }
        let svg = $stem.with_extension("svg");
        let root = SVGBackend::new(&svg, $size).into_drawing_area();
        let drawn: DrawResult<SVGBackend<'_>> = (|| $draw!(&root))();
        drawn.map_err(|e| anyhow!("cannot draw {}: {e}", svg.display()))?;
        root.present()
            .map_err(|e| anyhow!("cannot write {}: {e}", svg.display()))?;
    }};
}

/// Horizontal position of planner `j` of `planners` in group `i` (0-based).
fn slot(i: usize, j: usize, planners: usize) -> f64 {
    let width = 0.7 / planners as f64;
    i as f64 + 1.0 + (j as f64 - (planners as f64 - 1.0) / 2.0) * width
}

/// Writes reward, failure, completion-time and runtime figures into `dir`.
pub fn sweep_figures(
    dir: &Path,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    summaries: &[Summary],
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    let planners = &manifest.planners;
    let counts = &manifest.obstacle_counts;
    let get = |p: &str, n: usize| {
        summaries
            .iter()
            .find(|s| s.planner == p && s.obstacles == n)
    };
    let x_range = 0.5..counts.len() as f64 + 0.5;
    let x_label = |x: &f64| {
        let i = x.round() as i64 - 1;
        if (x - x.round()).abs() < 1e-6 && i >= 0 && (i as usize) < counts.len() {
            format!("{} obstacles", counts[i as usize])
        } else {
            String::new()
        }
    };

    // Reward: mean ± std, the paper's mean as a cross.
    let (lo, hi) = summaries
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (
                lo.min(s.reward_mean - s.reward_std),
                hi.max(s.reward_mean + s.reward_std),
            )
        });
    let (lo, hi) = (lo.min(14.0).floor(), hi.max(22.0).ceil());
    macro_rules! reward_chart {
        ($root:expr) => {{
            let root = $root;
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(root)
                .caption("Episode reward (mean ± std; × = paper)", ("sans-serif", 22))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(50)
                .build_cartesian_2d(x_range.clone(), lo..hi)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(counts.len() * 2 + 1)
                .x_label_formatter(&x_label)
                .y_desc("reward")
                .draw()?;
            for (j, p) in planners.iter().enumerate() {
                let color = PALETTE[j % PALETTE.len()];
                let bars: Vec<_> = counts
                    .iter()
                    .enumerate()
                    .filter_map(|(i, &n)| get(p, n).map(|s| (slot(i, j, planners.len()), s)))
                    .collect();
                chart
                    .draw_series(bars.iter().map(|(x, s)| {
                        ErrorBar::new_vertical(
                            *x,
                            s.reward_mean - s.reward_std,
                            s.reward_mean,
                            s.reward_mean + s.reward_std,
                            color.filled(),
                            10,
                        )
                    }))?
                    .label(p.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled())
                    });
                if let Some(r) = published(p) {
                    chart.draw_series(
                        counts
                            .iter()
                            .enumerate()
                            .filter(|(_, &n)| (1..=3).contains(&n))
                            .map(|(i, &n)| {
                                Cross::new(
                                    (slot(i, j, planners.len()), r.reward_mean[n - 1]),
                                    6,
                                    color.stroke_width(2),
                                )
                            }),
                    )?;
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
            Ok(())
        }};
    }
    both!(dir.join("reward"), SIZE, reward_chart);

    // Failure %: bars, the paper's value as a cross.
    macro_rules! failure_chart {
        ($root:expr) => {{
            let root = $root;
            root.fill(&WHITE)?;
            let top = summaries.iter().map(|s| s.failure_pct).fold(10.0, f64::max) * 1.15;
            let mut chart = ChartBuilder::on(root)
                .caption(
                    "Failures (collision or timeout), %  (× = paper)",
                    ("sans-serif", 22),
                )
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(50)
                .build_cartesian_2d(x_range.clone(), 0.0..top)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(counts.len() * 2 + 1)
                .x_label_formatter(&x_label)
                .y_desc("% of episodes")
                .draw()?;
            let w = 0.35 / planners.len() as f64;
            for (j, p) in planners.iter().enumerate() {
                let color = PALETTE[j % PALETTE.len()];
                chart
                    .draw_series(counts.iter().enumerate().filter_map(|(i, &n)| {
                        get(p, n).map(|s| {
                            let x = slot(i, j, planners.len());
                            Rectangle::new([(x - w, 0.0), (x + w, s.failure_pct)], color.filled())
                        })
                    }))?
                    .label(p.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled())
                    });
                if let Some(r) = published(p) {
                    chart.draw_series(
                        counts
                            .iter()
                            .enumerate()
                            .filter(|(_, &n)| (1..=3).contains(&n))
                            .map(|(i, &n)| {
                                Cross::new(
                                    (slot(i, j, planners.len()), r.failure_pct[n - 1]),
                                    6,
                                    BLACK.stroke_width(2),
                                )
                            }),
                    )?;
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
            Ok(())
        }};
    }
    both!(dir.join("failure"), SIZE, failure_chart);

    // Completion time: box (quartiles), median, whiskers to min and max.
    let times = |p: &str, n: usize| -> Vec<f64> {
        records
            .iter()
            .filter(|r| r.planner == p && r.obstacles == n)
            .filter_map(|r| r.completion_time_s)
            .collect()
    };
    let t_max = manifest.scenario.experiment.episode.t_max_s;
    macro_rules! completion_chart {
        ($root:expr) => {{
            let root = $root;
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(root)
                .caption(
                    "Time to the coverage goal, successful episodes (s)",
                    ("sans-serif", 22),
                )
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(50)
                .build_cartesian_2d(x_range.clone(), 0.0..t_max)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(counts.len() * 2 + 1)
                .x_label_formatter(&x_label)
                .y_desc("simulated s")
                .draw()?;
            let w = 0.3 / planners.len() as f64;
            for (j, p) in planners.iter().enumerate() {
                let color = PALETTE[j % PALETTE.len()];
                let mut boxes = Vec::new();
                for (i, &n) in counts.iter().enumerate() {
                    let t = times(p, n);
                    if t.is_empty() {
                        continue;
                    }
                    let x = slot(i, j, planners.len());
                    let (q1, q2, q3) = (quantile(&t, 0.25), quantile(&t, 0.5), quantile(&t, 0.75));
                    let (min, max) = (quantile(&t, 0.0), quantile(&t, 1.0));
                    boxes.push((x, q1, q2, q3, min, max));
                }
                chart
                    .draw_series(boxes.iter().map(|&(x, q1, _, q3, _, _)| {
                        Rectangle::new([(x - w, q1), (x + w, q3)], color.mix(0.5).filled())
                    }))?
                    .label(p.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled())
                    });
                chart.draw_series(boxes.iter().map(|&(x, _, q2, _, _, _)| {
                    PathElement::new(vec![(x - w, q2), (x + w, q2)], BLACK.stroke_width(2))
                }))?;
                chart.draw_series(boxes.iter().map(|&(x, _, _, _, min, max)| {
                    PathElement::new(vec![(x, min), (x, max)], color.stroke_width(1))
                }))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
            Ok(())
        }};
    }
    both!(dir.join("completion_time"), SIZE, completion_chart);

    // Runtime per call, log axis; the paper's Python runtimes as crosses.
    let runtime = |p: &str| -> f64 {
        let rows: Vec<&Summary> = summaries.iter().filter(|s| s.planner == p).collect();
        rows.iter().map(|s| s.runtime_mean_s).sum::<f64>() / rows.len().max(1) as f64
    };
    macro_rules! runtime_chart {
        ($root:expr) => {{
            let root = $root;
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(root)
                .caption(
                    "Recommender runtime per call, s (log; × = paper, Python)",
                    ("sans-serif", 22),
                )
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .build_cartesian_2d(
                    0.5..planners.len() as f64 + 0.5,
                    (1e-7f64..10.0).log_scale(),
                )?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(planners.len() * 2 + 1)
                .x_label_formatter(&|x: &f64| {
                    let i = x.round() as i64 - 1;
                    if (x - x.round()).abs() < 1e-6 && i >= 0 && (i as usize) < planners.len() {
                        planners[i as usize].clone()
                    } else {
                        String::new()
                    }
                })
                .y_label_formatter(&|y: &f64| format!("{y:.0e}"))
                .draw()?;
            for (j, p) in planners.iter().enumerate() {
                let color = PALETTE[j % PALETTE.len()];
                let x = j as f64 + 1.0;
                let ours = runtime(p).max(1e-7);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.2, 1e-7), (x + 0.2, ours)],
                    color.filled(),
                )))?;
                if let Some(r) = published(p) {
                    chart.draw_series(std::iter::once(Cross::new(
                        (x, r.runtime_s),
                        8,
                        BLACK.stroke_width(3),
                    )))?;
                }
            }
            Ok(())
        }};
    }
    both!(dir.join("runtime"), SIZE, runtime_chart);
    Ok(())
}

/// What one picture of an episode shows.
struct EpisodeView<'a> {
    title: &'a str,
    belief: Option<&'a BeliefMap>,
    /// The path so far.
    path: &'a [Vec2],
    /// The references so far.
    references: &'a [Vec2],
    /// The robot, its reference, the MPC's plan and the cells it saw, in an animation frame.
    now: Option<&'a Frame>,
}

const PATH_COLOR: RGBColor = RGBColor(31, 119, 180);
const REFERENCE_COLOR: RGBColor = RGBColor(255, 127, 14);
const SEEN_COLOR: RGBColor = RGBColor(255, 215, 0);
const PLAN_COLOR: RGBColor = RGBColor(148, 103, 189);
/// Points of the polygon that draws the robot disc.
const DISC_POINTS: usize = 24;

/// Draws one episode: the belief (entropy as grey, likely targets tinted
/// red), obstacles, the path, the recommended viewpoints, the start and the
/// true targets; in an animation frame also the cells seen at that step,
/// the MPC's planned positions, the current reference and the robot disc
/// with its heading.
fn draw_episode<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scene: &Scene,
    radius_m: f64,
    view: &EpisodeView<'_>,
) -> DrawResult<DB> {
    let h = scene.world.half_size();
    let lattice = *scene.world.lattice();
    let cell_rect = |c: usize| {
        let lo = lattice.center(c) - Vec2::new(lattice.cell_m / 2.0, lattice.cell_m / 2.0);
        [(lo.x, lo.y), (lo.x + lattice.cell_m, lo.y + lattice.cell_m)]
    };
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(view.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(-h..h, -h..h)?;
    chart.configure_mesh().disable_mesh().draw()?;
    if let Some(belief) = view.belief {
        chart.draw_series((0..lattice.cells()).map(|c| {
            let l = belief.logodds()[c];
            let shade = (255.0 * (1.0 - 0.6 * entropy_bits(l))) as u8;
            let color = if probability(l) > 0.5 {
                RGBColor(255, shade / 2, shade / 2)
            } else {
                RGBColor(shade, shade, shade)
            };
            Rectangle::new(cell_rect(c), color.filled())
        }))?;
    }
    if let Some(frame) = view.now {
        chart.draw_series(
            frame
                .seen
                .iter()
                .map(|c| Rectangle::new(cell_rect(c), SEEN_COLOR.stroke_width(2))),
        )?;
    }
    let clip = |v: &Vec2| (v.x.clamp(-h, h), v.y.clamp(-h, h));
    chart.draw_series(scene.world.shapes().iter().map(|s| {
        Polygon::new(
            s.vertices().iter().map(clip).collect::<Vec<_>>(),
            BLACK.mix(0.85).filled(),
        )
    }))?;
    chart
        .draw_series(LineSeries::new(
            view.path.iter().map(|p| (p.x, p.y)),
            PATH_COLOR.stroke_width(2),
        ))?
        .label("path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], PATH_COLOR.stroke_width(2)));
    chart
        .draw_series(
            view.references
                .iter()
                .map(|p| Circle::new((p.x, p.y), 3, REFERENCE_COLOR.filled())),
        )?
        .label("recommended viewpoints")
        .legend(|(x, y)| Circle::new((x + 7, y), 3, REFERENCE_COLOR.filled()));
    let s = scene.start.position;
    chart
        .draw_series(std::iter::once(Circle::new((s.x, s.y), 6, GREEN.filled())))?
        .label("start")
        .legend(|(x, y)| Circle::new((x + 7, y), 5, GREEN.filled()));
    chart
        .draw_series(
            scene
                .targets
                .iter()
                .map(|t| Cross::new((t.x, t.y), 6, RED.stroke_width(3))),
        )?
        .label("targets")
        .legend(|(x, y)| Cross::new((x + 7, y), 5, RED.stroke_width(2)));
    if let Some(frame) = view.now {
        chart
            .draw_series(
                frame
                    .plan
                    .iter()
                    .map(|p| Circle::new((p.x, p.y), 2, PLAN_COLOR.filled())),
            )?
            .label("MPC plan")
            .legend(|(x, y)| Circle::new((x + 7, y), 2, PLAN_COLOR.filled()));
        let r = frame.reference;
        chart.draw_series(std::iter::once(Circle::new(
            (r.x, r.y),
            7,
            REFERENCE_COLOR.stroke_width(3),
        )))?;
        let p = frame.state.position;
        let disc: Vec<(f64, f64)> = (0..DISC_POINTS)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / DISC_POINTS as f64;
                (p.x + radius_m * a.cos(), p.y + radius_m * a.sin())
            })
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            disc,
            PATH_COLOR.mix(0.6).filled(),
        )))?;
        let ahead = p + radius_m * Vec2::new(frame.state.heading.cos(), frame.state.heading.sin());
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(p.x, p.y), (ahead.x, ahead.y)],
            BLACK.stroke_width(2),
        )))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

const EPISODE_FIGURE_SIZE: (u32, u32) = (720, 720);

/// Draws one episode at its end into `stem.png` and `stem.svg`.
pub fn episode_figure(
    stem: &Path,
    scene: &Scene,
    robot: &RobotConfig,
    trace: &Trace,
    title: &str,
) -> anyhow::Result<()> {
    register_font();
    let view = EpisodeView {
        title,
        belief: trace.final_belief.as_ref(),
        path: &trace.positions,
        references: &trace.references,
        now: None,
    };
    let png = stem.with_extension("png");
    let root = BitMapBackend::new(&png, EPISODE_FIGURE_SIZE).into_drawing_area();
    draw_episode(&root, scene, robot.radius_m, &view)
        .and_then(|()| root.present())
        .map_err(|e| anyhow!("cannot write {}: {e}", png.display()))?;
    let svg = stem.with_extension("svg");
    let root = SVGBackend::new(&svg, EPISODE_FIGURE_SIZE).into_drawing_area();
    draw_episode(&root, scene, robot.radius_m, &view)
        .and_then(|()| root.present())
        .map_err(|e| anyhow!("cannot write {}: {e}", svg.display()))?;
    Ok(())
}

/// Side of an animation frame, px.
const ANIMATION_SIZE: (u32, u32) = (480, 480);
/// Display time of one frame, ms: a policy step (0.5 s) in 0.1 s.
const ANIMATION_FRAME_MS: u32 = 100;

/// Writes a GIF of an episode, one frame per policy step: belief, path,
/// recommended viewpoints, the current reference, the MPC's plan, the
/// cells seen at that step, the robot disc and heading, and the time.
pub fn episode_animation(
    path: &Path,
    scene: &Scene,
    robot: &RobotConfig,
    trace: &Trace,
    title: &str,
) -> anyhow::Result<()> {
    register_font();
    let mut gif = GifWriter::create(path, ANIMATION_SIZE, ANIMATION_FRAME_MS)?;
    let (w, h) = ANIMATION_SIZE;
    let mut pixels = vec![0u8; 3 * w as usize * h as usize];
    for (i, frame) in trace.frames.iter().enumerate() {
        let title = format!("{title}, t = {:.1} s", frame.time_s);
        let view = EpisodeView {
            title: &title,
            belief: Some(&frame.belief),
            path: &trace.positions[..frame.path_points],
            references: &trace.references[..=i],
            now: Some(frame),
        };
        {
            let root = BitMapBackend::with_buffer(&mut pixels, ANIMATION_SIZE).into_drawing_area();
            draw_episode(&root, scene, robot.radius_m, &view)
                .and_then(|()| root.present())
                .map_err(|e| anyhow!("cannot draw frame {i} of {}: {e}", path.display()))?;
        }
        gif.write(&pixels)?;
    }
    Ok(())
}
