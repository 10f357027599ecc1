//! The charts of a sweep: reward, failures, completion time, runtime and
//! reward against compute, each a [`Chart`] drawn on any plotters backend.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Axes, Chart, DrawResult, PALETTE};
use crate::episode::EpisodeRecord;
use crate::planners::planner_of;
use crate::report::{published, quantile, ComputePoint, PublishedRow, Summary};
use crate::sweep::SweepManifest;

/// What the sweep charts are drawn from.
pub(super) struct SweepData<'a> {
    pub manifest: &'a SweepManifest,
    pub records: &'a [EpisodeRecord],
    pub summaries: &'a [Summary],
}

impl SweepData<'_> {
    fn planners(&self) -> &[String] {
        &self.manifest.planners
    }

    fn counts(&self) -> &[usize] {
        &self.manifest.obstacle_counts
    }

    fn summary(&self, planner: &str, obstacles: usize) -> Option<&Summary> {
        self.summaries
            .iter()
            .find(|s| s.planner == planner && s.obstacles == obstacles)
    }

    /// Horizontal position of planner `j` in the group of obstacle count `i` (0-based).
    fn slot(&self, i: usize, j: usize) -> f64 {
        let planners = self.planners().len() as f64;
        let width = 0.7 / planners;
        i as f64 + 1.0 + (j as f64 - (planners - 1.0) / 2.0) * width
    }

    /// Axes with one group per obstacle count along x.
    fn count_axes<'a, DB: DrawingBackend>(
        &self,
        root: &'a DrawingArea<DB, Shift>,
        caption: &str,
        y: Range<f64>,
        y_desc: &str,
    ) -> Result<Axes<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
        let counts = self.counts();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(caption, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d(0.5..counts.len() as f64 + 0.5, y)?;
        let x_label = |x: &f64| {
            let i = x.round() as i64 - 1;
            if (x - x.round()).abs() < 1e-6 && i >= 0 && (i as usize) < counts.len() {
                format!("{} obstacles", counts[i as usize])
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(counts.len() * 2 + 1)
            .x_label_formatter(&x_label)
            .y_desc(y_desc)
            .draw()?;
        Ok(chart)
    }
}

/// A planner's name in legends and on axes; a planner without a published
/// row (frontier exploration, random) is marked as beyond the paper.
fn label(planner: &str) -> String {
    match published(planner) {
        Some(_) => planner.to_string(),
        None => format!("{planner} (not in paper)"),
    }
}

fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Axes<'a, DB>) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
}

fn legend_box(color: RGBColor) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled())
}

/// How a per-count chart marks a planner's value.
#[derive(Clone, Copy)]
enum Mark {
    /// Mean with a ± std error bar.
    MeanAndSpread,
    /// A bar from 0.
    Bar,
}

/// A chart of one statistic per planner and obstacle count, with the
/// paper's value as a cross.
pub(super) struct PerCountChart<'a> {
    data: &'a SweepData<'a>,
    caption: &'static str,
    y_desc: &'static str,
    y: Range<f64>,
    mark: Mark,
    /// (low, value, high) of a planner's summary.
    ours: fn(&Summary) -> (f64, f64, f64),
    /// The paper's value at obstacle count index `i`.
    theirs: fn(&PublishedRow, usize) -> f64,
    /// Colour of the paper's crosses (`None`: the planner's colour).
    cross: Option<RGBColor>,
}

impl<'a> PerCountChart<'a> {
    /// Reward: mean ± std.
    pub(super) fn reward(data: &'a SweepData<'a>) -> Self {
        let (lo, hi) =
            data.summaries
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                    (
                        lo.min(s.reward_mean - s.reward_std),
                        hi.max(s.reward_mean + s.reward_std),
                    )
                });
        Self {
            data,
            caption: "Episode reward (mean ± std; × = paper)",
            y_desc: "reward",
            y: lo.min(14.0).floor()..hi.max(22.0).ceil(),
            mark: Mark::MeanAndSpread,
            ours: |s| {
                (
                    s.reward_mean - s.reward_std,
                    s.reward_mean,
                    s.reward_mean + s.reward_std,
                )
            },
            theirs: |r, i| r.reward_mean[i],
            cross: None,
        }
    }

    /// Failures, % of episodes.
    pub(super) fn failures(data: &'a SweepData<'a>) -> Self {
        let top = data
            .summaries
            .iter()
            .map(|s| s.failure_pct)
            .fold(10.0, f64::max);
        Self {
            data,
            caption: "Failures (collision or timeout), %  (× = paper)",
            y_desc: "% of episodes",
            y: 0.0..top * 1.15,
            mark: Mark::Bar,
            ours: |s| (0.0, s.failure_pct, s.failure_pct),
            theirs: |r, i| r.failure_pct[i],
            cross: Some(BLACK),
        }
    }
}

