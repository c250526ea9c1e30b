//! Design studies: many variants of one base design, each swept over the
//! same operating points, measured by the same metrics and ranked.
//!
//! A study file ([`mod@file`]) names a base config, the operating points (loads
//! × mesh frequencies, as a sweep), and factors: config keys given a grid of
//! values (a full factorial) or a distribution to draw from. Design `i` is
//! the grid design `i / samples` with draw `i % samples` of the random
//! factors, drawn from the study's seed on a random stream of its own (a
//! ChaCha8 stream numbered `i`), so it is the same whatever the shard
//! count, the thread count or the order of evaluation.
//!
//! Shards split the designs round-robin (`i mod N`); every shard carries
//! the study's hash (SHA-256 of the study file and the base config), and
//! merged shards give exactly the results of the whole study.

pub mod file;

use std::sync::atomic::{AtomicBool, Ordering};

use rand::Rng as _;
use rand_chacha::rand_core::SeedableRng as _;
use rand_distr::Distribution as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::Digest as _;

use crate::config::{ConfigError, Design, Override, Work};
use crate::sweep::{run_sweep, SweepError, SweepPlan, SweepPoint};
pub use file::{Distribution, Factor, FactorKind, Objective, StudyError, StudyFile};

/// Mesh positions of the static transmission error over one cycle.
pub const STATIC_TE_POSITIONS: usize = 100;
/// Draws tried for a bounded normal factor before the design is rejected.
const MAX_DRAWS: usize = 10_000;

/// A study ready to run: its file, its base design, its hash.
#[derive(Debug, Clone)]
pub struct Study {
    /// The checked study file.
    pub file: StudyFile,
    /// The base design every design varies.
    pub base: Design,
    /// Text of the study file.
    pub study_text: String,
    /// Text of the base config.
    pub base_text: String,
    /// SHA-256 (hex) of the study file and the base config: names the
    /// study in shards.
    pub hash: String,
}

/// Which share of the designs a run evaluates: shard `index` (1-based) of
/// `count`, holding the designs `i` with `i mod count = index − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard (1-based).
    pub index: u32,
    /// Shards in all.
    pub count: u32,
}

impl Shard {
    /// The whole study.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Whether design `i` belongs to this shard.
    pub fn holds(self, design: usize) -> bool {
        design % self.count as usize == (self.index - 1) as usize
    }
}

/// A shard that is not `I/N` with 1 ≤ I ≤ N ≤ 100,000, as typed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0:?}: a shard is I/N with 1 ≤ I ≤ N ≤ 100000 (shard 2 of 3 is 2/3)")]
pub struct ShardError(pub String);

/// Why a drawn factor has no value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DrawError {
    /// The distribution's parameters are refused by the sampler.
    #[error("{key}: {reason}")]
    Distribution {
        /// The factor's key (`mesh.misalignment_m`).
        key: String,
        /// The sampler's reason.
        reason: String,
    },
    /// A bounded normal factor kept falling outside its bounds.
    #[error("{key}: no draw within the bounds in {tries} tries")]
    OutOfBounds {
        /// The factor's key.
        key: String,
        /// Draws tried.
        tries: usize,
    },
}

/// Why a design of a study is rejected before it is run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Rejection {
    /// The config checks refuse the design.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The time-step policy refuses it.
    #[error(transparent)]
    Step(#[from] crate::linear::StepError),
}

