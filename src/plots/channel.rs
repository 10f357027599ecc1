//! The channel chart of a sweep whose rows name a radio: restricted
//! completion time against the channel, one panel per range and
//! line-of-sight rule, loss and latency along each panel's x axis, a
//! marker with its 95 % interval per planner, and each planner's time
//! under the perfect channel as a dashed line across the panel.

use std::collections::BTreeMap;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::padded;
use super::glyph::marker;
use super::layout::{tick, titled, EXPLAIN, LABEL_PX, LEGEND_PX, LIGHT_MESH, MARKER_PX};
use super::legend::{Glyph, Legend};
use super::style::{Dash, RowStyle, Styles};
use super::{Chart, DrawResult};
use crate::config::{CommsConfig, ExperimentConfig};
use crate::episode::EpisodeRecord;
use crate::planners::{with_channel, without_channel};
use crate::report::{completion_or_t_max, mean_std_ci};
use crate::sweep::SweepManifest;

/// Size of one panel, px.
const PANEL_PX: (u32, u32) = (360, 300);
/// Dash of a planner's perfect-channel line, px on and off.
const PERFECT_DASH: (u32, u32) = (6, 4);
/// Share of a loss/latency slot the planners' markers spread over.
const SPREAD: f64 = 0.6;

/// A channel's place in the chart: its panel (range, line of sight) and
/// its slot (loss, latency). Panels sort by line of sight (the figure's
/// rows), then by range, longest first (its columns); ranges are kept as
/// millimetres so that they sort.
type PanelKey = (bool, std::cmp::Reverse<u64>);
type SlotKey = (u64, usize);

fn keys(c: &CommsConfig) -> (PanelKey, SlotKey) {
    let range_mm = if c.range_m.is_finite() {
        (c.range_m * 1000.0).round() as u64
    } else {
        u64::MAX
    };
    let loss_ppm = (c.loss * 1e6).round() as u64;
    (
        (c.line_of_sight, std::cmp::Reverse(range_mm)),
        (loss_ppm, c.latency_periods),
    )
}

/// One planner's restricted completion under one channel: mean and the
/// half-width of its 95 % interval, s.
#[derive(Clone, Copy)]
struct Point {
    mean_s: f64,
    ci_s: f64,
}

pub(super) struct ChannelChart {
    planners: Vec<String>,
    styles: Styles,
    panels: Vec<(PanelKey, String)>,
    slots: Vec<(SlotKey, String)>,
    points: BTreeMap<(String, PanelKey, SlotKey), Point>,
    perfect: BTreeMap<String, Point>,
    legend: Legend,
}

impl ChannelChart {
    /// The chart of `manifest`'s team rows (one team size: the largest).
    pub(super) fn new(manifest: &SweepManifest, records: &[EpisodeRecord]) -> Self {
        let t_max = crate::report::time_limit_s(manifest, records);
        let robots = manifest.robots.iter().copied().max().unwrap_or(1);
        let point = |row: &str| {
            let times: Vec<f64> = records
                .iter()
                .filter(|r| r.planner == row && r.robots == robots)
                .map(|r| completion_or_t_max(r, t_max))
                .collect();
            (!times.is_empty()).then(|| {
                let (mean_s, _, ci_s) = mean_std_ci(&times);
                Point { mean_s, ci_s }
            })
        };
        let mut planners: Vec<String> = Vec::new();
        let mut panels = BTreeMap::new();
        let mut slots = BTreeMap::new();
        let mut points = BTreeMap::new();
        let mut perfect = BTreeMap::new();
        for row in &manifest.planners {
            let base = without_channel(row).to_string();
            if !planners.contains(&base) {
                planners.push(base.clone());
            }
            let Some((_, channel)) = row.split_once('@') else {
                if let Some(p) = point(row) {
                    perfect.insert(base, p);
                }
                continue;
            };
            // The sweep checked every row's channel before it ran.
            let Ok(experiment) = with_channel(&ExperimentConfig::default(), channel) else {
                continue;
            };
            let c = &experiment.team.comms;
            let (panel, slot) = keys(c);
            let range = if c.range_m.is_finite() {
                format!("range {} m", tick(&c.range_m))
            } else {
                "any range".to_string()
            };
            let walls = if c.line_of_sight {
                "walls block"
            } else {
                "through walls"
            };
            panels.insert(panel, format!("{range}, {walls}"));
            slots.insert(slot, format!("{} / {}", tick(&c.loss), c.latency_periods));
            if let Some(p) = point(row) {
                points.insert((base, panel, slot), p);
            }
        }
        let styles = Styles::new(&planners);
        let mut legend = Legend::new(LEGEND_PX);
        for p in &planners {
            legend.push(p.clone(), Glyph::Marker(styles.of(p)));
        }
        legend.push("mean ± 95 % CI", Glyph::Line(EXPLAIN, 1, Dash::Solid));
        legend.push(
            "perfect channel",
            Glyph::Line(EXPLAIN, 2, Dash::Dashed(PERFECT_DASH.0, PERFECT_DASH.1)),
        );
        Self {
            planners,
            styles,
            panels: panels.into_iter().collect(),
            slots: slots.into_iter().collect(),
            points,
            perfect,
            legend,
        }
    }

