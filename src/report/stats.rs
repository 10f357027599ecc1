//! The statistics of the reports: means with normal intervals, quantiles,
//! Wilson intervals for rates, and times to an event that some episodes
//! never reach (Kaplan–Meier, restricted mean).

/// Normal quantile of a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Mean, sample standard deviation and 95 % half-width of the mean.
pub fn mean_std_ci(xs: &[f64]) -> (f64, f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, 0.0, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let std = var.sqrt();
    (mean, std, Z95 * std / n.sqrt())
}

/// The `q`-quantile (0..1) by linear interpolation.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// The 95 % Wilson score interval of a rate of `k` in `n`, as (low, high)
/// fractions: inside [0, 1] and not empty at 0 or n, unlike the normal
/// approximation. (NaN, NaN) for n = 0.
pub fn wilson_interval(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The time an episode took to an event (the coverage goal, a coverage
/// level), or how long it was watched without it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeToEvent {
    /// s.
    pub time_s: f64,
    /// Whether the event happened at `time_s`; `false`: censored there
    /// (not reached by then, and unknown after).
    pub observed: bool,
}

/// The Kaplan–Meier estimate of the share of episodes that have not had
/// the event: (t, S(t)) after each event time, in increasing t. At a tie,
/// events come before the censorings of the same time.
pub fn kaplan_meier(samples: &[TimeToEvent]) -> Vec<(f64, f64)> {
    let mut sorted = samples.to_vec();
    sorted.sort_by(|a, b| {
        a.time_s
            .total_cmp(&b.time_s)
            .then(b.observed.cmp(&a.observed))
    });
    let mut at_risk = sorted.len();
    let mut survival = 1.0;
    let mut steps = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let t = sorted[i].time_s;
        let same_time = sorted[i..].iter().take_while(|s| s.time_s == t).count();
        let events = sorted[i..i + same_time]
            .iter()
            .filter(|s| s.observed)
            .count();
        if events > 0 {
            survival *= 1.0 - events as f64 / at_risk as f64;
            steps.push((t, survival));
        }
        at_risk -= same_time;
        i += same_time;
    }
    steps
}

/// The restricted mean time to the event over [0, `horizon_s`], s: the
/// area under the Kaplan–Meier curve up to the horizon. When nothing is
/// censored before the horizon it is the plain mean with every episode
/// that never had the event counted at the horizon.
pub fn restricted_mean(samples: &[TimeToEvent], horizon_s: f64) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    let mut area = 0.0;
    let (mut last_t, mut survival) = (0.0, 1.0);
    for (t, s) in kaplan_meier(samples) {
        if t >= horizon_s {
            break;
        }
        area += survival * (t - last_t);
        (last_t, survival) = (t, s);
    }
    area + survival * (horizon_s - last_t).max(0.0)
}

/// The Kaplan–Meier median time to the event, s: the first time the
/// estimate falls to one half; `None` when it stays above.
pub fn km_median(samples: &[TimeToEvent]) -> Option<f64> {
    kaplan_meier(samples)
        .into_iter()
        .find(|&(_, s)| s <= 0.5)
        .map(|(t, _)| t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn mean_std_and_interval_match_hand_values() {
        // Mean 5, squared deviations 32 over n − 1 = 7.
        let (mean, std, ci) = mean_std_ci(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!(close(mean, 5.0));
        assert!(close(std, (32.0f64 / 7.0).sqrt()));
        assert!((ci - 1.481_593_509).abs() < 1e-9);
        assert_eq!(mean_std_ci(&[3.0]), (3.0, 0.0, 0.0));
        assert!(mean_std_ci(&[]).0.is_nan());
    }

    #[test]
    fn quantiles_interpolate_between_sorted_values() {
        let xs = [4.0, 1.0, 3.0, 2.0];
        for (q, want) in [
            (0.0, 1.0),
            (0.25, 1.75),
            (0.5, 2.5),
            (0.95, 3.85),
            (1.0, 4.0),
        ] {
            assert!(
                close(quantile(&xs, q), want),
                "q = {q}: {}",
                quantile(&xs, q)
            );
        }
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn wilson_intervals_match_published_values_and_stay_inside_0_1() {
        // Newcombe (1998), Table I: 0/10 → 0–0.2775, 1/29 → 0.0061–0.1718,
        // 81/263 → 0.2553–0.3662.
        for (k, n, lo, hi) in [
            (0, 10, 0.0, 0.2775),
            (1, 29, 0.0061, 0.1718),
            (81, 263, 0.2553, 0.3662),
        ] {
            let (l, h) = wilson_interval(k, n);
            assert!(
                (l - lo).abs() < 5e-5 && (h - hi).abs() < 5e-5,
                "{k}/{n}: {l} {h}"
            );
        }
        let (l, h) = wilson_interval(10, 10);
        assert!(l > 0.6 && (h - 1.0).abs() < 1e-12, "{l} {h}");
        assert!(wilson_interval(0, 0).0.is_nan());
    }

    fn seen(time_s: f64) -> TimeToEvent {
        TimeToEvent {
            time_s,
            observed: true,
        }
    }

    fn lost(time_s: f64) -> TimeToEvent {
        TimeToEvent {
            time_s,
            observed: false,
        }
    }

    #[test]
    fn kaplan_meier_drops_at_events_and_shrinks_the_risk_set_at_censorings() {
        // 5 at risk: event at 1 (4/5), censored at 2, event at 3 (4/5 · 2/3),
        // a tie at 4 of an event and a censoring: the event first (· 1/2).
        let s = [seen(1.0), lost(2.0), seen(3.0), seen(4.0), lost(4.0)];
        let km = kaplan_meier(&s);
        let want = [
            (1.0, 0.8),
            (3.0, 0.8 * 2.0 / 3.0),
            (4.0, 0.8 * 2.0 / 3.0 * 0.5),
        ];
        assert_eq!(km.len(), want.len());
        for ((t, v), (wt, wv)) in km.iter().zip(want) {
            assert!(close(*t, wt) && close(*v, wv), "{km:?}");
        }
        assert_eq!(km_median(&s), Some(4.0));
        assert_eq!(km_median(&[seen(1.0), lost(5.0), lost(5.0)]), None);
    }

    #[test]
    fn the_restricted_mean_counts_episodes_without_the_event_at_the_horizon() {
        // Without censoring before the horizon: the mean of min(T, τ).
        let s = [seen(10.0), seen(30.0), lost(128.0), lost(128.0)];
        assert!(close(
            restricted_mean(&s, 128.0),
            (10.0 + 30.0 + 128.0 + 128.0) / 4.0
        ));
        // Every episode succeeding: the plain mean.
        assert!(close(restricted_mean(&[seen(2.0), seen(4.0)], 128.0), 3.0));
        // An early censoring: censored at 1, events at 2 and 4 (two at
        // risk at 2): S = 1 on [0, 2), 1/2 on [2, 4), 0 after; area 2 + 1.
        assert!(close(
            restricted_mean(&[lost(1.0), seen(2.0), seen(4.0)], 10.0),
            3.0
        ));
        assert!(restricted_mean(&[], 10.0).is_nan());
    }
}
