//! Figures of a sweep (PNG and SVG, with `plotters`) and of single episodes
//! in the style of the paper's Figs. 3–4.

use std::path::Path;
use std::sync::Once;

use anyhow::anyhow;
use plotters::prelude::*;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;

mod gif;
mod sweep;

use gif::GifWriter;
use sweep::{CompletionChart, ComputeChart, PerCountChart, RuntimeChart, SweepData};

use crate::belief::{entropy_bits, probability, BeliefMap};
use crate::config::RobotConfig;
use crate::episode::{EpisodeRecord, Frame, RobotFrame, Trace};
use crate::geometry::Vec2;
use crate::report::Summary;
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

/// A chart in metres of the world frame (or any two f64 axes).
type Axes<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A picture drawable on any plotters backend, so that one drawing serves
/// the PNG and the SVG.
trait Chart {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Draws `chart` on `root` and presents it; errors name `path`.
fn draw_on<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    chart: &impl Chart,
    path: &Path,
) -> anyhow::Result<()> {
    chart
        .draw(&root)
        .and_then(|()| root.present())
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
}

/// Draws `chart` into `stem.png` and `stem.svg`.
fn write_png_and_svg(stem: &Path, size: (u32, u32), chart: &impl Chart) -> anyhow::Result<()> {
    register_font();
    // Appended, not `with_extension`: a row's name may hold a dot (`message_loss=0.5`).
    let with = |extension: &str| {
        let mut name = stem.as_os_str().to_owned();
        name.push(".");
        name.push(extension);
        std::path::PathBuf::from(name)
    };
    let png = with("png");
    draw_on(
        BitMapBackend::new(&png, size).into_drawing_area(),
        chart,
        &png,
    )?;
    let svg = with("svg");
    draw_on(SVGBackend::new(&svg, size).into_drawing_area(), chart, &svg)
}

/// Writes reward, failure, completion-time, runtime and reward-against-compute figures into `dir`.
pub fn sweep_figures(
    dir: &Path,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    summaries: &[Summary],
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    let data = SweepData {
        manifest,
        records,
        summaries,
    };
    write_png_and_svg(&dir.join("reward"), SIZE, &PerCountChart::reward(&data))?;
    write_png_and_svg(&dir.join("failure"), SIZE, &PerCountChart::failures(&data))?;
    write_png_and_svg(&dir.join("completion_time"), SIZE, &CompletionChart(&data))?;
    write_png_and_svg(&dir.join("runtime"), SIZE, &RuntimeChart(&data))?;
    let compute = ComputeChart(crate::report::compute_points(manifest, records));
    write_png_and_svg(&dir.join("compute"), COMPUTE_SIZE, &compute)
}

/// Two panels side by side.
const COMPUTE_SIZE: (u32, u32) = (1400, 620);

/// What one picture of an episode shows.
struct EpisodeView<'a> {
    title: &'a str,
    belief: Option<&'a BeliefMap>,
    /// Per robot, the path so far and the references so far.
    robots: Vec<(&'a [Vec2], &'a [Vec2])>,
    /// The robots, their references, the MPC plans and the cells seen, in an animation frame.
    now: Option<&'a Frame>,
}

impl<'a> EpisodeView<'a> {
    /// The trace up to its `path_points` positions and `references` policy steps, per robot.
    fn of_trace(
        trace: &'a Trace,
        path_points: usize,
        references: usize,
    ) -> Vec<(&'a [Vec2], &'a [Vec2])> {
        trace
            .robots
            .iter()
            .map(|r| (&r.positions[..path_points], &r.references[..references]))
            .collect()
    }
}

const PATH_COLOR: RGBColor = RGBColor(31, 119, 180);
/// Path colours of robots 1, 2, … of a team (robot 0's is [`PATH_COLOR`]):
/// the categorical palette after blue, skipping the reference's orange and
/// the targets' red.
const TEAMMATE_COLORS: [RGBColor; 5] = [
    PALETTE[2],
    PALETTE[4],
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
];

