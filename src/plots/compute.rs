//! What a row buys with its compute: restricted completion time, reward
//! and failures of every row (all obstacle counts pooled) against its
//! runtime per call, each on a log axis ticked at every decade, with the
//! paper's Python figures as × at the paper's runtimes. Rows that vary
//! one budget of a planner (`mcts:iterations=25`, `mcts:iterations=400`
//! and `mcts` itself) are joined by a line in the planner's colour.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::{decade_axis, time_tick, DecadeAxis, RUNTIME_FLOOR_S};
use super::glyph::{marker, paper_cross};
use super::layout::{
    text_size_px, tick, titled, CROSS_PX, EXPLAIN, LABEL_PX, LEGEND_PX, LIGHT_MESH, MARKER_PX,
};
use super::legend::{Glyph, Legend};
use super::style::{split_team, Dash, RowStyle};
use super::sweep::{paper, SweepData, PAPER_COUNTS};
use super::{Chart, DrawResult};
use crate::report::{ComputePoint, PublishedRow, PUBLISHED};

/// A panel's axes: runtime on decades, the statistic linear.
type PanelAxes<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<DecadeAxis, plotters::coord::types::RangedCoordf64>>;

/// Size of the figure: a 2 × 2 grid of panels (the legend in the fourth), px.
const SIZE: (u32, u32) = (1400, 1000);
/// How much a budget's runtime may fall from one setting to the next
/// larger one and still count as buying compute (timing noise).
const BUDGET_NOISE: f64 = 0.1;
/// Text size of the labels at the points, px.
const POINT_LABEL_PX: u32 = 12;
/// Width of an error bar's caps, px.
const CAP_PX: u32 = 8;
/// Padding of a panel's y range: a share of its span, at least this much.
const Y_PAD_SHARE: f64 = 0.08;
const Y_MIN_PAD: f64 = 0.5;
/// Share of black mixed into a label's colour, so light shades stay legible.
const LABEL_DARKENING: f64 = 0.25;

/// One panel: a statistic of the rows and the paper's figure for it.
struct Panel {
    caption: &'static str,
    y_desc: String,
    /// (low, value, high) of a row: its interval and its value.
    ours: fn(&ComputePoint) -> (f64, f64, f64),
    /// The paper's value at obstacle count index `i`, averaged over 1–3.
    theirs: fn(&PublishedRow, usize) -> f64,
    floor: f64,
}

/// Rows of one planner (and team size) that vary one numeric setting
/// whose runtime grows with it, with the planner's own row: indices into
/// the points, by runtime, and each point's label on the line.
struct BudgetLine {
    name: String,
    style: RowStyle,
    members: Vec<(usize, String)>,
}

pub(super) struct ComputeChart<'a> {
    data: &'a SweepData<'a>,
    points: Vec<ComputePoint>,
    lines: Vec<BudgetLine>,
    legend: Legend,
}

impl<'a> ComputeChart<'a> {
    pub(super) fn new(data: &'a SweepData<'a>) -> Self {
        let points = crate::report::compute_points(data.manifest, data.records);
        let lines = budget_lines(data, &points);
        let mut legend = Legend::new(LEGEND_PX);
        for c in &points {
            legend.push(c.planner.as_str(), Glyph::Marker(data.style(&c.planner)));
        }
        for line in &lines {
            legend.push(
                line.name.as_str(),
                Glyph::Line(line.style.color, 2, line.style.dash),
            );
        }
        legend.push(
            "± 95 % CI (failures: Wilson)",
            Glyph::Line(EXPLAIN, 1, Dash::Solid),
        );
        if !paper_rows(data).is_empty() {
            legend.push(
                "paper (Python), mean of 1–3 obstacles;",
                Glyph::Cross(EXPLAIN),
            );
            legend.push(
                "   its completion: mean of successful episodes",
                Glyph::Heading,
            );
        }
        Self {
            data,
            points,
            lines,
            legend,
        }
    }

    fn panels(&self) -> [Panel; 3] {
        let t_max = self.data.t_max_s();
        [
            Panel {
                caption: "Completion time (restricted) against runtime",
                y_desc: format!("restricted completion time, s (failures at {t_max} s)"),
                ours: |c| {
                    (
                        c.completion_restricted_s - c.completion_restricted_ci95_s,
                        c.completion_restricted_s,
                        c.completion_restricted_s + c.completion_restricted_ci95_s,
                    )
                },
                theirs: |r, i| r.completion_time_s[i],
                floor: 0.0,
            },
            Panel {
                caption: "Reward against runtime",
                y_desc: "episode reward (no unit)".into(),
                ours: |c| {
                    (
                        c.reward_mean - c.reward_ci95,
                        c.reward_mean,
                        c.reward_mean + c.reward_ci95,
                    )
                },
                theirs: |r, i| r.reward_mean[i],
                floor: f64::NEG_INFINITY,
            },
            Panel {
                caption: "Failures against runtime",
                y_desc: "failures, % of episodes".into(),
                ours: |c| (c.failure_low_pct, c.failure_pct, c.failure_high_pct),
                theirs: |r, i| r.failure_pct[i],
                floor: 0.0,
            },
        ]
    }
}

