//! Figures of single episodes in the style of the paper's Figs. 3–4: the
//! end of an episode (PNG and SVG), its animation (GIF, one frame per
//! policy step) and single frames (RGB pixels). Every robot has its own
//! colour for everything of its own (path, start, viewpoints, MPC plan,
//! reference, footprint); arrowheads along the paths show the direction
//! of travel; the legend is a panel beside the map.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::gif::GifWriter;
use super::glyph::{arrowhead, marker, paper_cross};
use super::layout::titled_in;
use super::legend::{Glyph, Legend};
use super::style::{Dash, RowStyle, Shape};
use super::{draw_on, register_font, write_png_and_svg, Axes, Chart, DrawResult};
use crate::belief::{entropy_bits, probability, BeliefMap};
use crate::config::RobotConfig;
use crate::episode::{Frame, RobotFrame, Trace};
use crate::geometry::Vec2;
use crate::world::Scene;

/// Colours of robots 0, 1, 2, … of a team (as many as a team may have):
/// categorical colours clear of the targets' red, the seen cells' yellow
/// and the map's greys.
const ROBOT_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
];

/// The colour of everything of robot `robot`.
fn robot_color(robot: usize) -> RGBColor {
    ROBOT_COLORS[robot % ROBOT_COLORS.len()]
}

const TARGET_COLOR: RGBColor = RGBColor(220, 20, 20);
const SEEN_COLOR: RGBColor = RGBColor(255, 215, 0);
/// Legend colour of marks that every robot draws in its own colour.
const EACH_ROBOT: RGBColor = RGBColor(90, 90, 90);
/// Points of the polygon that draws the robot disc.
const DISC_POINTS: usize = 24;
/// An arrowhead on a path every this much of its length, m.
const ARROW_EVERY_M: f64 = 2.5;
/// Darkest grey of an uncertain cell (entropy 1 bit), as a share of white.
const ENTROPY_SHADE: f64 = 0.6;
/// Log-odds of the legend's cells: "uncertain" (p = 0.5) and "likely
/// target" (p ≈ 0.99, a target seen a few times).
const UNCERTAIN_LOGODDS: f64 = 0.0;
const LIKELY_TARGET_LOGODDS: f64 = 4.6;
/// Opacity of a robot's disc.
const DISC_OPACITY: f64 = 0.6;

/// Radii and sizes of the marks, px, at the figure's scale.
#[derive(Clone, Copy)]
struct Scale {
    title_px: u32,
    legend_px: u32,
    label_px: u32,
    start_px: u32,
    viewpoint_px: u32,
    plan_px: u32,
    reference_px: u32,
    arrow_px: f64,
    target_px: i32,
    /// Short legend labels, for the small frames.
    compact: bool,
}

const FIGURE_SCALE: Scale = Scale {
    title_px: 18,
    legend_px: 13,
    label_px: 13,
    start_px: 7,
    viewpoint_px: 3,
    plan_px: 2,
    reference_px: 7,
    arrow_px: 10.0,
    target_px: 6,
    compact: false,
};

const FRAME_SCALE: Scale = Scale {
    title_px: 14,
    legend_px: 11,
    label_px: 11,
    start_px: 5,
    viewpoint_px: 3,
    plan_px: 2,
    reference_px: 6,
    arrow_px: 8.0,
    target_px: 5,
    compact: true,
};

/// Height of the title band, over the title's text size.
const TITLE_BAND_EM: f64 = 2.0;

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

/// One episode drawn as [`EpisodeView`] says: the map square at the left,
/// the legend at its right.
struct EpisodeChart<'a> {
    scene: &'a Scene,
    /// Robot radius, m.
    radius_m: f64,
    view: EpisodeView<'a>,
    scale: Scale,
    legend: Legend,
    /// Width and height of the picture, px.
    size: (u32, u32),
}

impl<'a> EpisodeChart<'a> {
    /// An episode figure: a map of `map_px` square, the legend beside it.
    fn figure(scene: &'a Scene, radius_m: f64, view: EpisodeView<'a>, map_px: u32) -> Self {
        let scale = FIGURE_SCALE;
        let legend = legend(&view, scale);
        let size = (
            map_px + legend.width_px(map_px),
            map_px + title_band_px(scale),
        );
        Self {
            scene,
            radius_m,
            view,
            scale,
            legend,
            size,
        }
    }

