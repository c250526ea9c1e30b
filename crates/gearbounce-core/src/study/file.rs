//! The study file: which base design, which operating points, which
//! factors (grid or random) and what to rank by. Every key is checked as a
//! config's are: unknown keys, wrong types and values out of range are
//! errors that name the key, the value and what is allowed.

use std::path::{Path, PathBuf};

use crate::sweep::{Direction, SweepPlan};

/// Most designs one study may hold (grid designs × samples).
pub const MAX_DESIGNS: usize = 1_000_000;
/// Most samples of the random factors per grid design.
pub const MAX_SAMPLES: u64 = 1_000_000;

/// Why a study file cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// The file could not be read (missing, not a regular file, too
    /// large, not text).
    #[error("cannot read the study file {0}")]
    Read(crate::input::InputError),
    /// Not valid TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Syntax {
        /// The file.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A key with a value that is not allowed.
    #[error("{origin}: key `{key}` = {value}: {allowed}")]
    Value {
        /// The file.
        origin: String,
        /// The key, as a path (`factors."mesh.tip_relief_m".step`).
        key: String,
        /// What it holds.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The base config cannot be read or is not a valid design.
    #[error("{origin}: base config: {cause}")]
    Base {
        /// The study file.
        origin: String,
        /// Why.
        cause: crate::config::ConfigError,
    },
}

/// A value of a study file for messages: TOML as written.
fn shown(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("{s:?}"),
        toml::Value::Float(f) => crate::config::show(*f),
        other => other.to_string(),
    }
}

/// How a random factor is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform between `min` and `max`.
    Uniform {
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
    /// Normal, optionally cut to `[min, max]` (draws outside are drawn again).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (positive).
        std: f64,
        /// Lower bound, if any.
        min: Option<f64>,
        /// Upper bound, if any.
        max: Option<f64>,
    },
    /// Triangular from `min` to `max` with its peak at `mode`.
    Triangular {
        /// Lower end.
        min: f64,
        /// Peak.
        mode: f64,
        /// Upper end.
        max: f64,
    },
}

/// How a factor's values are chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum FactorKind {
    /// Every one of these values (a grid axis), in this order.
    Grid(Vec<toml::Value>),
    /// Drawn per design from this distribution.
    Random(Distribution),
}

/// One factor: a config key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    /// The config key (`mesh.tip_relief_m`).
    pub key: String,
    /// Grid values or a distribution.
    pub kind: FactorKind,
}

/// What to rank the designs by.
#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    /// The metric's name (a column of `designs.csv`).
    pub metric: String,
    /// True to rank the smallest first (`minimize`), false for `maximize`.
    pub minimize: bool,
}

/// A study file, checked.
#[derive(Debug, Clone)]
pub struct StudyFile {
    /// Name of the study (the file's stem unless `name` says otherwise).
    pub name: String,
    /// What the study asks.
    pub description: String,
    /// The base config's path as written in the file.
    pub base: String,
    /// The operating points every design is swept over.
    pub plan: SweepPlan,
    /// `run.phase` for every design, when the study sets it.
    pub phase: Option<String>,
    /// The factors, in the file's order.
    pub factors: Vec<Factor>,
    /// Draws of the random factors per grid design (1 without random factors).
    pub samples: u64,
    /// Seed of the random draws.
    pub seed: u64,
    /// What to rank by.
    pub objective: Objective,
}

/// Reads a study file's text from its table, checking every key.
struct Reader<'a> {
    origin: &'a str,
}

