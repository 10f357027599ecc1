//! Glyphs drawn in pixels at a point of a chart or of a legend: row
//! markers of every [`Shape`], open or filled; the paper's ×; arrowheads
//! that show a path's direction. Each is a polygon and an outline in
//! pixels around its point, so its size does not depend on the axes.

use plotters::element::ComposedElement;
use plotters::prelude::*;

use super::style::{RowStyle, Shape};

/// A glyph at a point of coordinates `C`: a filled polygon and an outline.
pub(super) type PixelGlyph<C, DB> =
    ComposedElement<C, DB, Polygon<(i32, i32)>, PathElement<(i32, i32)>>;
/// The paper's ×: a black × under a thinner coloured one.
pub(super) type CrossGlyph<C, DB> =
    ComposedElement<C, DB, Polygon<(i32, i32)>, Polygon<(i32, i32)>>;

/// Corners of the polygon that draws a circle.
const CIRCLE_CORNERS: usize = 16;

/// Offsets in pixels of a regular polygon of `corners` around the point,
/// radius `r` px, the first corner at `start` rad (0: right; pixel y grows
/// down).
fn polygon(corners: usize, r: f64, start: f64) -> Vec<(i32, i32)> {
    (0..corners)
        .map(|i| {
            let a = start + std::f64::consts::TAU * i as f64 / corners as f64;
            ((r * a.cos()).round() as i32, (r * a.sin()).round() as i32)
        })
        .collect()
}

/// `shape`'s corners at radius `r` px. Polygons other than the circle are
/// drawn larger so that all shapes look the same size.
fn corners(shape: Shape, r: f64) -> Vec<(i32, i32)> {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    const POLYGON_SCALE: f64 = 1.2;
    const TRIANGLE_SCALE: f64 = 1.4;
    let (p, t) = (r * POLYGON_SCALE, r * TRIANGLE_SCALE);
    match shape {
        Shape::Circle => polygon(CIRCLE_CORNERS, r, 0.0),
        Shape::TriangleUp => polygon(3, t, -FRAC_PI_2),
        Shape::TriangleDown => polygon(3, t, FRAC_PI_2),
        Shape::Square => polygon(4, p, FRAC_PI_4),
        Shape::Diamond => polygon(4, p * 1.1, 0.0),
        Shape::Pentagon => polygon(5, p, -FRAC_PI_2),
    }
}

/// `vertices` filled in `fill` and outlined in `edge`, around `at`.
fn outlined<C, DB: DrawingBackend>(
    at: C,
    vertices: Vec<(i32, i32)>,
    fill: ShapeStyle,
    edge: ShapeStyle,
) -> PixelGlyph<C, DB> {
    let closed: Vec<(i32, i32)> = vertices.iter().chain(vertices.first()).copied().collect();
    EmptyElement::at(at) + Polygon::new(vertices, fill) + PathElement::new(closed, edge)
}

/// Share of black in a filled marker's edge: it keeps overlapping markers apart.
const EDGE_DARKENING: f64 = 0.45;
/// Edge of an open marker, px.
const OPEN_EDGE_PX: u32 = 2;

/// The marker of a row ([`RowStyle`]) at `at`, radius `radius` px:
/// filled with a darker edge, or open (white inside, a coloured edge).
pub(super) fn marker<C, DB: DrawingBackend>(
    at: C,
    radius: u32,
    style: RowStyle,
) -> PixelGlyph<C, DB> {
    let RGBColor(r, g, b) = style.color;
    let dark = |c: u8| (c as f64 * (1.0 - EDGE_DARKENING)) as u8;
    let (fill, edge) = if style.filled {
        (
            style.color.filled(),
            RGBColor(dark(r), dark(g), dark(b)).stroke_width(1),
        )
    } else {
        (WHITE.filled(), style.color.stroke_width(OPEN_EDGE_PX))
    };
    outlined(at, corners(style.shape, radius as f64), fill, edge)
}

/// Half-widths of the paper's × arms: its black edge and its coloured core, px.
const CROSS_EDGE_PX: f64 = 2.2;
const CROSS_CORE_PX: f64 = 1.3;

/// A × of arms `s` px long from the centre and `e` px half-wide: a plus
/// sign's twelve corners turned by 45°.
fn x_polygon(s: f64, e: f64) -> Vec<(i32, i32)> {
    let plus = [
        (e, s),
        (-e, s),
        (-e, e),
        (-s, e),
        (-s, -e),
        (-e, -e),
        (-e, -s),
        (e, -s),
        (e, -e),
        (s, -e),
        (s, e),
        (e, e),
    ];
    let c = std::f64::consts::FRAC_1_SQRT_2;
    plus.iter()
        .map(|&(x, y)| (((x - y) * c).round() as i32, ((x + y) * c).round() as i32))
        .collect()
}

/// The paper's value at `at`: a × in `color` edged in black (legible on a
/// bar of the same colour), arms `size` px from its centre along each axis.
pub(super) fn paper_cross<C, DB: DrawingBackend>(
    at: C,
    size: i32,
    color: RGBColor,
) -> CrossGlyph<C, DB> {
    let arm = size as f64 * std::f64::consts::SQRT_2;
    EmptyElement::at(at)
        + Polygon::new(
            x_polygon(arm + CROSS_EDGE_PX - CROSS_CORE_PX, CROSS_EDGE_PX),
            BLACK.filled(),
        )
        + Polygon::new(x_polygon(arm, CROSS_CORE_PX), color.filled())
}

/// Half-width of an arrowhead over its length.
const ARROW_HALF_WIDTH: f64 = 0.6;

/// A filled arrowhead with its tip at `tip`, `length` px long, pointing
/// along `direction` (pixels, y down).
pub(super) fn arrowhead<C, DB: DrawingBackend>(
    tip: C,
    direction: (f64, f64),
    length: f64,
    color: RGBColor,
) -> Option<PixelGlyph<C, DB>> {
    let (dx, dy) = direction;
    let norm = dx.hypot(dy);
    if norm == 0.0 || !norm.is_finite() {
        return None;
    }
    let (ux, uy) = (dx / norm, dy / norm);
    let w = length * ARROW_HALF_WIDTH;
    let px = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    let vertices = vec![
        (0, 0),
        px(-length * ux - w * uy, -length * uy + w * ux),
        px(-length * ux + w * uy, -length * uy - w * ux),
    ];
    Some(outlined(
        tip,
        vertices,
        color.filled(),
        WHITE.stroke_width(1),
    ))
}
