//! Checks on individual values, used by every `validate`.

use super::Invalid;

pub fn positive(key: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("must be a positive number, got {v}"),
        ))
    }
}

pub fn non_negative(key: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be ≥ 0, got {v}")))
    }
}

/// [`positive`] for each (key, value), in order.
pub fn all_positive(values: &[(&str, f64)]) -> Result<(), Invalid> {
    values.iter().try_for_each(|&(key, v)| positive(key, v))
}

/// What [`each`] checks a value for.
#[derive(Debug, Clone, Copy)]
pub enum Rule {
    Positive,
    NonNegative,
}

/// Each (key, value) by its rule, in order.
pub fn each(values: &[(&str, f64, Rule)]) -> Result<(), Invalid> {
    values.iter().try_for_each(|&(key, v, rule)| match rule {
        Rule::Positive => positive(key, v),
        Rule::NonNegative => non_negative(key, v),
    })
}

/// In (0, `max`].
pub fn positive_at_most(key: &str, v: f64, max: f64) -> Result<(), Invalid> {
    if v > 0.0 && v <= max {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be in (0, {max}], got {v}")))
    }
}

pub fn probability_open(key: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be in (0, 1), got {v}")))
    }
}

pub fn at_least(key: &str, v: usize, min: usize) -> Result<(), Invalid> {
    if v >= min {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be ≥ {min}, got {v}")))
    }
}

/// `lo` ≤ `hi`, for a pair of keys named alike (`…_min…`, `…_max…`):
/// `key` is the maximum's, and the message names the minimum's too.
pub fn ordered(key: &str, lo: f64, hi: f64) -> Result<(), Invalid> {
    if lo <= hi {
        return Ok(());
    }
    let min_key = match key.rfind("max") {
        Some(i) => format!("{}min{}", &key[..i], &key[i + 3..]),
        None => key.to_string(),
    };
    Err(Invalid::new(
        key,
        format!("the minimum ({min_key} = {lo}) is larger than the maximum ({hi})"),
    ))
}

/// An integer in [`min`, `max`]: every count, iteration limit and size has
/// an upper bound, so that memory and time stay finite.
pub fn count(key: &str, v: usize, min: usize, max: usize) -> Result<(), Invalid> {
    if (min..=max).contains(&v) {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("must be in [{min}, {max}], got {v}"),
        ))
    }
}

/// A positive number no larger than `max`, whose meaning `what` names in
/// the message (e.g. "the world's side").
pub fn positive_within(key: &str, v: f64, max: f64, what: &str) -> Result<(), Invalid> {
    positive(key, v)?;
    if v <= max {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("must be at most {max} ({what}), got {v}"),
        ))
    }
}