    /// Panels per row of the figure: the line-of-sight rules are its rows.
    fn grid(&self) -> (u32, u32) {
        let rules = 1 + u32::from(
            self.panels.iter().any(|(k, _)| k.0) && self.panels.iter().any(|(k, _)| !k.0),
        );
        let columns = (self.panels.len() as u32).div_ceil(rules).max(1);
        (columns, rules)
    }
}

impl Chart for ChannelChart {
    fn size(&self) -> (u32, u32) {
        let (columns, rows) = self.grid();
        let h = rows * PANEL_PX.1 + 40;
        (columns * PANEL_PX.0 + self.legend.width_px(h), h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let caption = "Time to the coverage goal under the channel (failures at t_max)";
        let plot = self.legend.beside(&titled(root, caption)?)?;
        let (columns, rows) = self.grid();
        let y = padded(
            self.points
                .values()
                .chain(self.perfect.values())
                .flat_map(|p| [p.mean_s - p.ci_s, p.mean_s + p.ci_s]),
            0.08,
            1.0,
            0.0,
            0.0..1.0,
        );
        let n_slots = self.slots.len().max(1);
        let labels: Vec<&str> = self.slots.iter().map(|(_, l)| l.as_str()).collect();
        let areas = plot.split_evenly((rows as usize, columns as usize));
        for ((panel, title), area) in self.panels.iter().zip(areas) {
            let mut chart = ChartBuilder::on(&area)
                .caption(title, ("sans-serif", LABEL_PX))
                .margin(8)
                .x_label_area_size(44)
                .y_label_area_size(48)
                .build_cartesian_2d(-0.5..n_slots as f64 - 0.5, y.clone())?;
            let slot_label = |x: &f64| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 {
                    labels
                        .get(k as usize)
                        .map_or(String::new(), |l| l.to_string())
                } else {
                    String::new()
                }
            };
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(2 * n_slots + 1)
                .x_label_formatter(&slot_label)
                .y_label_formatter(&tick)
                .label_style(("sans-serif", LABEL_PX - 2))
                .light_line_style(BLACK.mix(LIGHT_MESH))
                .x_desc("loss / latency (periods)")
                .y_desc("restricted completion s")
                .axis_desc_style(("sans-serif", LABEL_PX - 2))
                .draw()?;
            let width = SPREAD / self.planners.len().max(1) as f64;
            for (j, planner) in self.planners.iter().enumerate() {
                let style: RowStyle = self.styles.of(planner);
                if let Some(p) = self.perfect.get(planner) {
                    chart.draw_series(DashedLineSeries::new(
                        [(-0.5, p.mean_s), (n_slots as f64 - 0.5, p.mean_s)],
                        PERFECT_DASH.0,
                        PERFECT_DASH.1,
                        style.color.mix(0.7).stroke_width(2),
                    ))?;
                }
                let offset = (j as f64 - (self.planners.len() as f64 - 1.0) / 2.0) * width;
                for (i, (slot, _)) in self.slots.iter().enumerate() {
                    let Some(p) = self.points.get(&(planner.clone(), *panel, *slot)) else {
                        continue;
                    };
                    let x = i as f64 + offset;
                    chart.draw_series([PathElement::new(
                        vec![(x, p.mean_s - p.ci_s), (x, p.mean_s + p.ci_s)],
                        style.color.stroke_width(1),
                    )])?;
                    chart.draw_series([marker((x, p.mean_s), MARKER_PX - 1, style)])?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_sort_into_panels_by_range_and_slots_by_loss() {
        let at = |range_m: f64, los: bool, loss: f64, latency: usize| CommsConfig {
            range_m,
            line_of_sight: los,
            loss,
            latency_periods: latency,
            ..CommsConfig::radio()
        };
        let (any, _) = keys(&at(f64::INFINITY, false, 0.0, 0));
        let (ten, _) = keys(&at(10.0, false, 0.0, 0));
        let (five, _) = keys(&at(5.0, false, 0.0, 0));
        assert!(
            any < ten && ten < five,
            "any range first, then the longer ranges"
        );
        let (_, a) = keys(&at(5.0, false, 0.5, 2));
        let (_, b) = keys(&at(5.0, false, 0.9, 0));
        assert!(a < b);
        assert!(
            five < keys(&at(f64::INFINITY, true, 0.0, 0)).0,
            "walls block: the second row"
        );
    }
}
