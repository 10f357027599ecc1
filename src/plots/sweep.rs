//! What the sweep charts are drawn from, and the charts of one statistic
//! per row and obstacle count: reward, failures and completion time, each
//! row in its [`RowStyle`] at its slot in every count's group, the
//! paper's values as × where it has them.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::padded;
use super::glyph::{marker, paper_cross};
use super::layout::{
    tick, titled, CROSS_PX, EXPLAIN, LABEL_PX, LEGEND_PX, LIGHT_MESH, MARKER_PX, TITLE_AREA_PX,
};
use super::legend::{Glyph, Legend};
use super::style::{split_team, Dash, RowStyle, Styles};
use super::{Axes, Chart, DrawResult};
use crate::episode::EpisodeRecord;
use crate::report::{published, quantile, PublishedRow, Summary};
use crate::sweep::SweepManifest;

/// What the sweep charts are drawn from: the rows in table order, their
/// episodes and summaries, and each row's look.
pub(super) struct SweepData<'a> {
    pub manifest: &'a SweepManifest,
    pub records: &'a [EpisodeRecord],
    pub summaries: &'a [Summary],
    pub styles: Styles,
}

impl SweepData<'_> {
    pub fn rows(&self) -> &[String] {
        &self.manifest.planners
    }

    fn counts(&self) -> &[usize] {
        &self.manifest.obstacle_counts
    }

    pub fn style(&self, row: &str) -> RowStyle {
        self.styles.of(row)
    }

    /// The episode time limit, s: failures count as this in restricted
    /// times. On maps whose timeout grows with their area, the longest
    /// episode's end.
    pub fn t_max_s(&self) -> f64 {
        crate::report::time_limit_s(self.manifest, self.records)
    }

    fn summary(&self, row: &str, obstacles: usize) -> Option<&Summary> {
        self.summaries
            .iter()
            .find(|s| s.planner == row && s.obstacles == obstacles)
    }

    /// Width of one row's slot in a count's group, x units (a group is 1).
    fn slot_width(&self) -> f64 {
        GROUP_WIDTH / self.rows().len().max(1) as f64
    }

    /// Horizontal position of row `j` in the group of obstacle count `i` (0-based).
    fn slot(&self, i: usize, j: usize) -> f64 {
        let rows = self.rows().len() as f64;
        i as f64 + 1.0 + (j as f64 - (rows - 1.0) / 2.0) * self.slot_width()
    }

    /// One legend entry per row, its glyph from its style.
    pub fn row_entries(&self, legend: &mut Legend, glyph: fn(RowStyle) -> Glyph) {
        for row in self.rows() {
            legend.push(row.as_str(), glyph(self.style(row)));
        }
    }

    /// The paper's value of `row` at obstacle count index `i`, if the
    /// paper has one.
    fn paper_at(&self, row: &str, i: usize, value: fn(&PublishedRow, usize) -> f64) -> Option<f64> {
        let n = self.counts()[i];
        let index = n.checked_sub(1).filter(|k| *k < PAPER_COUNTS)?;
        paper(row).map(|p| value(p, index))
    }

    /// Every paper value the chart of `value` draws.
    fn paper_values(&self, value: fn(&PublishedRow, usize) -> f64) -> Vec<f64> {
        self.rows()
            .iter()
            .flat_map(|row| {
                (0..self.counts().len()).filter_map(move |i| self.paper_at(row, i, value))
            })
            .collect()
    }

    /// Width of a per-count chart, px: wide enough for every row's slot.
    fn plot_width_px(&self) -> u32 {
        let slots = (self.counts().len() * self.rows().len()) as u32;
        (slots * SLOT_PX + AXES_PX).max(PLOT_MIN_WIDTH_PX)
    }

    /// Axes with one group per obstacle count along x.
    fn count_axes<'a, DB: DrawingBackend>(
        &self,
        plot: &'a DrawingArea<DB, Shift>,
        y: Range<f64>,
        y_desc: &str,
    ) -> Result<Axes<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
        let counts = self.counts();
        let y_range = y.clone();
        let mut chart = ChartBuilder::on(plot)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.5..counts.len() as f64 + 0.5, y)?;
        let x_label = |x: &f64| {
            let i = x.round() as i64 - 1;
            if (x - x.round()).abs() < 1e-6 && i >= 0 && (i as usize) < counts.len() {
                match counts[i as usize] {
                    1 => "1 obstacle".to_string(),
                    n => format!("{n} obstacles"),
                }
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            // Twice the counts: plotters then ticks every half group, every group named.
            .x_labels(counts.len() * 2 + 1)
            .x_label_formatter(&x_label)
            .y_desc(y_desc)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", LABEL_PX - 1))
            .light_line_style(BLACK.mix(LIGHT_MESH))
            .axis_desc_style(("sans-serif", LABEL_PX))
            .draw()?;
        // Lines between the groups, so that a slot is read with its count.
        chart.draw_series((1..counts.len()).map(|i| {
            let x = i as f64 + 0.5;
            PathElement::new(
                vec![(x, y_range.start), (x, y_range.end)],
                BLACK.mix(SEPARATOR_OPACITY),
            )
        }))?;
        Ok(chart)
    }
}

