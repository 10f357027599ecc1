//! One look per row across every chart: a fixed colour per planner family
//! (every row of `mcts`, `mcts:iterations=25` and `mcts ×3` is MCTS's
//! blue), a marker and line dash per team size, and for variants of one
//! planner (`mcts:iterations=25`, `greedy:coordination=none`) a shade of
//! the planner's colour and a marker of their own.

use plotters::style::RGBColor;

use crate::config::MAX_ROBOTS;
use crate::planners::planner_of;
use crate::recommender::names;
use crate::report::team_row;

/// The colour of each shipped planner family: the categorical tab10
/// palette, red kept for Dec-MCTS (the team planner) and grey for random.
const FAMILY_COLORS: [(&str, RGBColor); 7] = [
    (names::MCTS, RGBColor(31, 119, 180)),
    (names::GREEDY, RGBColor(255, 127, 14)),
    (names::LEARNED, RGBColor(44, 160, 44)),
    (names::LEARNED_PAPER, RGBColor(148, 103, 189)),
    (names::FRONTIER, RGBColor(140, 86, 75)),
    (names::DEC_MCTS, RGBColor(214, 39, 40)),
    (names::RANDOM, RGBColor(127, 127, 127)),
];

/// Colours of the rows of other names (policy files), by order of
/// appearance: the rest of tab10, then two darker ones.
const FALLBACK_COLORS: [RGBColor; 5] = [
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(57, 59, 121),
    RGBColor(99, 121, 57),
];

/// The marker shapes, in the order team sizes (×1, ×2, ×3, …) or
/// variants take them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Shape {
    Circle,
    TriangleUp,
    Square,
    Diamond,
    TriangleDown,
    Pentagon,
}

const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::TriangleUp,
    Shape::Square,
    Shape::Diamond,
    Shape::TriangleDown,
    Shape::Pentagon,
];

/// How a line is stroked: solid, or dashes of (dash, gap) px.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Dash {
    Solid,
    Dashed(u32, u32),
}

/// Line dashes of team sizes ×1, ×2, ×3, …: solid, dashed, dotted, long dashes.
const DASHES: [Dash; 4] = [
    Dash::Solid,
    Dash::Dashed(8, 5),
    Dash::Dashed(2, 4),
    Dash::Dashed(14, 5),
];

/// Shades of a planner's colour for its variants, in order: the colour
/// itself, then alternately darker (mixed with black, < 0) and lighter
/// (mixed with white, > 0) by that share. Variants keep the planner's own
/// colour as long as shapes (or open markers) tell them apart, and take
/// the next shade only after that.
const SHADES: [f64; 5] = [0.0, -0.4, 0.45, -0.65, 0.65];

/// The look of one row in every chart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct RowStyle {
    pub color: RGBColor,
    pub shape: Shape,
    /// Open markers tell variants from the planner's own row where the
    /// shape is taken by the team size.
    pub filled: bool,
    pub dash: Dash,
}

/// A row's name taken apart: its base row (`greedy:coordination=none`)
/// and the team size that [`team_row`] appended, if any.
pub(super) fn split_team(row: &str) -> (&str, Option<usize>) {
    (1..=MAX_ROBOTS)
        .find_map(|k| {
            row.strip_suffix(&team_row("", k))
                .map(|base| (base, Some(k)))
        })
        .unwrap_or((row, None))
}

/// The styles of a sweep's rows, in table order.
pub(super) struct Styles {
    rows: Vec<(String, RowStyle)>,
}

impl Styles {
    pub fn new(rows: &[String]) -> Self {
        let teams = distinct(rows.iter().map(|r| split_team(r).1.unwrap_or(1)));
        let bases = distinct(rows.iter().map(|r| split_team(r).0));
        let families = distinct(bases.iter().map(|b| planner_of(b)));
        let unknown: Vec<&str> = families
            .iter()
            .copied()
            .filter(|f| family_color(f).is_none())
            .collect();
        let styles: Vec<RowStyle> = rows
            .iter()
            .map(|row| {
                let (base, team) = split_team(row);
                let family = planner_of(base);
                let color = family_color(family).unwrap_or_else(|| {
                    let k = unknown.iter().position(|f| *f == family).unwrap_or(0);
                    FALLBACK_COLORS[k % FALLBACK_COLORS.len()]
                });
                // The family's own row first, then its variants in table order.
                let variant = if base == family {
                    0
                } else {
                    1 + bases
                        .iter()
                        .filter(|b| planner_of(b) == family && **b != family)
                        .position(|b| *b == base)
                        .unwrap_or(0)
                };
                let team_index = teams
                    .iter()
                    .position(|&k| k == team.unwrap_or(1))
                    .unwrap_or(0);
                // With teams the shape is the team size's and variants are
                // open markers, the first in the planner's colour; without,
                // each variant takes the next shape, a round of shapes a shade.
                let by_team = teams.len() > 1;
                let (shape_index, shade_index) = if by_team {
                    (team_index, variant.saturating_sub(1))
                } else {
                    (variant, variant / SHAPES.len())
                };
                RowStyle {
                    color: shade(color, SHADES[shade_index % SHADES.len()]),
                    shape: SHAPES[shape_index % SHAPES.len()],
                    filled: !by_team || variant == 0,
                    dash: DASHES[team_index % DASHES.len()],
                }
            })
            .collect();
        Self {
            rows: rows.iter().cloned().zip(styles).collect(),
        }
    }