    /// An animation frame of [`ANIMATION_SIZE`]: the map as large as the
    /// legend beside it leaves room for.
    fn frame(scene: &'a Scene, radius_m: f64, view: EpisodeView<'a>) -> Self {
        let scale = FRAME_SCALE;
        Self {
            scene,
            radius_m,
            legend: legend(&view, scale),
            view,
            scale,
            size: ANIMATION_SIZE,
        }
    }
}

/// Height of the title band at `scale`, px.
fn title_band_px(scale: Scale) -> u32 {
    (scale.title_px as f64 * TITLE_BAND_EM) as u32
}

/// The legend of an episode: a line per robot in its colour, then what
/// each mark means (in the robot's colour for a single robot, in grey
/// where every robot draws it in its own); short labels where compact.
fn legend(view: &EpisodeView<'_>, scale: Scale) -> Legend {
    let mut legend = Legend::new(scale.legend_px);
    let text = |long: &'static str, short: &'static str| {
        if scale.compact {
            short
        } else {
            long
        }
    };
    let team = view.robots.len() > 1;
    let own = if team { EACH_ROBOT } else { robot_color(0) };
    if team {
        for r in 0..view.robots.len() {
            legend.push(
                format!("robot {r}"),
                Glyph::Line(robot_color(r), 3, Dash::Solid),
            );
        }
    }
    let mark = |shape, filled| {
        Glyph::Marker(RowStyle {
            shape,
            filled,
            ..RowStyle::neutral(own)
        })
    };
    legend.push(text("path, direction of travel", "path"), Glyph::Arrow(own));
    legend.push("start", mark(Shape::Square, true));
    if view.now.is_none() {
        legend.push("end", mark(Shape::Circle, true));
    }
    legend.push(
        text("recommended viewpoints", "viewpoints"),
        mark(Shape::Circle, false),
    );
    if view.now.is_some() {
        legend.push(
            text("current reference", "reference"),
            mark(Shape::Diamond, false),
        );
        legend.push("MPC plan", mark(Shape::Circle, true));
        legend.push(
            text("robot and heading", "robot"),
            Glyph::Swatch(own, DISC_OPACITY),
        );
        legend.push(
            text("cells seen this step", "seen now"),
            Glyph::Swatch(SEEN_COLOR, 1.0),
        );
    }
    legend.push("targets", Glyph::Cross(TARGET_COLOR));
    if view.belief.is_some() {
        if !scale.compact {
            legend.push("belief:", Glyph::Heading);
        }
        legend.push(
            text("uncertain (grey)", "uncertain"),
            Glyph::Swatch(belief_color(UNCERTAIN_LOGODDS), 1.0),
        );
        legend.push(
            text("likely target (red)", "likely target"),
            Glyph::Swatch(belief_color(LIKELY_TARGET_LOGODDS), 1.0),
        );
    }
    legend
}

/// A belief cell's colour at log-odds `l`: grey as dark as its entropy,
/// tinted red where a target is likely.
fn belief_color(l: f64) -> RGBColor {
    let shade = (255.0 * (1.0 - ENTROPY_SHADE * entropy_bits(l))) as u8;
    if probability(l) > 0.5 {
        RGBColor(255, shade / 2, shade / 2)
    } else {
        RGBColor(shade, shade, shade)
    }
}

impl Chart for EpisodeChart<'_> {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    /// The belief (entropy as grey, likely targets tinted red), obstacles,
    /// the paths with their direction, the recommended viewpoints, the
    /// starts and the true targets; in an animation frame also the cells
    /// seen at that step, the MPC's planned positions, the current
    /// references and the robot discs with their headings.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let rest = titled_in(
            root,
            self.view.title,
            title_band_px(self.scale),
            self.scale.title_px,
        )?;
        let map = self.map_beside_legend(&rest)?;
        let e = *self.scene.world.extent();
        let label = ("sans-serif", self.scale.label_px);
        let mut chart = ChartBuilder::on(&map)
            .margin(6)
            .x_label_area_size(self.scale.label_px * 3)
            .y_label_area_size(self.scale.label_px * 4)
            .build_cartesian_2d(e.min.x..e.max.x, e.min.y..e.max.y)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x, m")
            .y_desc("y, m")
            .label_style(label)
            .axis_desc_style(label)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()?;
        self.draw_cells(&mut chart)?;
        self.draw_trajectory(&mut chart)?;
        if let Some(frame) = self.view.now {
            for (r, robot) in frame.robots.iter().enumerate() {
                self.draw_robot(&mut chart, robot, r)?;
            }
        }
        Ok(())
    }
}