/// Share of a count's group that its slots take.
const GROUP_WIDTH: f64 = 0.8;
/// Width of one slot in a per-count chart, px, and what the axes take.
const SLOT_PX: u32 = 16;
const AXES_PX: u32 = 110;
const PLOT_MIN_WIDTH_PX: u32 = 720;
/// Height of the per-count charts, px.
const HEIGHT_PX: u32 = 560;
/// Obstacle counts in the paper's Table II (1, 2, 3).
pub(super) const PAPER_COUNTS: usize = 3;
/// Padding of a y range: a share of its span, at least this much.
const Y_PAD_SHARE: f64 = 0.06;
const Y_MIN_PAD: f64 = 0.5;
/// Width of an error bar's caps, px.
const CAP_PX: u32 = 8;
/// Opacity of the lines between the counts' groups.
const SEPARATOR_OPACITY: f64 = 0.25;
/// Half-width of a bar over its slot's width, and the bars' opacity
/// (filled rows, and open ones: a team's variants).
const BAR_HALF_WIDTH: f64 = 0.4;
const BAR_OPACITY: f64 = 0.85;
const OPEN_BAR_OPACITY: f64 = 0.3;

/// The paper's row of `row`: its shipped planner's published row, for the
/// paper's single robot only (not a team row, not a variant with settings).
pub(super) fn paper(row: &str) -> Option<&'static PublishedRow> {
    match split_team(row) {
        (base, None | Some(1)) => published(base),
        _ => None,
    }
}

/// How a per-count chart marks a row's value.
#[derive(Clone, Copy)]
enum Mark {
    /// The row's marker with an error bar.
    MarkerAndBar,
    /// A bar from 0 in the row's colour, its marker on top, an error bar.
    Bar,
}

/// What a [`PerCountChart`] draws.
struct Statistic {
    caption: &'static str,
    y_desc: &'static str,
    mark: Mark,
    /// (low, value, high) of a row's summary: the error bar and the mark.
    ours: fn(&Summary) -> (f64, f64, f64),
    /// The paper's value at obstacle count index `i`.
    theirs: fn(&PublishedRow, usize) -> f64,
    /// The error bar's legend entry.
    bar: &'static str,
    /// The lowest the y axis may go.
    floor: f64,
}

/// A chart of one statistic per row and obstacle count, with the paper's
/// value as a × where it has one.
pub(super) struct PerCountChart<'a> {
    data: &'a SweepData<'a>,
    stat: Statistic,
    y: Range<f64>,
    legend: Legend,
}

impl<'a> PerCountChart<'a> {
    fn new(data: &'a SweepData<'a>, stat: Statistic) -> Self {
        let values = data
            .summaries
            .iter()
            .filter(|s| data.rows().contains(&s.planner))
            .flat_map(|s| {
                let (lo, _, hi) = (stat.ours)(s);
                [lo, hi]
            })
            .chain(data.paper_values(stat.theirs))
            .chain(matches!(stat.mark, Mark::Bar).then_some(0.0));
        let y = padded(values, Y_PAD_SHARE, Y_MIN_PAD, stat.floor, 0.0..1.0);
        let mut legend = Legend::new(LEGEND_PX);
        data.row_entries(&mut legend, Glyph::Marker);
        legend.push(stat.bar, Glyph::Line(BLACK, 1, Dash::Solid));
        if !data.paper_values(stat.theirs).is_empty() {
            legend.push("paper (Table II)", Glyph::Cross(EXPLAIN));
        }
        Self {
            data,
            stat,
            y,
            legend,
        }
    }

    /// Reward: mean ± std, as the paper reports it.
    pub(super) fn reward(data: &'a SweepData<'a>) -> Self {
        Self::new(
            data,
            Statistic {
                caption: "Episode reward per obstacle count (mean ± std over episodes)",
                y_desc: "episode reward (sum of normalised step rewards, no unit)",
                mark: Mark::MarkerAndBar,
                ours: |s| {
                    (
                        s.reward_mean - s.reward_std,
                        s.reward_mean,
                        s.reward_mean + s.reward_std,
                    )
                },
                theirs: |r, i| r.reward_mean[i],
                bar: "± std over episodes",
                floor: f64::NEG_INFINITY,
            },
        )
    }

