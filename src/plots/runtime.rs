//! Recommender runtime per call, one line per row with its name on the y
//! axis (names of any length stay apart) on a log time axis ticked at
//! every decade, with the paper's Python runtimes as ×.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::{decade_axis, time_tick, RUNTIME_FLOOR_S};
use super::glyph::{marker, paper_cross};
use super::layout::{
    text_size_px, titled, CROSS_PX, EXPLAIN, LABEL_PX, LEGEND_PX, LIGHT_MESH, MARKER_PX,
    TITLE_AREA_PX,
};
use super::legend::{Glyph, Legend};
use super::style::{Dash, RowStyle};
use super::sweep::{paper, SweepData};
use super::{Chart, DrawResult};
use crate::report::quantile;

/// Share of a row's episodes left out of its whisker at each end.
const WHISKER_TAIL: f64 = 0.05;
/// Height of one row, of the axes and title around them, and the least height, px.
const ROW_PX: u32 = 26;
const FRAME_PX: u32 = 130;
const MIN_HEIGHT_PX: u32 = 360;
/// Width of the plot area right of the row names, px.
const PLOT_WIDTH_PX: u32 = 640;

/// One row's runtime: the mean call over all its calls, and the spread of
/// its episodes' mean calls, s.
struct RowRuntime {
    mean_s: f64,
    low_s: f64,
    high_s: f64,
}

pub(super) struct RuntimeChart<'a> {
    data: &'a SweepData<'a>,
    runtimes: Vec<Option<RowRuntime>>,
    legend: Legend,
}

impl<'a> RuntimeChart<'a> {
    pub(super) fn new(data: &'a SweepData<'a>) -> Self {
        let points = crate::report::compute_points(data.manifest, data.records);
        let runtimes = data
            .rows()
            .iter()
            .map(|row| {
                let mean_s = points.iter().find(|c| c.planner == *row)?.runtime_mean_s;
                let per_episode: Vec<f64> = data
                    .records
                    .iter()
                    .filter(|r| r.planner == *row)
                    .map(|r| r.runtime_mean_s)
                    .collect();
                let floor = |s: f64| s.max(RUNTIME_FLOOR_S);
                Some(RowRuntime {
                    mean_s: floor(mean_s),
                    low_s: floor(quantile(&per_episode, WHISKER_TAIL)),
                    high_s: floor(quantile(&per_episode, 1.0 - WHISKER_TAIL)),
                })
            })
            .collect();
        let mut legend = Legend::new(LEGEND_PX);
        legend.push(
            "mean per call (all calls)",
            Glyph::Marker(RowStyle::neutral(EXPLAIN)),
        );
        legend.push(
            "5–95 % of the episodes' means",
            Glyph::Line(EXPLAIN, 2, Dash::Solid),
        );
        if data.rows().iter().any(|r| paper(r).is_some()) {
            legend.push("paper (Python)", Glyph::Cross(EXPLAIN));
        }
        Self {
            data,
            runtimes,
            legend,
        }
    }

    fn height_px(&self) -> u32 {
        (self.data.rows().len() as u32 * ROW_PX + FRAME_PX).max(MIN_HEIGHT_PX)
    }

    /// Width of the row names on the y axis, px.
    fn names_px(&self) -> u32 {
        const GAP_PX: u32 = 16;
        self.data
            .rows()
            .iter()
            .map(|r| text_size_px(r, LABEL_PX).0)
            .max()
            .unwrap_or(0)
            + GAP_PX
    }
}

impl Chart for RuntimeChart<'_> {
    fn size(&self) -> (u32, u32) {
        let h = self.height_px();
        (
            self.names_px() + PLOT_WIDTH_PX + self.legend.width_px(h - TITLE_AREA_PX),
            h,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let rows = self.data.rows();
        let caption = "Recommender runtime per call (log scale)";
        let plot = self.legend.beside(&titled(root, caption)?)?;
        let x = decade_axis(
            self.runtimes
                .iter()
                .flatten()
                .flat_map(|r| [r.low_s, r.high_s])
                .chain(rows.iter().filter_map(|r| paper(r)).map(|p| p.runtime_s)),
        );
        // Row j at y = n - j: the table's first row on top.
        let n = rows.len();
        let y_of = |j: usize| (n - j) as f64;
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(self.names_px())
            .build_cartesian_2d(x, 0.5..n as f64 + 0.5)?;
        let name = |y: &f64| {
            let j = n as i64 - y.round() as i64;
            if (y - y.round()).abs() < 1e-6 && j >= 0 && (j as usize) < n {
                rows[j as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_y_mesh()
            // Twice the rows: plotters then ticks every half row, every row named.
            .y_labels(2 * n + 1)
            .y_label_formatter(&name)
            .x_label_formatter(&time_tick)
            .label_style(("sans-serif", LABEL_PX))
            .light_line_style(BLACK.mix(LIGHT_MESH))
            .x_desc("time of one recommender call (log scale)")
            .axis_desc_style(("sans-serif", LABEL_PX))
            .draw()?;
        for (j, (row, runtime)) in rows.iter().zip(&self.runtimes).enumerate() {
            let style = self.data.style(row);
            let y = y_of(j);
            if let Some(r) = runtime {
                chart.draw_series([PathElement::new(
                    vec![(r.low_s, y), (r.high_s, y)],
                    style.color.stroke_width(2),
                )])?;
                chart.draw_series([marker((r.mean_s, y), MARKER_PX + 1, style)])?;
            }
            if let Some(p) = paper(row) {
                chart.draw_series([paper_cross((p.runtime_s, y), CROSS_PX, style.color)])?;
            }
        }
        Ok(())
    }
}
