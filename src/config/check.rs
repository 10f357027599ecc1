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

pub fn ordered(key: &str, lo: f64, hi: f64) -> Result<(), Invalid> {
    if lo <= hi {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("minimum {lo} is larger than maximum {hi}"),
        ))
    }
}