    /// Failures, % of episodes, with their 95 % Wilson intervals.
    pub(super) fn failures(data: &'a SweepData<'a>) -> Self {
        Self::new(
            data,
            Statistic {
                caption: "Failures (collision or timeout) per obstacle count",
                y_desc: "failures, % of episodes",
                mark: Mark::Bar,
                ours: |s| (s.failure_low_pct, s.failure_pct, s.failure_high_pct),
                theirs: |r, i| r.failure_pct[i],
                bar: "95 % Wilson interval",
                floor: 0.0,
            },
        )
    }
}

impl Chart for PerCountChart<'_> {
    fn size(&self) -> (u32, u32) {
        let plot = self.data.plot_width_px();
        (
            plot + self.legend.width_px(HEIGHT_PX - TITLE_AREA_PX),
            HEIGHT_PX,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let data = self.data;
        let stat = &self.stat;
        let plot = self.legend.beside(&titled(root, stat.caption)?)?;
        let mut chart = data.count_axes(&plot, self.y.clone(), stat.y_desc)?;
        let half_width = BAR_HALF_WIDTH * data.slot_width();
        for (j, row) in data.rows().iter().enumerate() {
            let style = data.style(row);
            let values: Vec<(f64, (f64, f64, f64))> = (0..data.counts().len())
                .filter_map(|i| {
                    data.summary(row, data.counts()[i])
                        .map(|s| (data.slot(i, j), (stat.ours)(s)))
                })
                .collect();
            if let Mark::Bar = stat.mark {
                let fill = if style.filled {
                    style.color.mix(BAR_OPACITY)
                } else {
                    style.color.mix(OPEN_BAR_OPACITY)
                };
                chart.draw_series(values.iter().map(|&(x, (_, mid, _))| {
                    Rectangle::new(
                        [(x - half_width, 0.0), (x + half_width, mid)],
                        fill.filled(),
                    )
                }))?;
            }
            let bar_color = match stat.mark {
                Mark::Bar => BLACK,
                Mark::MarkerAndBar => style.color,
            };
            chart.draw_series(values.iter().map(|&(x, (lo, mid, hi))| {
                ErrorBar::new_vertical(x, lo, mid, hi, bar_color.stroke_width(1), CAP_PX)
            }))?;
            chart.draw_series(
                values
                    .iter()
                    .map(|&(x, (_, mid, _))| marker((x, mid), MARKER_PX, style)),
            )?;
            chart.draw_series((0..data.counts().len()).filter_map(|i| {
                data.paper_at(row, i, stat.theirs)
                    .map(|v| paper_cross((data.slot(i, j), v), CROSS_PX, style.color))
            }))?;
        }
        Ok(())
    }
}

/// Completion time per obstacle count by both rules: the distribution of
/// the successful episodes' times (box: quartiles, whiskers: range,
/// black line: median), and the restricted mean (failures count as
/// t_max) ± its 95 % CI as the row's marker; the paper's mean over
/// successful episodes as ×.
pub(super) struct CompletionChart<'a> {
    data: &'a SweepData<'a>,
    legend: Legend,
}

impl<'a> CompletionChart<'a> {
    pub(super) fn new(data: &'a SweepData<'a>) -> Self {
        let mut legend = Legend::new(LEGEND_PX);
        data.row_entries(&mut legend, Glyph::Marker);
        legend.push(
            "successful episodes: quartiles",
            Glyph::Swatch(EXPLAIN, BOX_OPACITY),
        );
        legend.push(
            "successful episodes: median",
            Glyph::Line(BLACK, 2, Dash::Solid),
        );
        legend.push(
            "successful episodes: range",
            Glyph::Line(EXPLAIN, 1, Dash::Solid),
        );
        legend.push(
            format!(
                "restricted mean ± 95 % CI (failures at {} s)",
                data.t_max_s()
            ),
            Glyph::Marker(RowStyle::neutral(EXPLAIN)),
        );
        if !data.paper_values(|r, i| r.completion_time_s[i]).is_empty() {
            legend.push(
                "paper (Table II): mean of successful episodes",
                Glyph::Cross(EXPLAIN),
            );
        }
        Self { data, legend }
    }
}

