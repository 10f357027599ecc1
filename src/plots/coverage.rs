//! Coverage against time: per row, the mean share of the free cells seen
//! and a band of its spread over the episodes (every obstacle count
//! pooled), with the coverage levels of the report marked; one panel per
//! team size.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::glyph::marker;
use super::layout::{
    tick, titled, EXPLAIN, LABEL_PX, LEGEND_PX, LIGHT_MESH, MARKER_PX, TITLE_AREA_PX,
};
use super::legend::{Glyph, Legend};
use super::style::{split_team, Dash};
use super::sweep::SweepData;
use super::{Chart, DrawResult};
use crate::episode::COVERAGE_LEVELS;
use crate::report::quantile;

/// The band's quantiles over the episodes.
const BAND: (f64, f64) = (0.1, 0.9);
/// Opacity of a row's band.
const BAND_OPACITY: f64 = 0.12;
/// A marker on each line every this many samples (their shapes tell the
/// rows apart where colours are alike), shifted per row so they do not pile up.
const MARKER_EVERY: usize = 12;
/// Size of one panel and the least height, px.
const PANEL_PX: (u32, u32) = (600, 540);
/// The time axis ends at the last episode's end rounded up to this, s.
const TIME_STEP_S: f64 = 10.0;
/// Dash and gap of the coverage levels' lines, px.
const LEVEL_DASH_PX: (u32, u32) = (6, 4);
const LEVEL_DASH: Dash = Dash::Dashed(LEVEL_DASH_PX.0, LEVEL_DASH_PX.1);
/// Offset of a level's label from the right end of its line, px.
const LEVEL_LABEL_OFFSET_PX: (i32, i32) = (-4, 2);
/// Top of the coverage axis, %: a little above 100 so that a full line shows.
const TOP_PCT: f64 = 101.0;
/// Coverage samples are per mille.
const PER_MILLE_TO_PCT: f64 = 0.1;

/// A row's coverage at the sample times, %: mean and band.
struct RowCoverage {
    row: String,
    mean: Vec<f64>,
    low: Vec<f64>,
    high: Vec<f64>,
}

/// The rows of one team size (`None`: a sweep without teams).
struct Panel {
    team: Option<usize>,
    rows: Vec<RowCoverage>,
    /// End of the time axis, s.
    horizon_s: f64,
}

pub(super) struct CoverageChart<'a> {
    data: &'a SweepData<'a>,
    panels: Vec<Panel>,
    /// Time between samples, s.
    period_s: f64,
    legend: Legend,
}

impl<'a> CoverageChart<'a> {
    pub(super) fn new(data: &'a SweepData<'a>) -> Self {
        let e = &data.manifest.scenario.experiment;
        let period_s = e.episode.curve_period_policy_steps as f64
            * e.episode.policy_period_steps as f64
            * e.robot.dt_s;
        let drawn = || {
            data.records
                .iter()
                .filter(|r| !r.coverage_curve.is_empty() && data.rows().contains(&r.planner))
        };
        // The axis ends at the last episode's end: of the whole sweep, or
        // of each panel's team size for a map family, whose teams of eight
        // finish in a fraction of one robot's time.
        let per_panel = !data.manifest.source.is_random();
        let horizon_of = |team: Option<usize>| {
            let end_s = drawn()
                .filter(|r| !per_panel || split_team(&r.planner).1 == team)
                .map(|r| r.sim_time_s)
                .fold(0.0, f64::max);
            ((end_s / TIME_STEP_S).ceil() * TIME_STEP_S)
                .clamp(TIME_STEP_S, data.t_max_s().max(TIME_STEP_S))
        };
        let mut teams: Vec<Option<usize>> = Vec::new();
        for row in data.rows() {
            let team = split_team(row).1;
            if !teams.contains(&team) {
                teams.push(team);
            }
        }
        teams.sort();
        let panels = teams
            .into_iter()
            .map(|team| {
                let horizon_s = horizon_of(team);
                let samples = (horizon_s / period_s).ceil() as usize + 1;
                Panel {
                    team,
                    horizon_s,
                    rows: data
                        .rows()
                        .iter()
                        .filter(|row| split_team(row).1 == team)
                        .filter_map(|row| {
                            let curves: Vec<&[u16]> = drawn()
                                .filter(|r| r.planner == *row)
                                .map(|r| r.coverage_curve.as_slice())
                                .collect();
                            row_coverage(row, &curves, samples)
                        })
                        .collect(),
                }
            })
            .collect();
        let mut legend = Legend::new(LEGEND_PX);
        data.row_entries(&mut legend, Glyph::MarkerLine);
        legend.push("lines: mean over episodes", Glyph::Heading);
        legend.push("(an ended episode keeps its last value)", Glyph::Heading);
        legend.push(
            format!("{:.0}–{:.0} % of episodes", 100.0 * BAND.0, 100.0 * BAND.1),
            Glyph::Swatch(EXPLAIN, 3.0 * BAND_OPACITY),
        );
        legend.push("coverage levels", Glyph::Line(EXPLAIN, 1, LEVEL_DASH));
        Self {
            data,
            panels,
            period_s,
            legend,
        }
    }
}