impl std::str::FromStr for Shard {
    type Err = ShardError;
    /// `I/N`, 1 ≤ I ≤ N ≤ 100,000.
    fn from_str(s: &str) -> Result<Shard, ShardError> {
        let bad = || ShardError(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = i.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if index >= 1 && index <= count && count <= 100_000 {
            Ok(Shard { index, count })
        } else {
            Err(bad())
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// How a design fared.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", content = "reason", rename_all = "lowercase")]
pub enum DesignStatus {
    /// Evaluated at every operating point.
    Ok,
    /// The config checks refused the design (its reason).
    Rejected(String),
    /// A point could not be computed (its reason: the run diverged).
    Failed(String),
}

impl DesignStatus {
    /// The status as `designs.csv` writes it: `ok`, `rejected: …`,
    /// `failed: …`.
    pub fn as_text(&self) -> String {
        match self {
            DesignStatus::Ok => "ok".to_string(),
            DesignStatus::Rejected(r) => format!("rejected: {r}"),
            DesignStatus::Failed(r) => format!("failed: {r}"),
        }
    }

    /// Reads [`DesignStatus::as_text`] back.
    pub fn from_text(s: &str) -> Option<DesignStatus> {
        if s == "ok" {
            Some(DesignStatus::Ok)
        } else if let Some(r) = s.strip_prefix("rejected: ") {
            Some(DesignStatus::Rejected(r.to_string()))
        } else {
            s.strip_prefix("failed: ")
                .map(|r| DesignStatus::Failed(r.to_string()))
        }
    }
}

/// The metrics of one design over the study's operating points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Largest dynamic factor (peak / mean load) over all points (–).
    pub worst_dynamic_factor: f64,
    /// Share of the points with any time out of contact (–).
    pub bounce_fraction: f64,
    /// Largest peak-to-peak pinion bearing force over all points (N).
    pub max_bearing_force_pp_n: f64,
    /// Per operating load: lowest frequency with any time out of contact
    /// (Hz), if any.
    pub first_bounce_hz: Vec<Option<f64>>,
    /// Per operating load: highest frequency with any time out of contact
    /// (Hz), if any.
    pub last_bounce_hz: Vec<Option<f64>>,
    /// Per operating load: peak-to-peak static transmission error over one
    /// mesh cycle (µm).
    pub static_te_pp_um: Vec<f64>,
}

impl Metrics {
    /// The metric named `name` ([`file::metric_names`]); `None` when it
    /// has no value (a load that never bounces has no first bounce).
    pub fn get(&self, name: &str, loads_n: &[f64]) -> Option<f64> {
        match name {
            "worst_dynamic_factor" => return Some(self.worst_dynamic_factor),
            "bounce_fraction" => return Some(self.bounce_fraction),
            "max_bearing_force_pp_n" => return Some(self.max_bearing_force_pp_n),
            _ => {}
        }
        for (k, &l) in loads_n.iter().enumerate() {
            let l = crate::config::trim_number(l);
            if name == format!("first_bounce_hz_{l}N") {
                return self.first_bounce_hz.get(k).copied().flatten();
            }
            if name == format!("last_bounce_hz_{l}N") {
                return self.last_bounce_hz.get(k).copied().flatten();
            }
            if name == format!("static_te_pp_um_{l}N") {
                return self.static_te_pp_um.get(k).copied();
            }
        }
        None
    }
}

/// One design's place in the study: its factor values and what it gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignResult {
    /// Design number (0-based).
    pub design: usize,
    /// The factor values, in the study's factor order, as TOML writes them.
    pub values: Vec<String>,
    /// How it fared.
    pub status: DesignStatus,
    /// Its metrics, when evaluated.
    pub metrics: Option<Metrics>,
    /// Its operating points, in sweep order.
    pub points: Vec<SweepPoint>,
}

/// What a study run gives back.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyOutcome {
    /// The designs evaluated, by design number.
    pub designs: Vec<DesignResult>,
    /// True when a stop request ended it early: `designs` holds only those
    /// finished.
    pub interrupted: bool,
}

/// A TOML value as `designs.csv` writes it.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{}", crate::schema::csv::Num(*f)),
        other => other.to_string(),
    }
}

