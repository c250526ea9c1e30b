//! Overrides applied to the parsed TOML table before it is checked: each
//! `--set section.key=value`, and the options that are shorthands for one
//! (`--load N` for `run.mean_load_n`). Each remembers what the user typed,
//! so that a message about its value names it.

use super::ConfigError;

/// The section a config may leave out that `--set` makes when one of its
/// keys is set (`--set errors.pinion_runout_m=10e-6`).
pub const OPTIONAL_SECTION: &str = "errors";

/// One override: a dotted key, a value, and what the user typed.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// What the user typed, for messages: `--set mesh.slices=0`, `--load nan`.
    pub origin: String,
    /// Key path: `["run", "mean_load_n"]` or `["name"]`.
    pub path: Vec<String>,
    /// New value.
    pub value: toml::Value,
}

impl std::str::FromStr for Override {
    type Err = ConfigError;

    /// Parses the argument of `--set`, `section.key=value`. The value is
    /// read as a TOML value (`3000`, `2.5e-5`, `"book"`); a bare word that
    /// is not valid TOML (`book`) is taken as a string.
    fn from_str(arg: &str) -> Result<Self, ConfigError> {
        let origin = format!("--set {arg}");
        let bad = |message: &str| ConfigError::Override {
            origin: origin.clone(),
            message: message.to_string(),
        };
        let (key, raw) = arg
            .split_once('=')
            .ok_or_else(|| bad("expected section.key=value, e.g. run.mean_load_n=3000"))?;
        let key = key.trim();
        let raw = raw.trim();
        let path: Vec<String> = key.split('.').map(|s| s.trim().to_string()).collect();
        if path.iter().any(|p| p.is_empty()) || path.len() > 2 {
            return Err(bad(
                "the key must be `section.key` (e.g. mesh.tip_relief_m) or a top-level key (name, description)",
            ));
        }
        if raw.is_empty() {
            return Err(bad("the value is empty"));
        }
        let value = match format!("v = {raw}").parse::<toml::Table>() {
            Ok(mut t) => t
                .remove("v")
                .unwrap_or_else(|| toml::Value::String(raw.to_string())),
            Err(_) => toml::Value::String(raw.to_string()),
        };
        Ok(Override {
            origin,
            path,
            value,
        })
    }
}

impl Override {
    /// The override an option stands for: `--load 3000` sets
    /// `run.mean_load_n`. `option` is the option's name, `typed` its value
    /// as the user typed it, `key` the dotted key it sets.
    pub fn option(option: &str, typed: &str, key: &str) -> Result<Override, ConfigError> {
        let origin = format!("{option} {typed}");
        let value: f64 = typed.trim().parse().map_err(|_| ConfigError::Override {
            origin: origin.clone(),
            message: "not a number".to_string(),
        })?;
        Ok(Override {
            origin,
            path: key.split('.').map(str::to_string).collect(),
            value: toml::Value::Float(value),
        })
    }

    /// The dotted key, as serde reports paths (`run.mean_load_n`).
    pub fn key(&self) -> String {
        self.path.join(".")
    }

    /// Writes the value into the table, creating nothing new at the top
    /// level: the section must exist (unknown keys inside it are caught when
    /// the table is checked).
    pub fn apply(&self, table: &mut toml::Table) -> Result<(), ConfigError> {
        let bad = |message: String| ConfigError::Override {
            origin: self.origin.clone(),
            message,
        };
        match self.path.as_slice() {
            [key] => {
                if matches!(table.get(key), Some(toml::Value::Table(_))) {
                    return Err(bad(format!(
                        "`{key}` is a section; name a key inside it, e.g. {key}.<key>=value"
                    )));
                }
                table.insert(key.clone(), self.value.clone());
            }
            [section, key] => {
                let sections: Vec<String> = table
                    .iter()
                    .filter(|(_, v)| v.is_table())
                    .map(|(k, _)| k.clone())
                    .collect();
                // An optional section is made when a key of it is set.
                if section == OPTIONAL_SECTION && !table.contains_key(section) {
                    table.insert(section.clone(), toml::Value::Table(toml::Table::new()));
                }
                match table.get_mut(section) {
                    Some(toml::Value::Table(t)) => {
                        t.insert(key.clone(), self.value.clone());
                    }
                    _ => {
                        return Err(bad(format!(
                            "there is no section [{section}]; the sections are {}",
                            sections.join(", ")
                        )))
                    }
                }
            }
            _ => return Err(bad("the key must have one or two parts".to_string())),
        }
        Ok(())
    }
}