impl EpisodeChart<'_> {
    /// Draws the legend where it leaves the larger map (in the world's
    /// proportions: a square for the paper's), beside the map at its right
    /// or in columns below it, and returns the map's area.
    fn map_beside_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
        let (w, h) = area.dim_in_pixel();
        // The map keeps the world's proportions (height over width).
        let e = self.scene.world.extent();
        let aspect = (e.max.y - e.min.y) / (e.max.x - e.min.x);
        let fit = |width: u32, height: u32| {
            if width as f64 * aspect <= height as f64 {
                (width, (width as f64 * aspect).round() as u32)
            } else {
                ((height as f64 / aspect).round() as u32, height)
            }
        };
        let right = fit(w.saturating_sub(self.legend.width_px(h)), h);
        let below = fit(w, h.saturating_sub(self.legend.height_px(w)));
        Ok(if below.0 * below.1 > right.0 * right.1 {
            let (top, strip) = area.split_vertically(below.1);
            self.legend.draw(&strip)?;
            let (_, map) = top.split_horizontally((w - below.0) / 2);
            map.split_horizontally(below.0).0
        } else {
            let (map, panel) = area.split_horizontally(right.0);
            self.legend.draw(&panel)?;
            map.split_vertically(right.1).0
        })
    }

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
                Rectangle::new(cell_rect(c), belief_color(belief.logodds()[c]).filled())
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

    /// Obstacles, each robot's path with arrowheads, its recommended
    /// viewpoints, its start and (at the episode's end) its end, and the targets.
    fn draw_trajectory<DB: DrawingBackend>(&self, chart: &mut Axes<'_, DB>) -> DrawResult<DB> {
        let (scene, view, scale) = (self.scene, &self.view, self.scale);
        let e = scene.world.extent();
        let clip = |v: &Vec2| (v.x.clamp(e.min.x, e.max.x), v.y.clamp(e.min.y, e.max.y));
        chart.draw_series(scene.world.shapes().iter().map(|s| {
            Polygon::new(
                s.vertices().iter().map(clip).collect::<Vec<_>>(),
                BLACK.mix(0.85).filled(),
            )
        }))?;
        for (r, (path, references)) in view.robots.iter().enumerate() {
            let color = robot_color(r);
            chart.draw_series(LineSeries::new(
                path.iter().map(|p| (p.x, p.y)),
                color.stroke_width(2),
            ))?;
            for (tail, tip) in arrow_points(path) {
                let (a, b) = (chart.backend_coord(&tail), chart.backend_coord(&tip));
                let direction = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
                if let Some(head) = arrowhead(tip, direction, scale.arrow_px, color) {
                    chart.draw_series([head])?;
                }
            }
            let viewpoint = RowStyle {
                filled: false,
                ..RowStyle::neutral(color)
            };
            chart.draw_series(
                references
                    .iter()
                    .map(|p| marker((p.x, p.y), scale.viewpoint_px, viewpoint)),
            )?;
        }
        for (r, s) in scene
            .starts
            .iter()
            .enumerate()
            .take(view.robots.len().max(1))
        {
            let start = RowStyle {
                shape: Shape::Square,
                ..RowStyle::neutral(robot_color(r))
            };
            chart.draw_series([marker((s.position.x, s.position.y), scale.start_px, start)])?;
        }
        // A figure of the episode's end marks where each path ends; a
        // frame has the robot's disc there.
        if view.now.is_none() {
            for (r, (path, _)) in view.robots.iter().enumerate() {
                if let Some(end) = path.last() {
                    let style = RowStyle::neutral(robot_color(r));
                    chart.draw_series([marker((end.x, end.y), scale.start_px, style)])?;
                }
            }
        }
        chart.draw_series(
            scene
                .targets
                .iter()
                .map(|t| paper_cross((t.x, t.y), scale.target_px, TARGET_COLOR)),
        )?;
        Ok(())
    }

    /// Robot `robot`'s MPC plan, reference, disc and heading in an animation frame.
    fn draw_robot<DB: DrawingBackend>(
        &self,
        chart: &mut Axes<'_, DB>,
        frame: &RobotFrame,
        robot: usize,
    ) -> DrawResult<DB> {
        let (color, scale) = (robot_color(robot), self.scale);
        let plan = RowStyle::neutral(color);
        chart.draw_series(
            frame
                .plan
                .iter()
                .map(|p| marker((p.x, p.y), scale.plan_px, plan)),
        )?;
        let r = frame.reference;
        let reference = RowStyle {
            shape: Shape::Diamond,
            filled: false,
            ..RowStyle::neutral(color)
        };
        chart.draw_series([marker((r.x, r.y), scale.reference_px, reference)])?;
        let p = frame.state.position;
        let radius_m = self.radius_m;
        let disc: Vec<(f64, f64)> = (0..DISC_POINTS)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / DISC_POINTS as f64;
                (p.x + radius_m * a.cos(), p.y + radius_m * a.sin())
            })
            .collect();
        chart.draw_series([Polygon::new(disc, color.mix(DISC_OPACITY).filled())])?;
        let ahead = p + radius_m * Vec2::new(frame.state.heading.cos(), frame.state.heading.sin());
        chart.draw_series([PathElement::new(
            vec![(p.x, p.y), (ahead.x, ahead.y)],
            BLACK.stroke_width(2),
        )])?;
        Ok(())
    }
}