impl Reader<'_> {
    fn bad(&self, key: &str, value: &toml::Value, allowed: impl Into<String>) -> StudyError {
        StudyError::Value {
            origin: self.origin.to_string(),
            key: key.to_string(),
            value: shown(value),
            allowed: allowed.into(),
        }
    }

    fn missing(&self, key: &str, allowed: &str) -> StudyError {
        StudyError::Value {
            origin: self.origin.to_string(),
            key: key.to_string(),
            value: "(missing)".to_string(),
            allowed: allowed.to_string(),
        }
    }

    /// Refuses keys of `table` not in `known`.
    fn only(&self, table: &toml::Table, at: &str, known: &[&str]) -> Result<(), StudyError> {
        for (k, v) in table {
            if !known.contains(&k.as_str()) {
                let key = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                return Err(self.bad(
                    &key,
                    v,
                    format!("unknown key; allowed here: {}", known.join(", ")),
                ));
            }
        }
        Ok(())
    }

    fn table<'t>(
        &self,
        table: &'t toml::Table,
        key: &str,
        at: &str,
    ) -> Result<Option<&'t toml::Table>, StudyError> {
        match table.get(key) {
            None => Ok(None),
            Some(toml::Value::Table(t)) => Ok(Some(t)),
            Some(v) => Err(self.bad(&join(at, key), v, "must be a table")),
        }
    }

    fn string(
        &self,
        table: &toml::Table,
        key: &str,
        at: &str,
    ) -> Result<Option<String>, StudyError> {
        match table.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.bad(&join(at, key), v, "must be a string")),
        }
    }

    /// A finite number (integers accepted).
    fn number(&self, v: &toml::Value, key: &str) -> Result<f64, StudyError> {
        let x = match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            _ => return Err(self.bad(key, v, "must be a number")),
        };
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.bad(key, v, "must be a finite number"))
        }
    }

    fn field(&self, t: &toml::Table, name: &str, at: &str) -> Result<Option<f64>, StudyError> {
        t.get(name)
            .map(|v| self.number(v, &join(at, name)))
            .transpose()
    }

    fn required(
        &self,
        t: &toml::Table,
        name: &str,
        at: &str,
        what: &str,
    ) -> Result<f64, StudyError> {
        self.field(t, name, at)?
            .ok_or_else(|| self.missing(&join(at, name), what))
    }

    /// `{ from, to, step }` as a list of values, `step` positive, at most
    /// `max` values; whole numbers stay whole when all three are.
    fn range(&self, t: &toml::Table, at: &str, max: usize) -> Result<Vec<toml::Value>, StudyError> {
        self.only(t, at, &["from", "to", "step"])?;
        let whole = ["from", "to", "step"]
            .iter()
            .all(|k| matches!(t.get(*k), Some(toml::Value::Integer(_))));
        let from = self.required(t, "from", at, "a range needs from, to and step")?;
        let to = self.required(t, "to", at, "a range needs from, to and step")?;
        let step = self.required(t, "step", at, "a range needs from, to and step")?;
        if step <= 0.0 {
            return Err(self.bad(&join(at, "step"), &t["step"], "must be positive"));
        }
        if to < from {
            return Err(self.bad(
                &join(at, "to"),
                &t["to"],
                format!("must not be below from = {}", shown(&t["from"])),
            ));
        }
        let count = ((to - from) / step + 1e-9).floor() + 1.0;
        if count > max as f64 {
            return Err(self.bad(
                &join(at, "step"),
                &t["step"],
                format!("gives {count:.0} values, more than the {max} allowed"),
            ));
        }
        Ok((0..count as usize)
            .map(|i| {
                if whole {
                    toml::Value::Integer((from + i as f64 * step).round() as i64)
                } else {
                    // Twelve significant digits: 1e-5 + 2 × 1e-5 is 3e-5,
                    // not 3.0000000000000004e-5.
                    let v = from + i as f64 * step;
                    toml::Value::Float(format!("{v:.11e}").parse().unwrap_or(v))
                }
            })
            .collect())
    }

    fn distribution(&self, t: &toml::Table, at: &str) -> Result<Distribution, StudyError> {
        let name = self.string(t, "distribution", at)?.unwrap_or_default();
        let d = match name.as_str() {
            "uniform" => {
                self.only(t, at, &["distribution", "min", "max"])?;
                Distribution::Uniform {
                    min: self.required(t, "min", at, "a uniform factor needs min and max")?,
                    max: self.required(t, "max", at, "a uniform factor needs min and max")?,
                }
            }
            "normal" => {
                self.only(t, at, &["distribution", "mean", "std", "min", "max"])?;
                let std = self.required(t, "std", at, "a normal factor needs mean and std")?;
                if std <= 0.0 {
                    return Err(self.bad(&join(at, "std"), &t["std"], "must be positive"));
                }
                Distribution::Normal {
                    mean: self.required(t, "mean", at, "a normal factor needs mean and std")?,
                    std,
                    min: self.field(t, "min", at)?,
                    max: self.field(t, "max", at)?,
                }
            }
            "triangular" => {
                self.only(t, at, &["distribution", "min", "mode", "max"])?;
                let need = "a triangular factor needs min, mode and max";
                let (min, mode, max) = (
                    self.required(t, "min", at, need)?,
                    self.required(t, "mode", at, need)?,
                    self.required(t, "max", at, need)?,
                );
                if !(min <= mode && mode <= max) {
                    return Err(self.bad(
                        &join(at, "mode"),
                        &t["mode"],
                        format!("must lie between min = {min} and max = {max}"),
                    ));
                }
                Distribution::Triangular { min, mode, max }
            }
            _ => {
                return Err(self.bad(
                    &join(at, "distribution"),
                    t.get("distribution")
                        .unwrap_or(&toml::Value::String(name.clone())),
                    "must be \"uniform\", \"normal\" or \"triangular\"",
                ))
            }
        };
        // The bounds must leave room to draw.
        let (lo, hi) = match d {
            Distribution::Uniform { min, max } => (Some(min), Some(max)),
            Distribution::Normal { min, max, .. } => (min, max),
            Distribution::Triangular { min, max, .. } => (Some(min), Some(max)),
        };
        if let (Some(lo), Some(hi)) = (lo, hi) {
            let ok = match d {
                Distribution::Uniform { .. } => lo < hi,
                _ => lo <= hi,
            };
            if !ok {
                return Err(self.bad(
                    &join(at, "max"),
                    &t["max"],
                    format!("must be above min = {lo}"),
                ));
            }
        }
        if let Distribution::Normal {
            mean,
            std,
            min,
            max,
        } = d
        {
            // Draws outside the bounds are drawn again: the bounds must keep
            // a fair share of the distribution (more than one draw in 10⁴).
            let beyond = |x: f64| (x - mean) / std;
            if min.is_some_and(|m| beyond(m) > 3.7) || max.is_some_and(|m| beyond(m) < -3.7) {
                return Err(self.bad(
                    at,
                    &toml::Value::Table(t.clone()),
                    "the bounds leave less than one draw in 10,000 of the distribution",
                ));
            }
        }
        Ok(d)
    }
}