    /// The style of `row`; a row not given to [`Styles::new`] (none is
    /// drawn) gets the first fallback colour.
    pub fn of(&self, row: &str) -> RowStyle {
        self.rows
            .iter()
            .find(|(r, _)| r == row)
            .map_or(RowStyle::fallback(), |(_, s)| *s)
    }
}

impl RowStyle {
    /// A filled circle on a solid line in `color`: legend entries that
    /// explain a kind of mark rather than a row.
    pub fn neutral(color: RGBColor) -> Self {
        Self {
            color,
            shape: Shape::Circle,
            filled: true,
            dash: Dash::Solid,
        }
    }

    fn fallback() -> Self {
        Self::neutral(FALLBACK_COLORS[0])
    }
}

/// The colour of a shipped planner family.
fn family_color(family: &str) -> Option<RGBColor> {
    FAMILY_COLORS
        .iter()
        .find(|(f, _)| *f == family)
        .map(|&(_, c)| c)
}

/// `color` mixed with black (`by` < 0) or white (`by` > 0) by |`by`|.
fn shade(RGBColor(r, g, b): RGBColor, by: f64) -> RGBColor {
    let toward = if by < 0.0 { 0.0 } else { 255.0 };
    let mix = |c: u8| (c as f64 + (toward - c as f64) * by.abs()).round() as u8;
    RGBColor(mix(r), mix(g), mix(b))
}

/// The distinct items of `items`, in order of first appearance.
fn distinct<T: PartialEq>(items: impl Iterator<Item = T>) -> Vec<T> {
    let mut out = Vec::new();
    for x in items {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn styles(rows: &[&str]) -> Styles {
        Styles::new(&rows.iter().map(|r| r.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn a_planner_keeps_its_colour_whatever_the_rows_around_it() {
        let alone = styles(&["greedy"]).of("greedy");
        let among = styles(&["mcts", "frontier", "greedy"]).of("greedy");
        assert_eq!(alone.color, among.color);
        assert_ne!(among.color, styles(&["mcts"]).of("mcts").color);
        // Policy files take the fallback colours in order.
        let s = styles(&["mine", "mcts", "yours"]);
        assert_eq!(s.of("mine").color, FALLBACK_COLORS[0]);
        assert_eq!(s.of("yours").color, FALLBACK_COLORS[1]);
    }

    #[test]
    fn team_sizes_take_the_shapes_and_variants_the_shades() {
        let s = styles(&[
            "greedy ×1",
            "greedy ×2",
            "greedy ×3",
            "greedy:coordination=none ×1",
            "greedy:coordination=none ×2",
        ]);
        assert_eq!(split_team("greedy:coordination=none ×2").1, Some(2));
        assert_eq!(split_team("greedy").1, None);
        let (plain, team, variant) = (
            s.of("greedy ×1"),
            s.of("greedy ×2"),
            s.of("greedy:coordination=none ×2"),
        );
        assert_eq!(plain.color, team.color);
        assert_eq!(
            [plain.shape, team.shape, s.of("greedy ×3").shape],
            [Shape::Circle, Shape::TriangleUp, Shape::Square]
        );
        assert_eq!(variant.shape, team.shape);
        assert!(!variant.filled && plain.filled);
        // The first variant keeps the planner's colour, a second takes a shade.
        assert_eq!(variant.color, team.color);
        let s = styles(&["greedy ×1", "greedy ×2", "greedy:a=1 ×1", "greedy:b=1 ×1"]);
        assert_ne!(s.of("greedy:b=1 ×1").color, s.of("greedy ×1").color);
        assert_ne!(plain.dash, team.dash);
        // Without teams, variants take the shapes too.
        let s = styles(&["mcts", "mcts:iterations=25", "mcts:iterations=400"]);
        let shapes: Vec<Shape> = ["mcts", "mcts:iterations=25", "mcts:iterations=400"]
            .iter()
            .map(|r| s.of(r).shape)
            .collect();
        assert_eq!(shapes, [Shape::Circle, Shape::TriangleUp, Shape::Square]);
        assert!(s.of("mcts:iterations=25").filled);
    }
}