/// The published rows of the sweep's rows, each once.
fn paper_rows(data: &SweepData<'_>) -> Vec<&'static PublishedRow> {
    PUBLISHED
        .iter()
        .filter(|p| {
            data.rows()
                .iter()
                .any(|r| paper(r).is_some_and(|q| q.planner == p.planner))
        })
        .collect()
}

/// The paper's mean over its three obstacle counts.
fn paper_mean(row: &PublishedRow, value: fn(&PublishedRow, usize) -> f64) -> f64 {
    (0..PAPER_COUNTS).map(|i| value(row, i)).sum::<f64>() / PAPER_COUNTS as f64
}

/// The budget lines among `points`: rows `PLANNER:KEY=VALUE` (of one team
/// size) with a numeric VALUE, at least two of one KEY, whose runtimes
/// grow with VALUE; with the planner's own row of that team size.
fn budget_lines(data: &SweepData<'_>, points: &[ComputePoint]) -> Vec<BudgetLine> {
    // (family, team, key) of a setting, and its rows: (value, its text, point index).
    type Setting<'p> = (&'p str, Option<usize>, &'p str);
    type Members<'p> = Vec<(f64, &'p str, usize)>;
    let mut groups: Vec<(Setting<'_>, Members<'_>)> = Vec::new();
    for (i, c) in points.iter().enumerate() {
        let (base, team) = split_team(&c.planner);
        let Some((family, setting)) = base.split_once(':') else {
            continue;
        };
        let Some((key, text)) = setting.split_once('=') else {
            continue;
        };
        let Ok(value) = text.parse::<f64>() else {
            continue;
        };
        let id = (family, team, key);
        match groups.iter_mut().find(|(g, _)| *g == id) {
            Some((_, members)) => members.push((value, text, i)),
            None => groups.push((id, vec![(value, text, i)])),
        }
    }
    groups
        .into_iter()
        .filter_map(|((family, team, key), mut members)| {
            members.sort_by(|a, b| a.0.total_cmp(&b.0));
            let runtime = |i: usize| points[i].runtime_mean_s;
            let grows = members
                .windows(2)
                .all(|w| runtime(w[1].2) >= runtime(w[0].2) * (1.0 - BUDGET_NOISE));
            if members.len() < 2 || !grows {
                return None;
            }
            let own = points.iter().position(|c| {
                let (base, t) = split_team(&c.planner);
                base == family && t == team
            });
            let mut line: Vec<(usize, String)> = members
                .iter()
                .map(|&(_, text, i)| (i, text.to_string()))
                .chain(own.map(|i| (i, points[i].planner.clone())))
                .collect();
            line.sort_by(|a, b| runtime(a.0).total_cmp(&runtime(b.0)));
            // The cheapest and the costliest setting name their key.
            let settings: Vec<usize> = (0..line.len())
                .filter(|&m| Some(line[m].0) != own)
                .collect();
            let last = settings.len().saturating_sub(1);
            for (k, &m) in settings.iter().enumerate() {
                if k == 0 || k == last {
                    line[m].1 = format!("{key}={}", line[m].1);
                }
            }
            let planner_row = own.map_or_else(|| family.to_string(), |i| points[i].planner.clone());
            // The planner's own colour where its row is there, not a variant's shade.
            let style = data.style(&points[own.unwrap_or(line[0].0)].planner);
            Some(BudgetLine {
                name: format!("{planner_row}: {key} (line)"),
                style,
                members: line,
            })
        })
        .collect()
}

impl Chart for ComputeChart<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = titled(
            root,
            "What compute buys: every row against its runtime per recommender call (all obstacle counts pooled)",
        )?;
        let cells = area.split_evenly((2, 2));
        for (cell, panel) in cells.iter().zip(self.panels()) {
            self.panel(cell, &panel)?;
        }
        self.legend.draw(&cells[3])
    }
}

/// A label to place near a point: its text, colour and point (pixels).
struct PendingLabel {
    text: String,
    color: RGBColor,
    at: (i32, i32),
    data: (f64, f64),
}