impl Chart for PerCountChart<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let data = self.data;
        let mut chart = data.count_axes(root, self.caption, self.y.clone(), self.y_desc)?;
        let half_width = 0.35 / data.planners().len() as f64;
        for (j, p) in data.planners().iter().enumerate() {
            let color = PALETTE[j % PALETTE.len()];
            let values: Vec<(f64, (f64, f64, f64))> = data
                .counts()
                .iter()
                .enumerate()
                .filter_map(|(i, &n)| {
                    data.summary(p, n)
                        .map(|s| (data.slot(i, j), (self.ours)(s)))
                })
                .collect();
            let series = match self.mark {
                Mark::MeanAndSpread => {
                    chart.draw_series(values.iter().map(|&(x, (lo, mid, hi))| {
                        ErrorBar::new_vertical(x, lo, mid, hi, color.filled(), 10)
                    }))?
                }
                Mark::Bar => chart.draw_series(values.iter().map(|&(x, (lo, _, hi))| {
                    Rectangle::new([(x - half_width, lo), (x + half_width, hi)], color.filled())
                }))?,
            };
            series.label(label(p)).legend(legend_box(color));
            if let Some(row) = published(p) {
                let cross = self.cross.unwrap_or(color);
                chart.draw_series(
                    data.counts()
                        .iter()
                        .enumerate()
                        .filter(|(_, &n)| (1..=3).contains(&n))
                        .map(|(i, &n)| {
                            Cross::new(
                                (data.slot(i, j), (self.theirs)(row, n - 1)),
                                6,
                                cross.stroke_width(2),
                            )
                        }),
                )?;
            }
        }
        legend(&mut chart)
    }
}

/// Completion time of the successful episodes: box (quartiles), median,
/// whiskers to min and max.
pub(super) struct CompletionChart<'a>(pub &'a SweepData<'a>);

impl Chart for CompletionChart<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let data = self.0;
        let t_max = data.manifest.scenario.experiment.episode.t_max_s;
        let mut chart = data.count_axes(
            root,
            "Time to the coverage goal, successful episodes (s)",
            0.0..t_max,
            "simulated s",
        )?;
        let w = 0.3 / data.planners().len() as f64;
        for (j, p) in data.planners().iter().enumerate() {
            let color = PALETTE[j % PALETTE.len()];
            let mut boxes = Vec::new();
            for (i, &n) in data.counts().iter().enumerate() {
                let t: Vec<f64> = data
                    .records
                    .iter()
                    .filter(|r| r.planner == *p && r.obstacles == n)
                    .filter_map(|r| r.outcome.completion_time_s())
                    .collect();
                if t.is_empty() {
                    continue;
                }
                let q = |f| quantile(&t, f);
                boxes.push((data.slot(i, j), q(0.25), q(0.5), q(0.75), q(0.0), q(1.0)));
            }
            chart
                .draw_series(boxes.iter().map(|&(x, q1, _, q3, _, _)| {
                    Rectangle::new([(x - w, q1), (x + w, q3)], color.mix(0.5).filled())
                }))?
                .label(label(p))
                .legend(legend_box(color));
            chart.draw_series(boxes.iter().map(|&(x, _, q2, _, _, _)| {
                PathElement::new(vec![(x - w, q2), (x + w, q2)], BLACK.stroke_width(2))
            }))?;
            chart.draw_series(boxes.iter().map(|&(x, _, _, _, min, max)| {
                PathElement::new(vec![(x, min), (x, max)], color.stroke_width(1))
            }))?;
        }
        legend(&mut chart)
    }
}

/// Recommender runtime per call on a log axis; the paper's Python
/// runtimes as crosses.
pub(super) struct RuntimeChart<'a>(pub &'a SweepData<'a>);

/// Bottom of the runtime axis, s.
const RUNTIME_FLOOR_S: f64 = 1e-7;