/// The path and disc colour of robot `robot`.
fn robot_color(robot: usize) -> RGBColor {
    match robot {
        0 => PATH_COLOR,
        r => TEAMMATE_COLORS[(r - 1) % TEAMMATE_COLORS.len()],
    }
}
const REFERENCE_COLOR: RGBColor = RGBColor(255, 127, 14);
const SEEN_COLOR: RGBColor = RGBColor(255, 215, 0);
const PLAN_COLOR: RGBColor = RGBColor(148, 103, 189);
/// Points of the polygon that draws the robot disc.
const DISC_POINTS: usize = 24;

/// One episode drawn as [`EpisodeView`] says.
struct EpisodeChart<'a> {
    scene: &'a Scene,
    /// Robot radius, m.
    radius_m: f64,
    view: EpisodeView<'a>,
}

/// Draws one episode: the belief (entropy as grey, likely targets tinted
/// red), obstacles, the path, the recommended viewpoints, the start and the
/// true targets; in an animation frame also the cells seen at that step,
/// the MPC's planned positions, the current reference and the robot disc
/// with its heading.
impl Chart for EpisodeChart<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let view = &self.view;
        let h = self.scene.world.half_size();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(view.title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(-h..h, -h..h)?;
        chart.configure_mesh().disable_mesh().draw()?;
        self.draw_cells(&mut chart)?;
        self.draw_trajectory(&mut chart)?;
        if let Some(frame) = view.now {
            for (r, robot) in frame.robots.iter().enumerate() {
                draw_robot(&mut chart, robot, r, self.radius_m)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}

impl EpisodeChart<'_> {
    /// The belief's cells, and in a frame the cells seen at that step.
    fn draw_cells<DB: DrawingBackend>(&self, chart: &mut Axes<'_, DB>) -> DrawResult<DB> {
        let (scene, view) = (self.scene, &self.view);
        let lattice = *scene.world.lattice();
        let cell_rect = |c: usize| {
            let lo = lattice.center(c) - Vec2::new(lattice.cell_m / 2.0, lattice.cell_m / 2.0);
            [(lo.x, lo.y), (lo.x + lattice.cell_m, lo.y + lattice.cell_m)]
        };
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
        Ok(())
    }

    /// Obstacles, the path, the recommended viewpoints, the start and the targets.
    fn draw_trajectory<DB: DrawingBackend>(&self, chart: &mut Axes<'_, DB>) -> DrawResult<DB> {
        let (scene, view) = (self.scene, &self.view);
        let h = scene.world.half_size();
        let clip = |v: &Vec2| (v.x.clamp(-h, h), v.y.clamp(-h, h));
        chart.draw_series(scene.world.shapes().iter().map(|s| {
            Polygon::new(
                s.vertices().iter().map(clip).collect::<Vec<_>>(),
                BLACK.mix(0.85).filled(),
            )
        }))?;
        let team = view.robots.len() > 1;
        for (r, (path, _)) in view.robots.iter().enumerate() {
            let color = robot_color(r);
            chart
                .draw_series(LineSeries::new(
                    path.iter().map(|p| (p.x, p.y)),
                    color.stroke_width(2),
                ))?
                .label(if team {
                    format!("robot {r}")
                } else {
                    "path".into()
                })
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(2))
                });
        }
        chart
            .draw_series(
                view.robots
                    .iter()
                    .flat_map(|(_, references)| references.iter())
                    .map(|p| Circle::new((p.x, p.y), 3, REFERENCE_COLOR.filled())),
            )?
            .label("recommended viewpoints")
            .legend(|(x, y)| Circle::new((x + 7, y), 3, REFERENCE_COLOR.filled()));
        chart
            .draw_series(
                scene
                    .starts
                    .iter()
                    .map(|s| Circle::new((s.position.x, s.position.y), 6, GREEN.filled())),
            )?
            .label(if team { "starts" } else { "start" })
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
        Ok(())
    }
}