/// SHA-256 (hex) of the study text and the base config text.
pub fn study_hash(study_text: &str, base_text: &str) -> String {
    let mut h = sha2::Sha256::new();
    h.update(b"gearbounce study\0");
    h.update((study_text.len() as u64).to_le_bytes());
    h.update(study_text.as_bytes());
    h.update((base_text.len() as u64).to_le_bytes());
    h.update(base_text.as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

impl Study {
    /// Reads the study file at `path` and its base config.
    pub fn load(path: &std::path::Path) -> Result<Study, StudyError> {
        let study_text = crate::input::read_text(path, "study file")?;
        let origin = path.display().to_string();
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "study".to_string());
        let file = StudyFile::parse(&study_text, &origin, &stem)?;
        let base_path = file.base_path(path);
        let base_text =
            crate::input::read_text(&base_path, "base config file").map_err(|cause| {
                StudyError::Base {
                    origin: origin.clone(),
                    cause: ConfigError::Read(cause),
                }
            })?;
        Study::from_texts(
            &study_text,
            &base_text,
            &origin,
            &base_path.display().to_string(),
            &stem,
        )
    }

    /// A study from the texts of its file and base config (as a shard
    /// folder keeps them).
    pub fn from_texts(
        study_text: &str,
        base_text: &str,
        origin: &str,
        base_origin: &str,
        stem: &str,
    ) -> Result<Study, StudyError> {
        let file = StudyFile::parse(study_text, origin, stem)?;
        let mut overrides = Vec::new();
        if let Some(p) = &file.phase {
            overrides.push(Override {
                origin: format!("{origin}: operating.phase = {p:?}"),
                path: vec!["run".into(), "phase".into()],
                value: toml::Value::String(p.clone()),
            });
        }
        let base = crate::config::parse(base_text, base_origin, &overrides).map_err(|cause| {
            StudyError::Base {
                origin: origin.to_string(),
                cause,
            }
        })?;
        let study = Study {
            hash: study_hash(study_text, base_text),
            file,
            base,
            study_text: study_text.to_string(),
            base_text: base_text.to_string(),
        };
        study.check_factor_keys(origin)?;
        Ok(study)
    }

    /// Every factor must name a key the config has (or may have): a value
    /// the config cannot hold at all is an error of the study file, not a
    /// design to reject.
    fn check_factor_keys(&self, origin: &str) -> Result<(), StudyError> {
        for f in &self.file.factors {
            let probe = match &f.kind {
                FactorKind::Grid(v) => v.clone(),
                FactorKind::Random(d) => vec![toml::Value::Float(match d {
                    Distribution::Uniform { min, .. } => *min,
                    Distribution::Normal { mean, .. } => *mean,
                    Distribution::Triangular { mode, .. } => *mode,
                })],
            };
            for value in probe {
                match self.base.with_overrides(&[self.override_of(f, &value)]) {
                    Ok(_) | Err(ConfigError::Value { .. }) => {}
                    Err(e) => {
                        return Err(StudyError::Value {
                            origin: origin.to_string(),
                            key: format!("factors.{:?}", f.key),
                            value: value_text(&value),
                            allowed: format!("the base config does not take it: {e}"),
                        })
                    }
                }
            }
        }
        Ok(())
    }

    fn override_of(&self, f: &Factor, value: &toml::Value) -> Override {
        Override {
            origin: format!("factor {} = {}", f.key, value_text(value)),
            path: f.key.split('.').map(str::to_string).collect(),
            value: value.clone(),
        }
    }

    /// The factor values of design `i`: its grid values (the last factor
    /// varying fastest) and its draws of the random factors. `Err` when a
    /// bounded draw keeps falling outside its bounds.
    pub fn design_values(&self, i: usize) -> Result<Vec<toml::Value>, DrawError> {
        let samples = self.file.samples as usize;
        let mut grid = i / samples.max(1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.file.seed);
        rng.set_stream(i as u64);
        let mut values = vec![toml::Value::Integer(0); self.file.factors.len()];
        // Grid positions, last factor fastest.
        for (k, f) in self.file.factors.iter().enumerate().rev() {
            if let FactorKind::Grid(v) = &f.kind {
                values[k] = v[grid % v.len()].clone();
                grid /= v.len();
            }
        }
        // Draws, in factor order.
        for (k, f) in self.file.factors.iter().enumerate() {
            if let FactorKind::Random(d) = &f.kind {
                values[k] = toml::Value::Float(draw(d, &mut rng, &f.key)?);
            }
        }
        Ok(values)
    }

    /// Design `i`: its factor values as text and the design, checked, or
    /// why the checks refuse it; `Err` when a factor could not be drawn.
    #[allow(clippy::type_complexity)]
    pub fn design(&self, i: usize) -> Result<(Vec<String>, Result<Design, Rejection>), DrawError> {
        let values = self.design_values(i)?;
        let overrides: Vec<Override> = self
            .file
            .factors
            .iter()
            .zip(&values)
            .map(|(f, v)| self.override_of(f, v))
            .collect();
        let text = values.iter().map(value_text).collect();
        let design = self
            .base
            .with_overrides(&overrides)
            .map_err(Rejection::from)
            .and_then(|d| {
                crate::linear::check_time_step(&d, false)
                    .map(|_| d)
                    .map_err(Rejection::from)
            });
        Ok((text, design))
    }

    /// An upper bound on the work of the designs `shard` holds (every
    /// design checked; those the checks refuse cost nothing).
    pub fn work(&self, shard: Shard) -> Result<Work, SweepError> {
        let mut total = Work::default();
        for i in (0..self.file.designs()).filter(|&i| shard.holds(i)) {
            if let Ok((_, Ok(d))) = self.design(i) {
                total = total.plus(crate::sweep::work(&d, &self.file.plan, 0)?);
            }
        }
        Ok(total)
    }

    /// Evaluates the designs of `shard` (in parallel; the results do not
    /// depend on the thread count). `on_design` is called after each
    /// design with its number of points (for a progress bar). A stop
    /// request ends it early with the designs finished.
    pub fn run(
        &self,
        shard: Shard,
        stop: Option<&AtomicBool>,
        on_design: &(dyn Fn(usize) + Sync),
    ) -> StudyOutcome {
        let wanted: Vec<usize> = (0..self.file.designs())
            .filter(|&i| shard.holds(i))
            .collect();
        let results: Vec<Option<DesignResult>> = wanted
            .par_iter()
            .map(|&i| {
                if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    return None;
                }
                let r = self.evaluate(i, stop);
                if r.is_some() {
                    on_design(self.file.plan.len());
                }
                r
            })
            .collect();
        let interrupted = results.iter().any(Option::is_none);
        StudyOutcome {
            designs: results.into_iter().flatten().collect(),
            interrupted,
        }
    }

    /// One design; `None` when a stop request cut its sweep short.
    fn evaluate(&self, i: usize, stop: Option<&AtomicBool>) -> Option<DesignResult> {
        let result = |values, status, metrics, points| {
            Some(DesignResult {
                design: i,
                values,
                status,
                metrics,
                points,
            })
        };
        let (values, design) = match self.design(i) {
            Ok(x) => x,
            Err(why) => {
                let values = vec![String::new(); self.file.factors.len()];
                return result(
                    values,
                    DesignStatus::Rejected(why.to_string()),
                    None,
                    Vec::new(),
                );
            }
        };
        let design = match design {
            Ok(d) => d,
            Err(why) => {
                return result(
                    values,
                    DesignStatus::Rejected(why.to_string()),
                    None,
                    Vec::new(),
                )
            }
        };
        let plan = &self.file.plan;
        match run_sweep(&design, plan, stop, &|| {}) {
            Ok(o) if o.interrupted => None,
            Ok(o) => {
                let metrics = metrics(&design, plan, &o.points);
                result(values, DesignStatus::Ok, Some(metrics), o.points)
            }
            Err(SweepError::Config { cause, .. }) => result(
                values,
                DesignStatus::Rejected(cause.to_string()),
                None,
                Vec::new(),
            ),
            Err(e) => result(
                values,
                DesignStatus::Failed(e.to_string()),
                None,
                Vec::new(),
            ),
        }
    }

    /// The metric names of this study, in `designs.csv` order.
    pub fn metric_names(&self) -> Vec<String> {
        file::metric_names(self.file.plan.loads_n())
    }
}