impl Chart for RuntimeChart<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let data = self.0;
        let planners = data.planners();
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
                (RUNTIME_FLOOR_S..10.0).log_scale(),
            )?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(planners.len() * 2 + 1)
            .x_label_formatter(&|x: &f64| {
                let i = x.round() as i64 - 1;
                if (x - x.round()).abs() < 1e-6 && i >= 0 && (i as usize) < planners.len() {
                    label(&planners[i as usize])
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|y: &f64| format!("{y:.0e}"))
            .draw()?;
        for (j, p) in planners.iter().enumerate() {
            let color = PALETTE[j % PALETTE.len()];
            let x = j as f64 + 1.0;
            let rows: Vec<&Summary> = data.summaries.iter().filter(|s| s.planner == *p).collect();
            let ours =
                rows.iter().map(|s| s.runtime_mean_s).sum::<f64>() / rows.len().max(1) as f64;
            chart.draw_series(std::iter::once(Rectangle::new(
                [
                    (x - 0.2, RUNTIME_FLOOR_S),
                    (x + 0.2, ours.max(RUNTIME_FLOOR_S)),
                ],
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
    }
}

/// Reward and failure rate of every row against its runtime per call (log
/// x), each with its 95 % interval: what quality a planner buys with its
/// compute. Rows of one planner (`mcts`, `mcts:iterations=25`, …) share a
/// colour and are labelled by their settings.
pub(super) struct ComputeChart(pub Vec<ComputePoint>);

impl Chart for ComputeChart {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
        self.panel(
            &left,
            "Reward against runtime per call (± 95 % CI)",
            "reward",
            f64::NEG_INFINITY,
            |c| {
                (
                    c.reward_mean - c.reward_ci95,
                    c.reward_mean,
                    c.reward_mean + c.reward_ci95,
                )
            },
        )?;
        self.panel(
            &right,
            "Failures against runtime per call (95 % Wilson interval)",
            "failure %",
            0.0,
            |c| (c.failure_low_pct, c.failure_pct, c.failure_high_pct),
        )
    }
}

impl ComputeChart {
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        y_desc: &str,
        y_floor: f64,
        value: fn(&ComputePoint) -> (f64, f64, f64),
    ) -> DrawResult<DB> {
        let points = &self.0;
        let runtimes = points.iter().map(|c| c.runtime_mean_s.max(RUNTIME_FLOOR_S));
        let (x_lo, x_hi) = runtimes.fold((f64::INFINITY, 0.0f64), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
        let (y_lo, y_hi) = points
            .iter()
            .map(value)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (l, _, h)| {
                (lo.min(l), hi.max(h))
            });
        let (x_lo, x_hi) = if x_lo <= x_hi {
            (x_lo / 2.0, x_hi * 3.0)
        } else {
            (1e-6, 1.0)
        };
        let pad = ((y_hi - y_lo) * 0.08).max(0.5);
        let y = if y_lo <= y_hi {
            (y_lo - pad).max(y_floor)..(y_hi + pad)
        } else {
            0.0..1.0
        };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d((x_lo..x_hi).log_scale(), y)?;
        chart
            .configure_mesh()
            .x_desc("runtime per recommender call, s (log)")
            .y_desc(y_desc)
            .x_label_formatter(&|x: &f64| format!("{x:.0e}"))
            .draw()?;
        let mut bases: Vec<&str> = Vec::new();
        for c in points {
            let base = planner_of(&c.planner);
            if !bases.contains(&base) {
                bases.push(base);
            }
            let color =
                PALETTE[bases.iter().position(|b| *b == base).expect("pushed") % PALETTE.len()];
            let x = c.runtime_mean_s.max(RUNTIME_FLOOR_S);
            let (lo, mid, hi) = value(c);
            chart.draw_series(std::iter::once(ErrorBar::new_vertical(
                x,
                lo,
                mid,
                hi,
                color.filled(),
                8,
            )))?;
            chart.draw_series(std::iter::once(Circle::new((x, mid), 4, color.filled())))?;
            let text = c
                .planner
                .split_once(':')
                .map_or(c.planner.as_str(), |(_, s)| s);
            chart.draw_series(std::iter::once(Text::new(
                text.to_string(),
                (x * 1.08, mid),
                ("sans-serif", 12).into_font().color(&color),
            )))?;
        }
        // One legend entry per planner, however many rows it has.
        for (k, base) in bases.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(*base)
                .legend(legend_box(color));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
    }
}