/// A robot's MPC plan, reference, disc and heading in an animation frame
/// (the plan's legend entry once, with robot 0's).
fn draw_robot<DB: DrawingBackend>(
    chart: &mut Axes<'_, DB>,
    frame: &RobotFrame,
    robot: usize,
    radius_m: f64,
) -> DrawResult<DB> {
    let plan = chart.draw_series(
        frame
            .plan
            .iter()
            .map(|p| Circle::new((p.x, p.y), 2, PLAN_COLOR.filled())),
    )?;
    if robot == 0 {
        plan.label("MPC plan")
            .legend(|(x, y)| Circle::new((x + 7, y), 2, PLAN_COLOR.filled()));
    }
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
        robot_color(robot).mix(0.6).filled(),
    )))?;
    let ahead = p + radius_m * Vec2::new(frame.state.heading.cos(), frame.state.heading.sin());
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(p.x, p.y), (ahead.x, ahead.y)],
        BLACK.stroke_width(2),
    )))?;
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
    let chart = EpisodeChart {
        scene,
        radius_m: robot.radius_m,
        view: EpisodeView {
            title,
            belief: trace.final_belief.as_ref(),
            robots: trace
                .robots
                .iter()
                .map(|r| (r.positions.as_slice(), r.references.as_slice()))
                .collect(),
            now: None,
        },
    };
    write_png_and_svg(stem, EPISODE_FIGURE_SIZE, &chart)
}

/// Side of an animation frame, px.
pub const ANIMATION_SIZE: (u32, u32) = (480, 480);
/// Display time of one frame, ms: a policy step (0.5 s) in 0.1 s.
const ANIMATION_FRAME_MS: u32 = 100;

/// The episode now as one frame of its animation ([`episode_animation`]):
/// RGB pixels, row-major, [`ANIMATION_SIZE`]. Before the first policy step
/// (an empty trace) it shows the map and the start.
pub fn episode_frame(
    scene: &Scene,
    robot: &RobotConfig,
    trace: &Trace,
    title: &str,
) -> anyhow::Result<Vec<u8>> {
    register_font();
    let (w, h) = ANIMATION_SIZE;
    let mut pixels = vec![0u8; 3 * w as usize * h as usize];
    let last = trace.frames.len().checked_sub(1);
    draw_frame(
        &mut pixels,
        scene,
        robot,
        trace,
        last,
        title,
        Path::new("the frame"),
    )?;
    Ok(pixels)
}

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
    for i in 0..trace.frames.len() {
        draw_frame(&mut pixels, scene, robot, trace, Some(i), title, path)?;
        gif.write(&pixels)?;
    }
    Ok(())
}

/// Draws into `pixels` ([`ANIMATION_SIZE`], RGB) the episode as it was
/// after policy step `step`, or before the first one for `None`; errors
/// name `path`.
fn draw_frame(
    pixels: &mut [u8],
    scene: &Scene,
    robot: &RobotConfig,
    trace: &Trace,
    step: Option<usize>,
    title: &str,
    path: &Path,
) -> anyhow::Result<()> {
    let now = step.map(|i| &trace.frames[i]);
    let title = format!("{title}, t = {:.1} s", now.map_or(0.0, |f| f.time_s));
    let chart = EpisodeChart {
        scene,
        radius_m: robot.radius_m,
        view: EpisodeView {
            title: &title,
            belief: now.map(|f| &f.belief),
            robots: EpisodeView::of_trace(
                trace,
                now.map_or(1, |f| f.path_points),
                step.map_or(0, |i| i + 1),
            ),
            now,
        },
    };
    let root = BitMapBackend::with_buffer(pixels, ANIMATION_SIZE).into_drawing_area();
    draw_on(root, &chart, path)
}