/// One draw of the random factor `key`.
fn draw(d: &Distribution, rng: &mut rand_chacha::ChaCha8Rng, key: &str) -> Result<f64, DrawError> {
    let refused = |e: &dyn std::fmt::Display| DrawError::Distribution {
        key: key.to_string(),
        reason: e.to_string(),
    };
    match *d {
        Distribution::Uniform { min, max } => Ok(rng.random_range(min..max)),
        Distribution::Triangular { min, mode, max } => {
            if min == max {
                return Ok(min);
            }
            rand_distr::Triangular::new(min, max, mode)
                .map(|t| t.sample(rng))
                .map_err(|e| refused(&e))
        }
        Distribution::Normal {
            mean,
            std,
            min,
            max,
        } => {
            let n = rand_distr::Normal::new(mean, std).map_err(|e| refused(&e))?;
            for _ in 0..MAX_DRAWS {
                let x = n.sample(rng);
                if min.is_none_or(|m| x >= m) && max.is_none_or(|m| x <= m) {
                    return Ok(x);
                }
            }
            Err(DrawError::OutOfBounds {
                key: key.to_string(),
                tries: MAX_DRAWS,
            })
        }
    }
}

/// The metrics of a design's points (and its static transmission error at
/// each operating load).
pub fn metrics(design: &Design, plan: &SweepPlan, points: &[SweepPoint]) -> Metrics {
    let loads = plan.loads_n();
    let fold = |f: fn(&SweepPoint) -> f64| points.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    let bouncing = |p: &&SweepPoint| p.loss_of_contact_fraction > 0.0;
    let at_load = |l: f64| points.iter().filter(move |p| p.mean_load_n == l);
    Metrics {
        worst_dynamic_factor: fold(|p| p.dynamic_factor),
        bounce_fraction: points.iter().filter(bouncing).count() as f64 / points.len().max(1) as f64,
        max_bearing_force_pp_n: fold(|p| p.pinion_bearing_force_pp_n),
        first_bounce_hz: loads
            .iter()
            .map(|&l| {
                at_load(l)
                    .filter(bouncing)
                    .map(|p| p.mesh_frequency_hz)
                    .reduce(f64::min)
            })
            .collect(),
        last_bounce_hz: loads
            .iter()
            .map(|&l| {
                at_load(l)
                    .filter(bouncing)
                    .map(|p| p.mesh_frequency_hz)
                    .reduce(f64::max)
            })
            .collect(),
        static_te_pp_um: loads.iter().map(|&l| static_te_pp_um(design, l)).collect(),
    }
}