/// Where arrowheads go along `path`: every [`ARROW_EVERY_M`] of its
/// length (not at its start), each as (a point just behind, the tip).
fn arrow_points(path: &[Vec2]) -> Vec<((f64, f64), (f64, f64))> {
    let mut out = Vec::new();
    let mut next = ARROW_EVERY_M;
    let mut travelled = 0.0;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let step = (b - a).norm();
        while step > 0.0 && travelled + step >= next {
            let f = (next - travelled) / step;
            let tip = a + f * (b - a);
            out.push(((a.x, a.y), (tip.x, tip.y)));
            next += ARROW_EVERY_M;
        }
        travelled += step;
    }
    out
}

/// Height of an episode figure's map, px.
const EPISODE_FIGURE_MAP_PX: u32 = 720;

/// Draws one episode at its end into `stem.png` and `stem.svg`; returns the two paths.
pub fn episode_figure(
    stem: &Path,
    scene: &Scene,
    robot: &RobotConfig,
    trace: &Trace,
    title: &str,
) -> anyhow::Result<Vec<std::path::PathBuf>> {
    let view = EpisodeView {
        title,
        belief: trace.final_belief.as_ref(),
        robots: trace
            .robots
            .iter()
            .map(|r| (r.positions.as_slice(), r.references.as_slice()))
            .collect(),
        now: None,
    };
    let chart = EpisodeChart::figure(scene, robot.radius_m, view, EPISODE_FIGURE_MAP_PX);
    write_png_and_svg(stem, &chart)
}

/// Size of an animation frame, px: the map square at the left, the legend at its right.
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

/// Writes a GIF of an episode, one frame per policy step: belief, paths,
/// recommended viewpoints, the current references, the MPC's plans, the
/// cells seen at that step, the robot discs and headings, and the time.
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
    let view = EpisodeView {
        title: &title,
        belief: now.map(|f| &f.belief),
        robots: EpisodeView::of_trace(
            trace,
            now.map_or(1, |f| f.path_points),
            step.map_or(0, |i| i + 1),
        ),
        now,
    };
    let chart = EpisodeChart::frame(scene, robot.radius_m, view);
    let root = BitMapBackend::with_buffer(pixels, ANIMATION_SIZE).into_drawing_area();
    draw_on(root, &chart, path)
}