/// Opacity of the completion boxes.
const BOX_OPACITY: f64 = 0.4;
/// Where in its slot a row's box and its restricted mean go, and the
/// box's half-width, over the slot's width (0: its centre).
const BOX_AT: f64 = -0.18;
const MEAN_AT: f64 = 0.25;
const BOX_HALF_WIDTH: f64 = 0.2;
/// The completion axis ends at most this share above t_max.
const TOP_SHARE: f64 = 1.02;

impl CompletionChart<'_> {
    /// Per obstacle count index and row index: the successful episodes'
    /// completion times, s, and the summary.
    fn times(&self) -> impl Iterator<Item = (usize, usize, Vec<f64>, Option<&Summary>)> + '_ {
        let data = self.data;
        (0..data.counts().len()).flat_map(move |i| {
            let n = data.counts()[i];
            data.rows().iter().enumerate().map(move |(j, row)| {
                let t: Vec<f64> = data
                    .records
                    .iter()
                    .filter(|r| r.planner == *row && r.obstacles == n)
                    .filter_map(|r| r.outcome.completion_time_s())
                    .collect();
                (i, j, t, data.summary(row, n))
            })
        })
    }
}

impl Chart for CompletionChart<'_> {
    fn size(&self) -> (u32, u32) {
        let plot = self.data.plot_width_px();
        (
            plot + self.legend.width_px(HEIGHT_PX - TITLE_AREA_PX),
            HEIGHT_PX,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let data = self.data;
        let t_max = data.t_max_s();
        let caption = "Time to the coverage goal per obstacle count: successful episodes (boxes), restricted mean (markers)";
        let plot = self.legend.beside(&titled(root, caption)?)?;
        let y = padded(
            self.times()
                .flat_map(|(_, _, t, s)| {
                    let restricted = s.map(|s| {
                        [
                            s.completion_restricted_s - s.completion_restricted_ci95_s,
                            s.completion_restricted_s + s.completion_restricted_ci95_s,
                        ]
                    });
                    t.into_iter().chain(restricted.into_iter().flatten())
                })
                .chain(data.paper_values(|r, i| r.completion_time_s[i]))
                .chain([0.0]),
            Y_PAD_SHARE,
            Y_MIN_PAD,
            0.0,
            0.0..t_max,
        );
        let y = y.start..y.end.min(t_max * TOP_SHARE);
        let mut chart = data.count_axes(&plot, y, "simulated time, s")?;
        // A slot holds the box (with the paper's value, a mean of the same
        // episodes) at its left and the restricted mean at its right.
        let slot = data.slot_width();
        let (box_dx, mean_dx, w) = (BOX_AT * slot, MEAN_AT * slot, BOX_HALF_WIDTH * slot);
        for (i, j, times, summary) in self.times() {
            let row = &data.rows()[j];
            let style = data.style(row);
            let x = data.slot(i, j);
            draw_box(&mut chart, x + box_dx, w, &times, style.color)?;
            if let Some(v) = data.paper_at(row, i, |r, i| r.completion_time_s[i]) {
                chart.draw_series([paper_cross((x + box_dx, v), CROSS_PX, style.color)])?;
            }
            if let Some(s) = summary {
                let (mid, ci) = (s.completion_restricted_s, s.completion_restricted_ci95_s);
                let x = x + mean_dx;
                chart.draw_series([ErrorBar::new_vertical(
                    x,
                    mid - ci,
                    mid,
                    (mid + ci).min(t_max),
                    BLACK.stroke_width(1),
                    CAP_PX,
                )])?;
                chart.draw_series([marker((x, mid), MARKER_PX, style)])?;
            }
        }
        Ok(())
    }
}

/// A box of `times` at `x`, half-width `w`: quartiles, median (black),
/// whiskers to the range; nothing for no times.
fn draw_box<DB: DrawingBackend>(
    chart: &mut Axes<'_, DB>,
    x: f64,
    w: f64,
    times: &[f64],
    color: RGBColor,
) -> DrawResult<DB> {
    if times.is_empty() {
        return Ok(());
    }
    let q = |f| quantile(times, f);
    chart.draw_series([PathElement::new(
        vec![(x, q(0.0)), (x, q(1.0))],
        color.stroke_width(1),
    )])?;
    let quartiles = [(x - w, q(0.25)), (x + w, q(0.75))];
    chart.draw_series([Rectangle::new(quartiles, color.mix(BOX_OPACITY).filled())])?;
    chart.draw_series([Rectangle::new(quartiles, color.stroke_width(1))])?;
    chart.draw_series([PathElement::new(
        vec![(x - w, q(0.5)), (x + w, q(0.5))],
        BLACK.stroke_width(2),
    )])?;
    Ok(())
}