/// Peak-to-peak static transmission error over one mesh cycle at `load_n`
/// (µm); NaN when the design cannot take that load.
pub fn static_te_pp_um(design: &Design, load_n: f64) -> f64 {
    let Ok(d) = design.with(load_n, design.run().mesh_frequency_hz()) else {
        return f64::NAN;
    };
    let te = crate::linear::receptance::static_transmission_error(&d, STATIC_TE_POSITIONS);
    let (lo, hi) = te
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (
                lo.min(p.transmission_error_m),
                hi.max(p.transmission_error_m),
            )
        });
    (hi - lo) * 1e6
}

/// Ranks designs by the objective: 1 for the best, ties broken by design
/// number; designs without a value (rejected, failed, or a metric with no
/// value) are not ranked. Returns one rank per entry of `designs`.
pub fn rank(
    designs: &[DesignResult],
    objective: &Objective,
    loads_n: &[f64],
) -> Vec<Option<usize>> {
    let mut order: Vec<(usize, f64)> = designs
        .iter()
        .enumerate()
        .filter_map(|(k, d)| {
            d.metrics
                .as_ref()
                .and_then(|m| m.get(&objective.metric, loads_n))
                .filter(|v| v.is_finite())
                .map(|v| (k, v))
        })
        .collect();
    order.sort_by(|a, b| {
        let by_value = if objective.minimize {
            a.1.total_cmp(&b.1)
        } else {
            b.1.total_cmp(&a.1)
        };
        by_value.then(designs[a.0].design.cmp(&designs[b.0].design))
    });
    let mut ranks = vec![None; designs.len()];
    for (r, (k, _)) in order.iter().enumerate() {
        ranks[*k] = Some(r + 1);
    }
    ranks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_round_robin() {
        let s: Shard = "2/3".parse().expect("shard");
        let held: Vec<usize> = (0..9).filter(|&i| s.holds(i)).collect();
        assert_eq!(held, [1, 4, 7]);
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}

/// One design as a study's recordings store it (no points).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignSummary {
    /// Design number (0-based).
    pub design: usize,
    /// Factor values, in the study's factor order.
    pub values: Vec<String>,
    /// How it fared.
    pub status: DesignStatus,
    /// Its metrics, when evaluated.
    pub metrics: Option<Metrics>,
    /// Its rank by the objective (1 is best), when ranked.
    pub rank: Option<usize>,
}

