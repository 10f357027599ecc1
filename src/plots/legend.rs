//! Legends as panels of their own beside the plot area, so that they never
//! cover data: one entry per row (its marker, line or box as drawn) and
//! the chart's other marks (the paper's ×, bands, levels).

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::glyph::{arrowhead, marker, paper_cross};
use super::layout::text_size_px;
use super::style::{Dash, RowStyle};
use super::DrawResult;

/// What an entry shows left of its label.
#[derive(Debug, Clone, Copy)]
pub(super) enum Glyph {
    /// A row's marker.
    Marker(RowStyle),
    /// A row's marker on a short line in the row's dash.
    MarkerLine(RowStyle),
    /// A line of a colour, width (px) and dash.
    Line(RGBColor, u32, Dash),
    /// A filled box of a colour and opacity (bars, boxes, bands).
    Swatch(RGBColor, f64),
    /// A × in a colour, edged in black (the paper's values, targets).
    Cross(RGBColor),
    /// An arrowhead pointing right (a direction of travel).
    Arrow(RGBColor),
    /// None: the label is a heading.
    Heading,
}

/// A legend: its entries and its text size.
pub(super) struct Legend {
    entries: Vec<(String, Glyph)>,
    font_px: u32,
}

/// Width of the glyph column and the gap after it, over the font size.
const GLYPH_EM: f64 = 2.2;
/// Height of an entry over the font size.
const LINE_EM: f64 = 1.5;
/// Padding around the entries and between columns, px.
const PAD_PX: u32 = 10;
/// A marker's radius and an arrowhead's length over the font size.
const MARKER_EM: f64 = 0.4;
const ARROW_EM: f64 = 0.8;
/// Share of the glyph column a glyph takes (the rest is the gap to its label).
const GLYPH_SHARE: f64 = 0.8;
/// Opacity of the legend's frame.
const FRAME_OPACITY: f64 = 0.4;

impl Legend {
    pub fn new(font_px: u32) -> Self {
        Self {
            entries: Vec::new(),
            font_px,
        }
    }

    pub fn push(&mut self, label: impl Into<String>, glyph: Glyph) {
        self.entries.push((label.into(), glyph));
    }