fn join(at: &str, key: &str) -> String {
    if at.is_empty() {
        key.to_string()
    } else {
        format!("{at}.{key}")
    }
}

/// Factor keys written as TOML keys: `factors."mesh.tip_relief_m"`.
fn factor_at(key: &str) -> String {
    format!("factors.{key:?}")
}

/// Every metric a study can rank by for these loads (N).
pub fn metric_names(loads_n: &[f64]) -> Vec<String> {
    let mut names: Vec<String> = [
        "worst_dynamic_factor",
        "bounce_fraction",
        "max_bearing_force_pp_n",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for &l in loads_n {
        let l = crate::config::trim_number(l);
        names.push(format!("first_bounce_hz_{l}N"));
        names.push(format!("last_bounce_hz_{l}N"));
        names.push(format!("static_te_pp_um_{l}N"));
    }
    names
}

impl StudyFile {
    /// Parses study text (from `origin`, for messages). `stem` names the
    /// study when the file does not.
    pub fn parse(text: &str, origin: &str, stem: &str) -> Result<StudyFile, StudyError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| StudyError::Syntax {
                origin: origin.to_string(),
                message: e.to_string().trim().to_string(),
            })?;
        let r = Reader { origin };
        r.only(
            &table,
            "",
            &[
                "name",
                "description",
                "base",
                "operating",
                "factors",
                "sampling",
                "objective",
            ],
        )?;
        let name = r
            .string(&table, "name", "")?
            .unwrap_or_else(|| stem.to_string());
        if name.is_empty()
            || name.len() > 100
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
            || name.starts_with('.')
        {
            return Err(r.bad(
                "name",
                &toml::Value::String(name),
                "1 to 100 letters, digits, '-', '_' or '.', not starting with '.' (it names files)",
            ));
        }
        let description = r.string(&table, "description", "")?.unwrap_or_default();
        let base = r.string(&table, "base", "")?.ok_or_else(|| {
            r.missing(
                "base",
                "the path of the base config, relative to the study file",
            )
        })?;

        // Operating points.
        let op = r
            .table(&table, "operating", "")?
            .ok_or_else(|| r.missing("operating", "a table with loads_n and frequencies_hz"))?;
        r.only(
            op,
            "operating",
            &["loads_n", "frequencies_hz", "phase", "direction", "start"],
        )?;
        let loads_n = match op.get("loads_n") {
            Some(toml::Value::Array(a)) if !a.is_empty() => a
                .iter()
                .map(|v| r.number(v, "operating.loads_n"))
                .collect::<Result<Vec<f64>, _>>()?,
            Some(v) => {
                return Err(r.bad("operating.loads_n", v, "a list of loads (N), at least one"))
            }
            None => return Err(r.missing("operating.loads_n", "a list of loads (N), at least one")),
        };
        let frequencies_hz = match op.get("frequencies_hz") {
            Some(toml::Value::Array(a)) if !a.is_empty() => a
                .iter()
                .map(|v| r.number(v, "operating.frequencies_hz"))
                .collect::<Result<Vec<f64>, _>>()?,
            Some(toml::Value::Table(t)) => {
                // Checked as a range, then made as `sweep --from --to --step`
                // makes it, so that a study and a sweep share frequencies.
                r.range(t, "operating.frequencies_hz", crate::sweep::MAX_FREQUENCIES)?;
                let get = |k: &str| {
                    t.get(k)
                        .map_or(Ok(0.0), |v| r.number(v, "operating.frequencies_hz"))
                };
                SweepPlan::frequency_range(get("from")?, get("to")?, get("step")?).map_err(|e| {
                    r.bad(
                        "operating.frequencies_hz",
                        &toml::Value::Table(t.clone()),
                        e.to_string(),
                    )
                })?
            }
            Some(v) => {
                return Err(r.bad(
                    "operating.frequencies_hz",
                    v,
                    "a list of frequencies (Hz) or { from, to, step }",
                ))
            }
            None => {
                return Err(r.missing(
                    "operating.frequencies_hz",
                    "a list of frequencies (Hz) or { from, to, step }",
                ))
            }
        };
        let phase = r.string(op, "phase", "operating")?;
        if let Some(p) = &phase {
            if p != "book" && p != "exact" {
                return Err(r.bad(
                    "operating.phase",
                    &toml::Value::String(p.clone()),
                    "must be \"book\" or \"exact\"",
                ));
            }
        }
        let directions = match r.string(op, "direction", "operating")?.as_deref() {
            None | Some("up") => vec![Direction::Up],
            Some("down") => vec![Direction::Down],
            Some("both") => vec![Direction::Up, Direction::Down],
            Some(other) => {
                return Err(r.bad(
                    "operating.direction",
                    &toml::Value::String(other.to_string()),
                    "must be \"up\", \"down\" or \"both\"",
                ))
            }
        };
        let start = match r.string(op, "start", "operating")?.as_deref() {
            None | Some("static") => crate::sweep::Start::Static,
            Some("previous") => crate::sweep::Start::Previous,
            Some(other) => {
                return Err(r.bad(
                    "operating.start",
                    &toml::Value::String(other.to_string()),
                    "must be \"static\" or \"previous\"",
                ))
            }
        };
        let plan =
            SweepPlan::new(frequencies_hz, loads_n.clone(), directions, start).map_err(|e| {
                StudyError::Value {
                    origin: origin.to_string(),
                    key: "operating".to_string(),
                    value: "(the operating points)".to_string(),
                    allowed: e.to_string(),
                }
            })?;

        // Factors, in the file's order.
        let mut factors = Vec::new();
        if let Some(f) = r.table(&table, "factors", "")? {
            for (key, v) in f {
                let at = factor_at(key);
                if key.split('.').count() < 2 || key.split('.').any(str::is_empty) {
                    return Err(r.bad(
                        &at,
                        v,
                        "a factor is named by its config key, `section.key`",
                    ));
                }
                let kind = match v {
                    toml::Value::Array(a) if !a.is_empty() => {
                        if a.len() > MAX_DESIGNS {
                            return Err(r.bad(&at, v, format!("at most {MAX_DESIGNS} values")));
                        }
                        FactorKind::Grid(a.clone())
                    }
                    toml::Value::Table(t) if t.contains_key("distribution") => {
                        FactorKind::Random(r.distribution(t, &at)?)
                    }
                    toml::Value::Table(t) => FactorKind::Grid(r.range(t, &at, MAX_DESIGNS)?),
                    _ => {
                        return Err(r.bad(
                            &at,
                            v,
                            "a list of values, { from, to, step }, or { distribution = … }",
                        ))
                    }
                };
                factors.push(Factor {
                    key: key.clone(),
                    kind,
                });
            }
        }
        if phase.is_some() && factors.iter().any(|f| f.key == "run.phase") {
            return Err(r.bad(
                &factor_at("run.phase"),
                &toml::Value::String("…".into()),
                "operating.phase already sets it",
            ));
        }
        let random = factors
            .iter()
            .any(|f| matches!(f.kind, FactorKind::Random(_)));

        // Sampling.
        let (samples, seed) = match r.table(&table, "sampling", "")? {
            None if random => {
                return Err(r.missing(
                    "sampling.samples",
                    "random factors need [sampling] samples and seed",
                ))
            }
            None => (1, 0),
            Some(s) => {
                r.only(s, "sampling", &["samples", "seed"])?;
                let int = |key: &str, min: i64, max: u64| -> Result<Option<u64>, StudyError> {
                    match s.get(key) {
                        None => Ok(None),
                        Some(toml::Value::Integer(i)) if *i >= min && (*i as u64) <= max => {
                            Ok(Some(*i as u64))
                        }
                        Some(v) => Err(r.bad(
                            &format!("sampling.{key}"),
                            v,
                            format!("a whole number from {min} to {max}"),
                        )),
                    }
                };
                let samples = int("samples", 1, MAX_SAMPLES)?.unwrap_or(1);
                let seed = int("seed", 0, i64::MAX as u64)?;
                if random && seed.is_none() {
                    return Err(r.missing(
                        "sampling.seed",
                        "random factors need a seed, so that a study can be repeated",
                    ));
                }
                if !random && samples > 1 {
                    return Err(r.bad(
                        "sampling.samples",
                        &s["samples"],
                        "more than 1 only with random factors (a grid design is the same every time)",
                    ));
                }
                (samples, seed.unwrap_or(0))
            }
        };
        let grid: f64 = factors
            .iter()
            .map(|f| match &f.kind {
                FactorKind::Grid(v) => v.len() as f64,
                FactorKind::Random(_) => 1.0,
            })
            .product();
        if grid * samples as f64 > MAX_DESIGNS as f64 {
            return Err(r.bad(
                "sampling.samples",
                &toml::Value::Integer(samples as i64),
                format!(
                    "{:.0} grid designs × {samples} samples is more than the {MAX_DESIGNS} designs allowed",
                    grid
                ),
            ));
        }

        // Objective.
        let metrics = metric_names(plan.loads_n());
        let objective = match r.table(&table, "objective", "")? {
            None => Objective {
                metric: "worst_dynamic_factor".to_string(),
                minimize: true,
            },
            Some(o) => {
                r.only(o, "objective", &["minimize", "maximize"])?;
                let (key, minimize) = match (o.get("minimize"), o.get("maximize")) {
                    (Some(_), None) => ("minimize", true),
                    (None, Some(_)) => ("maximize", false),
                    _ => {
                        return Err(r.bad(
                            "objective",
                            &toml::Value::Table(o.clone()),
                            "exactly one of minimize or maximize",
                        ))
                    }
                };
                let metric = r.string(o, key, "objective")?.unwrap_or_default();
                if !metrics.contains(&metric) {
                    return Err(r.bad(
                        &format!("objective.{key}"),
                        &toml::Value::String(metric),
                        format!("one of {}", metrics.join(", ")),
                    ));
                }
                Objective { metric, minimize }
            }
        };
        Ok(StudyFile {
            name,
            description,
            base,
            plan,
            phase,
            factors,
            samples,
            seed,
            objective,
        })
    }

    /// The base config's path, relative to the folder of the study file at
    /// `study_path`.
    pub fn base_path(&self, study_path: &Path) -> PathBuf {
        let base = Path::new(&self.base);
        if base.is_absolute() {
            base.to_path_buf()
        } else {
            study_path
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .join(base)
        }
    }

    /// Designs in the grid (the product of the grid factors' lengths).
    pub fn grid_designs(&self) -> usize {
        self.factors
            .iter()
            .map(|f| match &f.kind {
                FactorKind::Grid(v) => v.len(),
                FactorKind::Random(_) => 1,
            })
            .product()
    }

    /// Designs in the study: grid designs × samples.
    pub fn designs(&self) -> usize {
        self.grid_designs() * self.samples as usize
    }
}

impl From<crate::input::InputError> for StudyError {
    fn from(e: crate::input::InputError) -> StudyError {
        StudyError::Read(e)
    }
}