/// A study's results as its recordings store them, for `inspect` and
/// `compare`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudySummary {
    /// Study name.
    pub name: String,
    /// What it asks.
    pub description: String,
    /// The study's hash ([`study_hash`]).
    pub hash: String,
    /// The base design's variant name.
    pub variant: String,
    /// The factor keys, in order.
    pub factors: Vec<String>,
    /// Operating loads (N).
    pub loads_n: Vec<f64>,
    /// Operating frequencies (Hz).
    pub frequencies_hz: Vec<f64>,
    /// The objective's metric.
    pub objective: String,
    /// True when the objective is minimised.
    pub minimize: bool,
    /// `complete` or `interrupted`.
    pub status: String,
    /// Every design evaluated, by design number.
    pub designs: Vec<DesignSummary>,
}

impl Study {
    /// The summary of `results` ranked as `ranks` says.
    pub fn summary(
        &self,
        results: &[DesignResult],
        ranks: &[Option<usize>],
        status: &str,
    ) -> StudySummary {
        StudySummary {
            name: self.file.name.clone(),
            description: self.file.description.clone(),
            hash: self.hash.clone(),
            variant: self.base.name().to_string(),
            factors: self.file.factors.iter().map(|f| f.key.clone()).collect(),
            loads_n: self.file.plan.loads_n().to_vec(),
            frequencies_hz: self.file.plan.frequencies_hz().to_vec(),
            objective: self.file.objective.metric.clone(),
            minimize: self.file.objective.minimize,
            status: status.to_string(),
            designs: results
                .iter()
                .zip(ranks)
                .map(|(r, &rank)| DesignSummary {
                    design: r.design,
                    values: r.values.clone(),
                    status: r.status.clone(),
                    metrics: r.metrics.clone(),
                    rank,
                })
                .collect(),
        }
    }
}

/// Why shards cannot be merged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// Shards of two studies.
    #[error("{first} and {other} hold shards of different studies (study hashes {first_hash} and {other_hash}): merge the shards of one study")]
    Mixed {
        /// A shard folder.
        first: String,
        /// Its study hash.
        first_hash: String,
        /// A shard of another study.
        other: String,
        /// That one's hash.
        other_hash: String,
    },
    /// Shards cut into different counts.
    #[error("{first} is shard {first_shard} and {other} is shard {other_shard}: shards of one run of the study have the same count")]
    Counts {
        /// A shard folder.
        first: String,
        /// Its shard.
        first_shard: Shard,
        /// Another.
        other: String,
        /// Its shard.
        other_shard: Shard,
    },
    /// The same shard twice.
    #[error("shard {shard} is given twice: {first} and {second}")]
    Duplicate {
        /// The shard.
        shard: Shard,
        /// One folder.
        first: String,
        /// The other.
        second: String,
    },
    /// Shards missing.
    #[error("shards {missing} of {count} are missing (given: {given})")]
    Missing {
        /// The missing shard numbers, listed.
        missing: String,
        /// Shards in all.
        count: u32,
        /// The folders given.
        given: String,
    },
    /// A shard that was interrupted.
    #[error("{folder} holds shard {shard}, which was interrupted before all its designs were done: run that shard again")]
    Interrupted {
        /// The folder.
        folder: String,
        /// Its shard.
        shard: Shard,
    },
    /// A shard's designs are not the ones its number holds.
    #[error("{folder} (shard {shard}) should hold {expected} designs and holds {found}")]
    Incomplete {
        /// The folder.
        folder: String,
        /// Its shard.
        shard: Shard,
        /// Designs the shard holds.
        expected: usize,
        /// Designs found.
        found: usize,
    },
}