    fn font(&self) -> FontDesc<'static> {
        ("sans-serif", self.font_px).into_font()
    }

    fn line_px(&self) -> u32 {
        (self.font_px as f64 * LINE_EM).ceil() as u32
    }

    fn glyph_px(&self) -> u32 {
        (self.font_px as f64 * GLYPH_EM).ceil() as u32
    }

    /// Width of a label, px.
    fn text_px(&self, text: &str) -> u32 {
        text_size_px(text, self.font_px).0
    }

    /// Columns the entries need to fit in `height_px`.
    fn columns(&self, height_px: u32) -> usize {
        let rows = (height_px.saturating_sub(2 * PAD_PX) / self.line_px()).max(1) as usize;
        self.entries.len().div_ceil(rows).max(1)
    }

    fn rows(&self, height_px: u32) -> usize {
        self.entries.len().div_ceil(self.columns(height_px)).max(1)
    }

    fn column_px(&self) -> u32 {
        let text = self
            .entries
            .iter()
            .map(|(label, glyph)| {
                let indent = if matches!(glyph, Glyph::Heading) {
                    0
                } else {
                    self.glyph_px()
                };
                indent + self.text_px(label)
            })
            .max()
            .unwrap_or(0);
        text + PAD_PX
    }

    /// Width of the panel that holds the legend in `height_px`, px.
    pub fn width_px(&self, height_px: u32) -> u32 {
        if self.entries.is_empty() {
            return 0;
        }
        self.columns(height_px) as u32 * self.column_px() + 2 * PAD_PX
    }

    /// Height of a strip `width_px` wide that holds the legend in as many
    /// columns as fit, px.
    pub fn height_px(&self, width_px: u32) -> u32 {
        if self.entries.is_empty() {
            return 0;
        }
        let columns = (width_px.saturating_sub(2 * PAD_PX) / self.column_px()).max(1) as usize;
        let rows = self.entries.len().div_ceil(columns) as u32;
        rows * self.line_px() + 2 * PAD_PX
    }

    /// Splits `area` into the plot area and, at its right, the legend's
    /// panel, and draws the legend there.
    pub fn beside<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
        let (w, h) = area.dim_in_pixel();
        let (plot, panel) = area.split_horizontally(w.saturating_sub(self.width_px(h)));
        self.draw(&panel)?;
        Ok(plot)
    }

    /// Draws the entries top-down, column by column, into `panel`.
    pub fn draw<DB: DrawingBackend>(&self, panel: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        if self.entries.is_empty() {
            return Ok(());
        }
        let (_, h) = panel.dim_in_pixel();
        let rows = self.rows(h);
        let (line, glyph_w, column_w) = (self.line_px(), self.glyph_px(), self.column_px());
        let height = rows as u32 * line + PAD_PX;
        let width = self.columns(h) as u32 * column_w + PAD_PX;
        panel.draw(&Rectangle::new(
            [
                (0, PAD_PX as i32 / 2),
                (width as i32, (height + PAD_PX / 2) as i32),
            ],
            BLACK.mix(FRAME_OPACITY).stroke_width(1),
        ))?;
        let text = self
            .font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (i, (label, glyph)) in self.entries.iter().enumerate() {
            let x = (PAD_PX + (i / rows) as u32 * column_w) as i32;
            let y = (PAD_PX + (i % rows) as u32 * line + line / 2) as i32;
            let text_x = match glyph {
                Glyph::Heading => x,
                _ => x + glyph_w as i32,
            };
            self.draw_glyph(panel, *glyph, (x, y))?;
            panel.draw(&Text::new(label.as_str(), (text_x, y), text.clone()))?;
        }
        Ok(())
    }

    /// Draws `glyph` in the glyph column whose left middle is `(x, y)`.
    fn draw_glyph<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        glyph: Glyph,
        (x, y): (i32, i32),
    ) -> DrawResult<DB> {
        let w = (self.glyph_px() as f64 * GLYPH_SHARE) as i32;
        let centre = (x + w / 2, y);
        let radius = (self.font_px as f64 * MARKER_EM).round() as u32;
        let half = (self.font_px / 2) as i32;
        match glyph {
            Glyph::Heading => Ok(()),
            Glyph::Marker(style) => panel.draw(&marker(centre, radius, style)),
            Glyph::MarkerLine(style) => {
                draw_segment(panel, [(x, y), (x + w, y)], style.color, 2, style.dash)?;
                panel.draw(&marker(centre, radius, style))
            }
            Glyph::Line(color, width, dash) => {
                draw_segment(panel, [(x, y), (x + w, y)], color, width, dash)
            }
            Glyph::Swatch(color, opacity) => panel.draw(&Rectangle::new(
                [(x, y - half), (x + w, y + half)],
                color.mix(opacity).filled(),
            )),
            Glyph::Cross(color) => panel.draw(&paper_cross(centre, half, color)),
            Glyph::Arrow(color) => {
                draw_segment(panel, [(x, y), (x + w, y)], color, 2, Dash::Solid)?;
                let tip = (x + w, y);
                match arrowhead(tip, (1.0, 0.0), self.font_px as f64 * ARROW_EM, color) {
                    Some(head) => panel.draw(&head),
                    None => Ok(()),
                }
            }
        }
    }
}

/// A line from `ends[0]` to `ends[1]` (pixels of `panel`) in `dash`.
fn draw_segment<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    ends: [(i32, i32); 2],
    color: RGBColor,
    width: u32,
    dash: Dash,
) -> DrawResult<DB> {
    let style = color.stroke_width(width);
    match dash {
        Dash::Solid => panel.draw(&PathElement::new(ends.to_vec(), style)),
        Dash::Dashed(on, off) => {
            panel.draw(&DashedPathElement::new(ends, on as i32, off as i32, style))
        }
    }
}
