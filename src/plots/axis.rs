//! Axes that read well: log axes snapped to whole decades and ticked at
//! each, times on them in s/ms/µs, large counts as `2.5M`, and linear
//! ranges padded to hold every mark.

use std::ops::Range;

use plotters::coord::combinators::WithKeyPoints;
use plotters::prelude::*;

/// Lowest runtime drawn, s: a call too short to time sits here on the log axis.
pub(super) const RUNTIME_FLOOR_S: f64 = 1e-7;

/// A log axis over whole decades: every decade ticked (bold mesh) and
/// 2…9 × each decade as light mesh lines.
pub(super) type DecadeAxis = WithKeyPoints<LogCoord<f64>>;

/// The decades that hold `lo..hi` (both > 0), as exponents: from the
/// decade at or below `lo` to the one at or above `hi`, at least one.
fn decade_exponents(lo: f64, hi: f64) -> Range<i32> {
    let lo = lo.log10().floor() as i32;
    let hi = (hi.log10().ceil() as i32).max(lo + 1);
    lo..hi + 1
}

/// A log axis from the decade at or below `lo` to the one at or above
/// `hi` (values ≤ 0 or not finite are ignored; an empty or unusable span
/// gives 1e-6..1).
pub(super) fn decade_axis(values: impl IntoIterator<Item = f64>) -> DecadeAxis {
    const EMPTY: (f64, f64) = (1e-6, 1.0);
    let (lo, hi) = values
        .into_iter()
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { EMPTY };
    let exponents = decade_exponents(lo, hi);
    let decade = |k: i32| 10f64.powi(k);
    let (from, to) = (decade(exponents.start), decade(exponents.end - 1));
    let minor: Vec<f64> = exponents
        .clone()
        .flat_map(|k| (2..10).map(move |m| m as f64 * decade(k)))
        .filter(|v| *v < to)
        .collect();
    (from..to)
        .log_scale()
        .with_key_points(exponents.map(decade).collect())
        .with_light_points(minor)
}

/// A time in seconds as a decade tick: `1 µs`, `10 ms`, `1 s`, `100 s`.
pub(super) fn time_tick(s: &f64) -> String {
    const UNITS: [(f64, &str); 4] = [(1.0, "s"), (1e-3, "ms"), (1e-6, "µs"), (1e-9, "ns")];
    let (scale, unit) = UNITS
        .iter()
        .copied()
        .find(|(scale, _)| *s >= scale * (1.0 - 1e-9))
        .unwrap_or(UNITS[UNITS.len() - 1]);
    format!("{} {unit}", trim(s / scale))
}

/// A count in a few characters: `950`, `12k`, `2.5M`.
pub fn short_count(x: f64) -> String {
    const SUFFIXES: [(f64, &str); 3] = [(1e9, "G"), (1e6, "M"), (1e3, "k")];
    SUFFIXES
        .iter()
        .find(|(scale, _)| x.abs() >= *scale)
        .map_or_else(
            || trim(x),
            |(scale, suffix)| format!("{}{suffix}", trim(x / scale)),
        )
}

/// `x` with at most one decimal and none if it is whole: `2.5`, `3`, `12`.
fn trim(x: f64) -> String {
    let rounded = (x * 10.0).round() / 10.0;
    if rounded == rounded.trunc() {
        format!("{rounded:.0}")
    } else {
        format!("{rounded:.1}")
    }
}

/// A linear range holding every one of `values` with `share` of the span
/// as padding on both sides (at least `min_pad`), clamped below at
/// `floor`; `fallback` if there are no finite values.
pub(super) fn padded(
    values: impl IntoIterator<Item = f64>,
    share: f64,
    min_pad: f64,
    floor: f64,
    fallback: Range<f64>,
) -> Range<f64> {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return fallback;
    }
    let pad = ((hi - lo) * share).max(min_pad);
    (lo - pad).max(floor)..hi + pad
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::coord::ranged1d::BoldPoints;

    #[test]
    fn a_log_axis_ticks_every_decade_it_spans() {
        // Greedy at 2.5e-5 s, MCTS at 2.5 s: six decades, all ticked.
        let axis = decade_axis([2.5e-5, 1.3e-3, 2.5]);
        let ticks = axis.key_points(BoldPoints(2));
        let exponents: Vec<i32> = ticks.iter().map(|t| t.log10().round() as i32).collect();
        assert_eq!(exponents, (-5..=1).collect::<Vec<_>>());
        assert!((axis.range().start / 1e-5 - 1.0).abs() < 1e-9);
        let labels: Vec<String> = ticks.iter().map(time_tick).collect();
        assert_eq!(
            labels,
            ["10 µs", "100 µs", "1 ms", "10 ms", "100 ms", "1 s", "10 s"]
        );
    }

    #[test]
    fn counts_and_ranges_read_well() {
        assert_eq!(short_count(2_500_000.0), "2.5M");
        assert_eq!(short_count(500_000.0), "500k");
        assert_eq!(short_count(950.0), "950");
        assert_eq!(short_count(0.0), "0");
        let r = padded([1.0, 3.0], 0.5, 0.1, 0.0, 0.0..1.0);
        assert_eq!(r, 0.0..4.0);
        assert_eq!(padded([f64::NAN], 0.1, 0.1, 0.0, 0.0..1.0), 0.0..1.0);
    }
}