/// The mean and band of `curves` (per mille, an episode's last value
/// carried on after its end) at `samples` sample times, %; `None`
/// without curves.
fn row_coverage(row: &str, curves: &[&[u16]], samples: usize) -> Option<RowCoverage> {
    if curves.is_empty() {
        return None;
    }
    let mut c = RowCoverage {
        row: row.to_string(),
        mean: Vec::with_capacity(samples),
        low: Vec::with_capacity(samples),
        high: Vec::with_capacity(samples),
    };
    for k in 0..samples {
        let at: Vec<f64> = curves
            .iter()
            .map(|curve| curve[k.min(curve.len() - 1)] as f64 * PER_MILLE_TO_PCT)
            .collect();
        c.mean.push(at.iter().sum::<f64>() / at.len() as f64);
        c.low.push(quantile(&at, BAND.0));
        c.high.push(quantile(&at, BAND.1));
    }
    Some(c)
}

impl Chart for CoverageChart<'_> {
    fn size(&self) -> (u32, u32) {
        let (w, h) = PANEL_PX;
        let panels = self.panels.len().max(1) as u32;
        (panels * w + self.legend.width_px(h - TITLE_AREA_PX), h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let caption = if self.data.manifest.source.is_random() {
            "Coverage of the free cells against time, every obstacle count pooled".to_string()
        } else {
            format!(
                "Coverage of the cells to cover against time on {}, over its {} maps",
                self.data
                    .manifest
                    .source
                    .family(&self.data.manifest.scenario),
                self.data.manifest.maps
            )
        };
        let plot = self.legend.beside(&titled(root, &caption)?)?;
        let cells = plot.split_evenly((1, self.panels.len().max(1)));
        for (cell, panel) in cells.iter().zip(&self.panels) {
            self.panel(cell, panel)?;
        }
        Ok(())
    }
}

impl CoverageChart<'_> {
    fn panel<DB: DrawingBackend>(
        &self,
        cell: &DrawingArea<DB, Shift>,
        panel: &Panel,
    ) -> DrawResult<DB> {
        let caption = match panel.team {
            // A sweep of single robots needs no panel title.
            _ if self.panels.len() == 1 && panel.team.unwrap_or(1) == 1 => String::new(),
            None | Some(1) => "single robot".into(),
            Some(k) => format!("teams of {k}"),
        };
        let mut chart = ChartBuilder::on(cell)
            .caption(caption, ("sans-serif", LABEL_PX + 2))
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..panel.horizon_s, 0.0..TOP_PCT)?;
        chart
            .configure_mesh()
            .x_desc("simulated time, s")
            .y_desc("free cells seen, %")
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", LABEL_PX - 1))
            .light_line_style(BLACK.mix(LIGHT_MESH))
            .axis_desc_style(("sans-serif", LABEL_PX))
            .draw()?;
        if panel.rows.is_empty() {
            let (w, h) = cell.dim_in_pixel();
            let font = ("sans-serif", LABEL_PX)
                .into_font()
                .color(&EXPLAIN)
                .pos(Pos::new(HPos::Center, VPos::Center));
            return cell.draw(&Text::new(
                "no coverage curves: rows written before they were recorded",
                (w as i32 / 2, h as i32 / 2),
                font,
            ));
        }
        let t = |k: usize| (k as f64 * self.period_s).min(panel.horizon_s);
        for c in &panel.rows {
            let color = self.data.style(&c.row).color;
            let band: Vec<(f64, f64)> = (0..c.high.len())
                .map(|k| (t(k), c.high[k]))
                .chain((0..c.low.len()).rev().map(|k| (t(k), c.low[k])))
                .collect();
            chart.draw_series([Polygon::new(band, color.mix(BAND_OPACITY).filled())])?;
        }
        for level in COVERAGE_LEVELS {
            let y = 100.0 * level;
            chart.draw_series(DashedLineSeries::new(
                [(0.0, y), (panel.horizon_s, y)],
                LEVEL_DASH_PX.0,
                LEVEL_DASH_PX.1,
                EXPLAIN.stroke_width(1),
            ))?;
            chart.draw_series([EmptyElement::at((panel.horizon_s, y))
                + Text::new(
                    format!("{y:.0} %"),
                    LEVEL_LABEL_OFFSET_PX,
                    ("sans-serif", LABEL_PX - 2)
                        .into_font()
                        .color(&EXPLAIN)
                        .pos(Pos::new(HPos::Right, VPos::Top)),
                )])?;
        }
        for (j, c) in panel.rows.iter().enumerate() {
            let style = self.data.style(&c.row);
            let line = c.mean.iter().enumerate().map(|(k, &v)| (t(k), v));
            let stroke = style.color.stroke_width(2);
            match style.dash {
                Dash::Solid => {
                    chart.draw_series(LineSeries::new(line, stroke))?;
                }
                Dash::Dashed(on, off) => {
                    chart.draw_series(DashedLineSeries::new(line, on, off, stroke))?;
                }
            }
            let shift = j * MARKER_EVERY / panel.rows.len().max(1);
            chart.draw_series(
                c.mean
                    .iter()
                    .enumerate()
                    .skip(shift)
                    .step_by(MARKER_EVERY)
                    .map(|(k, &v)| marker((t(k), v), MARKER_PX - 1, style)),
            )?;
        }
        Ok(())
    }
}
