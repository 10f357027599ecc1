//! Settings of a configuration file replaced on the command line: the
//! `iterations=25:rollouts=5` of `--planners mcts:iterations=25:rollouts=5`,
//! so that one sweep runs a planner at several settings without a file for
//! each.

use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::{read_text, ConfigError, Validate};

/// Key–value pairs laid over a TOML file, in order. A key is a field of the
/// file (dotted for a nested table: `network.lstm_hidden`); its value is a
/// TOML value (`25`, `0.5`, `true`, `"text"`), or the bare text as a string.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides(Vec<(String, toml::Value)>);

impl Overrides {
    /// No override: the file as it is.
    pub fn none() -> Self {
        Self::default()
    }

    /// Parses `key=value` pairs separated by `:`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut pairs = Vec::new();
        for pair in text.split(':') {
            let Some((key, raw)) = pair.split_once('=') else {
                return Err(format!("`{pair}` is not KEY=VALUE, e.g. iterations=25"));
            };
            let well_formed =
                |k: &str| !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !key.split('.').all(well_formed) {
                return Err(format!(
                    "`{key}` is not a setting's name: letters, digits and `_`, dotted for a nested table"
                ));
            }
            if raw.is_empty() {
                return Err(format!("no value after `{key}=`"));
            }
            pairs.push((key.to_string(), value_of(raw)));
        }
        Ok(Self(pairs))
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Reads the TOML file at `path` with these settings laid over it, and
    /// validates the result. Errors name the file and the overrides.
    pub fn load<T: DeserializeOwned + Validate>(&self, path: &Path) -> Result<T, ConfigError> {
        let value: T = self.read(path)?;
        value.validate().map_err(|e| {
            let mut error = e.in_file(path);
            if let ConfigError::Invalid { reason, .. } = &mut error {
                if !self.is_empty() {
                    reason.push_str(&format!(" (with `{self}` from the command line)"));
                }
            }
            error
        })?;
        Ok(value)
    }

    /// `base` with these settings laid over it (not validated): for
    /// settings that have no file, such as a row's channel.
    pub fn lay_over<T: Serialize + DeserializeOwned>(&self, base: &T) -> Result<T, String> {
        let mut table = toml::Table::try_from(base).map_err(|e| e.to_string())?;
        for (key, value) in &self.0 {
            set(&mut table, key, value.clone())?;
        }
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| format!("`{self}`: {}", e.to_string().trim_end()))
    }

    /// [`load`](Self::load) before validation.
    fn read<T: DeserializeOwned>(&self, path: &Path) -> Result<T, ConfigError> {
        let text = read_text(path)?;
        let parse_error = |message: String| ConfigError::Parse {
            path: path.to_path_buf(),
            message,
        };
        let mut table: toml::Table =
            toml::from_str(&text).map_err(|e| parse_error(e.to_string().trim_end().to_string()))?;
        for (key, value) in &self.0 {
            set(&mut table, key, value.clone()).map_err(parse_error)?;
        }
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| {
                parse_error(format!(
                    "with `{self}` from the command line: {}",
                    e.to_string().trim_end()
                ))
            })
    }
}

impl fmt::Display for Overrides {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, (key, value)) in self.0.iter().enumerate() {
            if k > 0 {
                f.write_str(":")?;
            }
            match value {
                toml::Value::String(s) => write!(f, "{key}={s}")?,
                other => write!(f, "{key}={other}")?,
            }
        }
        Ok(())
    }
}

/// `raw` as a TOML value, or as a string when it is not one (so that a
/// path needs no quotes on the command line).
fn value_of(raw: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

/// Sets the dotted `key` of `table` to `value`, making nested tables on the way.
fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().expect("split yields one part at least");
    let mut at = table;
    for part in parts {
        let entry = at
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        at = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{key}`: `{part}` is a value, not a table of settings"))?;
    }
    at.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{check, Invalid};

    /// A planner's settings, as a configuration file holds them.
    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct MctsConfig {
        iterations: usize,
        rollouts: usize,
        exploration: f64,
        discount: f64,
    }

    impl Default for MctsConfig {
        fn default() -> Self {
            Self {
                iterations: 100,
                rollouts: 10,
                exploration: 1.0,
                discount: 0.99,
            }
        }
    }

    impl Validate for MctsConfig {
        fn validate(&self) -> Result<(), Invalid> {
            check::at_least("iterations", self.iterations, 1)
        }
    }

    fn file(text: &str) -> tempfile::NamedTempFile {
        let f = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(f.path(), text).unwrap();
        f
    }

    #[test]
    fn overrides_replace_and_add_keys_of_the_file() {
        let f = file("iterations = 100\nrollouts = 10\n");
        let o = Overrides::parse("iterations=25:exploration=2:discount=0.5").unwrap();
        let cfg: MctsConfig = o.load(f.path()).unwrap();
        assert_eq!(cfg.iterations, 25);
        assert_eq!(cfg.rollouts, 10);
        assert_eq!(
            cfg.exploration, 2.0,
            "an integer is taken for a real setting"
        );
        assert_eq!(cfg.discount, 0.5);
        assert_eq!(o.to_string(), "iterations=25:exploration=2:discount=0.5");
        let plain: MctsConfig = Overrides::none().load(f.path()).unwrap();
        assert_eq!(plain, MctsConfig::default());
    }

    #[test]
    fn bad_overrides_are_refused_naming_the_key() {
        for bad in ["iterations", "=3", "iterations=", "a b=1", "x..y=1"] {
            assert!(Overrides::parse(bad).is_err(), "{bad}");
        }
        let f = file("iterations = 100\n");
        let unknown = Overrides::parse("iteratoins=5").unwrap();
        let e = unknown
            .load::<MctsConfig>(f.path())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("iteratoins") && e.contains(&f.path().display().to_string()),
            "{e}"
        );
        let invalid = Overrides::parse("iterations=0").unwrap();
        let e = invalid
            .load::<MctsConfig>(f.path())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`iterations`") && e.contains("command line"),
            "{e}"
        );
        let wrong_type = Overrides::parse("iterations=many").unwrap();
        let e = wrong_type
            .load::<MctsConfig>(f.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("iterations"), "{e}");
        let through_value = Overrides::parse("iterations.x=1").unwrap();
        let e = through_value
            .load::<MctsConfig>(f.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a table"), "{e}");
    }
}