/// One shard as read back: its folder, its shard, its study's hash, its
/// status and its designs.
#[derive(Debug, Clone)]
pub struct ShardResults {
    /// The folder, for messages.
    pub folder: String,
    /// Which shard.
    pub shard: Shard,
    /// Its study's hash.
    pub hash: String,
    /// `complete` or `interrupted`.
    pub status: String,
    /// Its designs.
    pub designs: Vec<DesignResult>,
}

/// Checks that `shards` are every shard of `study` (whose hash the first
/// shard carries), once each and all complete, and returns their designs
/// in design order.
pub fn merge(study: &Study, shards: Vec<ShardResults>) -> Result<Vec<DesignResult>, MergeError> {
    let Some(first) = shards.first() else {
        return Err(MergeError::Missing {
            missing: "all".into(),
            count: 0,
            given: "none".into(),
        });
    };
    for s in &shards {
        if s.hash != first.hash {
            return Err(MergeError::Mixed {
                first: first.folder.clone(),
                first_hash: first.hash.clone(),
                other: s.folder.clone(),
                other_hash: s.hash.clone(),
            });
        }
        if s.shard.count != first.shard.count {
            return Err(MergeError::Counts {
                first: first.folder.clone(),
                first_shard: first.shard,
                other: s.folder.clone(),
                other_shard: s.shard,
            });
        }
        if s.status != "complete" {
            return Err(MergeError::Interrupted {
                folder: s.folder.clone(),
                shard: s.shard,
            });
        }
    }
    let count = first.shard.count;
    let mut seen: Vec<Option<&ShardResults>> = vec![None; count as usize];
    for s in &shards {
        let slot = &mut seen[(s.shard.index - 1) as usize];
        if let Some(other) = slot {
            return Err(MergeError::Duplicate {
                shard: s.shard,
                first: other.folder.clone(),
                second: s.folder.clone(),
            });
        }
        *slot = Some(s);
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(i, _)| (i + 1).to_string())
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing {
            missing: missing.join(", "),
            count,
            given: shards
                .iter()
                .map(|s| s.folder.clone())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let total = study.file.designs();
    let mut all = Vec::with_capacity(total);
    for s in &shards {
        let expected = (0..total).filter(|&i| s.shard.holds(i)).count();
        let right =
            s.designs.len() == expected && s.designs.iter().all(|d| s.shard.holds(d.design));
        if !right {
            return Err(MergeError::Incomplete {
                folder: s.folder.clone(),
                shard: s.shard,
                expected,
                found: s.designs.len(),
            });
        }
        all.extend(s.designs.iter().cloned());
    }
    all.sort_by_key(|d| d.design);
    Ok(all)
}

/// What a study folder says of itself (`manifest.json`): which study,
/// which shard, how many designs, and whether it is complete.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always `gearbounce study`.
    pub kind: String,
    /// Study name.
    pub study: String,
    /// The study's hash ([`study_hash`]).
    pub study_hash: String,
    /// The gearbounce version that wrote it.
    pub gearbounce_version: String,
    /// Which shard (1/1 for a whole study or a merge).
    pub shard: Shard,
    /// Designs in the whole study.
    pub designs_in_study: usize,
    /// Designs in this folder.
    pub designs: usize,
    /// `complete` or `interrupted`.
    pub status: String,
}

/// The `kind` of every manifest.
pub const MANIFEST_KIND: &str = "gearbounce study";