impl ComputeChart<'_> {
    fn panel<DB: DrawingBackend>(
        &self,
        cell: &DrawingArea<DB, Shift>,
        panel: &Panel,
    ) -> DrawResult<DB> {
        let papers = paper_rows(self.data);
        let runtime = |c: &ComputePoint| c.runtime_mean_s.max(RUNTIME_FLOOR_S);
        let x = decade_axis(
            self.points
                .iter()
                .map(runtime)
                .chain(papers.iter().map(|p| p.runtime_s)),
        );
        let y = super::axis::padded(
            self.points
                .iter()
                .flat_map(|c| {
                    let (lo, _, hi) = (panel.ours)(c);
                    [lo, hi]
                })
                .chain(papers.iter().map(|p| paper_mean(p, panel.theirs))),
            Y_PAD_SHARE,
            Y_MIN_PAD,
            panel.floor,
            0.0..1.0,
        );
        let mut chart: PanelAxes<'_, DB> = ChartBuilder::on(cell)
            .caption(panel.caption, ("sans-serif", LABEL_PX + 3))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(62)
            .build_cartesian_2d(x, y)?;
        chart
            .configure_mesh()
            .x_desc("runtime per recommender call (log scale)")
            .y_desc(panel.y_desc.as_str())
            .x_label_formatter(&time_tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", LABEL_PX - 1))
            .light_line_style(BLACK.mix(LIGHT_MESH))
            .axis_desc_style(("sans-serif", LABEL_PX))
            .draw()?;
        for line in &self.lines {
            let points = line.members.iter().map(|&(i, _)| {
                let c = &self.points[i];
                (runtime(c), (panel.ours)(c).1)
            });
            let style = line.style.color.stroke_width(2);
            match line.style.dash {
                Dash::Solid => {
                    chart.draw_series(LineSeries::new(points, style))?;
                }
                Dash::Dashed(on, off) => {
                    chart.draw_series(DashedLineSeries::new(points, on, off, style))?;
                }
            }
        }
        let mut labels = Vec::new();
        for (i, c) in self.points.iter().enumerate() {
            let style = self.data.style(&c.planner);
            let (lo, mid, hi) = (panel.ours)(c);
            let x = runtime(c);
            chart.draw_series([ErrorBar::new_vertical(
                x,
                lo,
                mid,
                hi,
                style.color.stroke_width(1),
                CAP_PX,
            )])?;
            chart.draw_series([marker((x, mid), MARKER_PX, style)])?;
            let on_line = self
                .lines
                .iter()
                .flat_map(|l| &l.members)
                .find(|(m, _)| *m == i)
                .map(|(_, text)| text.clone());
            labels.push(PendingLabel {
                text: on_line.unwrap_or_else(|| c.planner.clone()),
                color: style.color,
                at: chart.backend_coord(&(x, mid)),
                data: (x, mid),
            });
        }
        for p in &papers {
            let color = self
                .data
                .rows()
                .iter()
                .find(|r| paper(r).is_some_and(|q| q.planner == p.planner))
                .map_or(EXPLAIN, |r| self.data.style(r).color);
            let at = (p.runtime_s, paper_mean(p, panel.theirs));
            chart.draw_series([paper_cross(at, CROSS_PX, color)])?;
            labels.push(PendingLabel {
                text: format!("{} (paper)", p.planner),
                color,
                at: chart.backend_coord(&at),
                data: at,
            });
        }
        place_labels(&mut chart, labels)
    }
}

/// Pixel box: (left, top, right, bottom).
type Boxed = (i32, i32, i32, i32);

fn overlaps(a: Boxed, b: Boxed) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Writes each label beside its point where it covers no other label and
/// no marker (trying right, left, above, below and the corners, in that
/// order), and leaves out a label that fits nowhere: the legend still
/// names every row.
fn place_labels<DB: DrawingBackend>(
    chart: &mut PanelAxes<'_, DB>,
    labels: Vec<PendingLabel>,
) -> DrawResult<DB> {
    const GAP_PX: i32 = 3;
    let font = ("sans-serif", POINT_LABEL_PX).into_font();
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let r = MARKER_PX as i32 + GAP_PX;
    let mut taken: Vec<Boxed> = labels
        .iter()
        .map(|l| (l.at.0 - r, l.at.1 - r, l.at.0 + r, l.at.1 + r))
        .collect();
    for label in labels {
        let (w, h) = text_size_px(&label.text, POINT_LABEL_PX);
        let (w, h) = (w as i32, h as i32);
        let candidates = [
            (r, -h / 2),
            (-r - w, -h / 2),
            (-w / 2, -r - h),
            (-w / 2, r),
            (r, -r - h),
            (r, r),
            (-r - w, -r - h),
            (-r - w, r),
        ];
        let own = (
            label.at.0 - r,
            label.at.1 - r,
            label.at.0 + r,
            label.at.1 + r,
        );
        let free = candidates.iter().find_map(|&(dx, dy)| {
            let b = (
                label.at.0 + dx,
                label.at.1 + dy,
                label.at.0 + dx + w,
                label.at.1 + dy + h,
            );
            let inside = b.0 >= xs.start && b.2 <= xs.end && b.1 >= ys.start && b.3 <= ys.end;
            let clear = taken.iter().all(|t| *t == own || !overlaps(*t, b));
            (inside && clear).then_some((dx, dy, b))
        });
        if let Some((dx, dy, b)) = free {
            taken.push(b);
            let RGBColor(red, green, blue) = label.color;
            let dark = |c: u8| (c as f64 * (1.0 - LABEL_DARKENING)) as u8;
            let color = RGBColor(dark(red), dark(green), dark(blue));
            chart.draw_series([EmptyElement::at(label.data)
                + Text::new(label.text, (dx, dy), font.clone().color(&color))])?;
        }
    }
    Ok(())
}
