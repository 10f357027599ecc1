//! What every sweep chart shares: the title band, text and mark sizes,
//! the mesh's light lines and tick labels.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Text sizes, px: titles, axis descriptions and legends.
pub(super) const TITLE_PX: u32 = 22;
/// The smallest a title shrinks to on a narrow chart, and the room left beside it, px.
const MIN_TITLE_PX: u32 = 13;
const TITLE_MARGIN_PX: u32 = 20;
pub(super) const LABEL_PX: u32 = 15;
pub(super) const LEGEND_PX: u32 = 14;
/// Radius of a row's marker, px.
pub(super) const MARKER_PX: u32 = 5;
/// Half-size of the paper's ×, px.
pub(super) const CROSS_PX: i32 = 6;
/// The neutral grey of legend entries that explain a mark rather than a row.
pub(super) const EXPLAIN: RGBColor = RGBColor(110, 110, 110);

/// Opacity of the mesh's light lines: there to read values by, not to be seen.
pub(super) const LIGHT_MESH: f64 = 0.04;

/// A tick of a linear axis: whole numbers without decimals, others with one.
pub(super) fn tick(x: &f64) -> String {
    if (x - x.round()).abs() < 1e-9 {
        format!("{x:.0}")
    } else {
        format!("{x:.1}")
    }
}

/// Width and height of `text` in the sans-serif font at `font_px`, px: as
/// the shipped font lays it out, or a generous estimate if it cannot.
pub(super) fn text_size_px(text: &str, font_px: u32) -> (u32, u32) {
    const EM_PER_CHAR: f64 = 0.62;
    const LINE_EM: f64 = 1.2;
    ("sans-serif", font_px)
        .into_font()
        .box_size(text)
        .unwrap_or((
            (text.chars().count() as f64 * font_px as f64 * EM_PER_CHAR) as u32,
            (font_px as f64 * LINE_EM) as u32,
        ))
}

/// Height of the title band atop a chart, px.
pub(super) const TITLE_AREA_PX: u32 = 40;

/// Fills `root` white and writes the chart's title, centred over the
/// whole figure, in a band of [`TITLE_AREA_PX`]; the rest of `root` below it.
pub(super) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    caption: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    titled_in(root, caption, TITLE_AREA_PX, TITLE_PX)
}

/// [`titled`] in a band of `band_px` with text of at most `max_px`.
pub(super) fn titled_in<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    caption: &str,
    band_px: u32,
    max_px: u32,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (top, rest) = root.split_vertically(band_px);
    let (w, h) = top.dim_in_pixel();
    // A long title on a narrow chart takes a smaller font rather than being
    // cut, and one too long even then loses its middle to an ellipsis.
    let fits = |text: &str, px: u32| {
        ("sans-serif", px)
            .into_font()
            .box_size(text)
            .is_ok_and(|(tw, _)| tw + TITLE_MARGIN_PX <= w)
    };
    let smallest = MIN_TITLE_PX.min(max_px);
    let px = (smallest..=max_px)
        .rev()
        .find(|&px| fits(caption, px))
        .unwrap_or(smallest);
    let caption = elided(caption, |text| fits(text, px));
    let font = ("sans-serif", px)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    top.draw(&Text::new(caption, (w as i32 / 2, h as i32 / 2), font))?;
    Ok(rest)
}

/// `text`, or, where it does not `fit`, its start and end around an
/// ellipsis, as much of both as fits (the start gets the odd character).
fn elided(text: &str, fit: impl Fn(&str) -> bool) -> String {
    if fit(text) {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    let around = |keep: usize| -> String {
        let head = keep.div_ceil(2);
        let tail = keep - head;
        let mut s: String = chars[..head].iter().collect();
        s.push('…');
        s.extend(&chars[chars.len() - tail..]);
        s
    };
    (0..chars.len())
        .rev()
        .map(around)
        .find(|s| fit(s))
        .unwrap_or_else(|| "…".to_string())
}

#[cfg(test)]
mod tests {
    use super::elided;

    #[test]
    fn a_title_too_long_keeps_its_start_and_end_around_an_ellipsis() {
        let at_most = |n: usize| move |s: &str| s.chars().count() <= n;
        assert_eq!(elided("floor plan 5", at_most(20)), "floor plan 5");
        let title =
            "learned:weights=learned/building_dagger/policy.safetensors, floor plan 5: timeout";
        let short = elided(title, at_most(31));
        assert_eq!(short.chars().count(), 31);
        assert_eq!(short, "learned:weights…plan 5: timeout");
        assert_eq!(elided(title, at_most(0)), "…");
    }
}
