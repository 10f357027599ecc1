//! Figures of a sweep (PNG and SVG, with `plotters`) and of single episodes
//! in the style of the paper's Figs. 3–4 (`plots/episode.rs`). Every chart
//! draws a row in one look ([`style`]: a colour per planner, a marker per
//! team size or variant), keeps its legend in a panel of its own beside
//! the data ([`legend`]) and ticks log axes at every decade ([`axis`]).

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::anyhow;
use plotters::prelude::*;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;

mod axis;
mod channel;
mod compute;
mod coverage;
mod episode;
mod gif;
mod glyph;
mod layout;
mod legend;
mod runtime;
mod style;
mod sweep;

pub use axis::short_count;
pub use episode::{episode_animation, episode_figure, episode_frame, ANIMATION_SIZE};

use channel::ChannelChart;
use compute::ComputeChart;
use coverage::CoverageChart;
use runtime::RuntimeChart;
use style::Styles;
use sweep::{CompletionChart, PerCountChart, SweepData};

use crate::episode::EpisodeRecord;
use crate::report::Summary;
use crate::sweep::SweepManifest;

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

/// A chart in metres of the world frame (or any two f64 axes).
type Axes<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A picture drawable on any plotters backend, so that one drawing serves
/// the PNG and the SVG.
trait Chart {
    /// Width and height, px: what the chart needs for its rows and legend.
    fn size(&self) -> (u32, u32);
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

/// Draws `chart` into `stem.png` and `stem.svg`; returns the two paths.
fn write_png_and_svg(stem: &Path, chart: &impl Chart) -> anyhow::Result<Vec<PathBuf>> {
    let size = chart.size();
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
    draw_on(SVGBackend::new(&svg, size).into_drawing_area(), chart, &svg)?;
    Ok(vec![png, svg])
}

/// Writes the charts of a sweep into `dir`: coverage against time and
/// runtime per call, and for random maps reward, failures and completion
/// time per obstacle count and what compute buys (a map family is one
/// group, whose numbers its table holds). Returns the files written.
pub fn sweep_figures(
    dir: &Path,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
    summaries: &[Summary],
) -> anyhow::Result<Vec<PathBuf>> {
    // Legends are laid out with the shipped font's metrics.
    register_font();
    std::fs::create_dir_all(dir)?;
    let data = SweepData {
        manifest,
        records,
        summaries,
        styles: Styles::new(&manifest.planners),
    };
    let mut written = write_png_and_svg(&dir.join("coverage"), &CoverageChart::new(&data))?;
    written.extend(write_png_and_svg(
        &dir.join("runtime"),
        &RuntimeChart::new(&data),
    )?);
    if !manifest.source.is_random() {
        return Ok(written);
    }
    written.extend(write_png_and_svg(
        &dir.join("reward"),
        &PerCountChart::reward(&data),
    )?);
    written.extend(write_png_and_svg(
        &dir.join("failure"),
        &PerCountChart::failures(&data),
    )?);
    written.extend(write_png_and_svg(
        &dir.join("completion_time"),
        &CompletionChart::new(&data),
    )?);
    written.extend(write_png_and_svg(
        &dir.join("compute"),
        &ComputeChart::new(&data),
    )?);
    Ok(written)
}

/// Writes the chart of a sweep whose rows name a radio
/// ([`crate::report::is_channel_sweep`]): its rows are too many for the
/// per-row charts, so one chart of time against the channel
/// (`channel.png`, `.svg`) stands for them. Returns the files written.
pub fn channel_figures(
    dir: &Path,
    manifest: &SweepManifest,
    records: &[EpisodeRecord],
) -> anyhow::Result<Vec<PathBuf>> {
    register_font();
    std::fs::create_dir_all(dir)?;
    write_png_and_svg(&dir.join("channel"), &ChannelChart::new(manifest, records))
}
