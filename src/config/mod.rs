//! Design-variant configuration: reading a TOML file, applying `--set`
//! overrides, and checking every value into a [`Design`] the simulator
//! cannot get wrong.

mod file;
mod overrides;

pub use file::{BodyFile, ConfigFile, MeshFile, RunFile};
pub use overrides::Override;

use std::path::{Path, PathBuf};

/// Why a configuration could not be used. Every message names where the value
/// came from (file or `--set`), the key, the value and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// File that was asked for.
        path: PathBuf,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Syntax {
        /// File name or other origin of the text.
        origin: String,
        /// Parser message with line and column.
        message: String,
    },
    /// A key is missing, unknown or of the wrong type.
    #[error("{origin}: {message}")]
    Structure {
        /// File name or other origin of the text.
        origin: String,
        /// What is wrong, with the key path.
        message: String,
    },
    /// A key has a value outside its allowed range.
    #[error("{origin}: key `{key}` = {value}: {allowed}")]
    Value {
        /// File name or other origin of the text.
        origin: String,
        /// Dotted key path, e.g. `pinion.lateral_mass_kg`.
        key: String,
        /// The offending value as written.
        value: String,
        /// What values are allowed.
        allowed: String,
    },
    /// A `--set` argument is malformed or names an unknown key.
    #[error("--set {arg}: {message}")]
    Override {
        /// The argument as typed.
        arg: String,
        /// What is wrong.
        message: String,
    },
}

/// How the mesh position advances with time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Whole steps per mesh, `round(1/(f·dt))`, exactly as the book's program
    /// (the frequency actually simulated is quantised).
    Book,
    /// Mesh position follows `f·t` continuously: any frequency and step.
    Exact,
}

impl Phase {
    /// The name used in config files.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Book => "book",
            Phase::Exact => "exact",
        }
    }
}

/// One gear's checked parameters (see [`BodyFile`] for meanings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Bearing support stiffness along the line of action (N/m).
    pub lateral_stiffness_n_per_m: f64,
    /// Laterally moving mass (kg).
    pub lateral_mass_kg: f64,
    /// Bearing support damping (N·s/m).
    pub lateral_damping_n_s_per_m: f64,
    /// Torsional stiffness referred to the base radius (N/m).
    pub torsional_stiffness_n_per_m: f64,
    /// Rotary inertia referred to the base radius (kg).
    pub torsional_mass_kg: f64,
    /// Torsional damping referred to the base radius (N·s/m).
    pub torsional_damping_n_s_per_m: f64,
}

/// Checked mesh parameters (see [`MeshFile`] for meanings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mesh {
    /// Face width (m).
    pub face_width_m: f64,
    /// Base pitch (m).
    pub base_pitch_m: f64,
    /// Slices across the face width (≥ 1).
    pub slices: usize,
    /// Contact lines modelled (≥ 1).
    pub contact_lines: usize,
    /// Tangent of the base helix angle (–).
    pub tan_base_helix: f64,
    /// Contact stiffness per metre of line (N/m²).
    pub tooth_stiffness_n_per_m2: f64,
    /// Contact damping per metre of line (N·s/m²).
    pub tooth_damping_n_s_per_m2: f64,
    /// Misalignment across the face (m).
    pub misalignment_m: f64,
    /// Tip relief at half a base pitch from the pitch point (m).
    pub tip_relief_m: f64,
    /// Start of relief as a fraction of the base pitch (–, in [0, 0.5)).
    pub relief_start_fraction: f64,
}

/// Checked run settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    /// Mean transmitted load (N).
    pub mean_load_n: f64,
    /// Tooth mesh frequency asked for (Hz).
    pub mesh_frequency_hz: f64,
    /// Integration time step (s).
    pub time_step_s: f64,
    /// Tooth meshes to simulate.
    pub meshes: u32,
    /// How the mesh position advances.
    pub phase: Phase,
    /// Start-up time excluded from peak figures (s).
    pub settle_s: f64,
}

/// A checked design variant: every value finite and in range.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Variant name.
    pub name: String,
    /// What the variant shows.
    pub description: String,
    /// Pinion parameters.
    pub pinion: Body,
    /// Wheel parameters.
    pub wheel: Body,
    /// Mesh parameters.
    pub mesh: Mesh,
    /// Run settings.
    pub run: Run,
}

/// Default start-up window excluded from peaks (s): the book's 100 steps of
/// 50 µs.
pub const DEFAULT_SETTLE_S: f64 = 0.005;

/// Reads a config file, applies overrides in order, and checks it.
/// Returns the checked design and the file form after overrides (for
/// storing in recordings).
pub fn load(path: &Path, overrides: &[Override]) -> Result<(Design, ConfigFile), ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, &path.display().to_string(), overrides)
}

/// Parses config text (from `origin`, used in messages), applies overrides
/// and checks it.
pub fn parse(
    text: &str,
    origin: &str,
    overrides: &[Override],
) -> Result<(Design, ConfigFile), ConfigError> {
    let mut table: toml::Table =
        text.parse()
            .map_err(|e: toml::de::Error| ConfigError::Syntax {
                origin: origin.to_string(),
                message: e.to_string().trim().to_string(),
            })?;
    for o in overrides {
        o.apply(&mut table)?;
    }
    let origin = if overrides.is_empty() {
        origin.to_string()
    } else {
        format!("{origin} (after --set)")
    };
    let file: ConfigFile = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(
        |e: serde_path_to_error::Error<toml::de::Error>| {
            let path = e.path().to_string();
            let inner = e.inner().message().trim().to_string();
            if let Some(o) = overrides.iter().rev().find(|o| o.key() == path) {
                return ConfigError::Override {
                    arg: o.arg.clone(),
                    message: inner,
                };
            }
            if let Some(o) = overrides.iter().rev().find(|o| {
                o.path.len() == 2
                    && o.path[0] == path
                    && inner.contains(&format!("`{}`", o.path[1]))
            }) {
                return ConfigError::Override {
                    arg: o.arg.clone(),
                    message: format!("in [{path}]: {inner}"),
                };
            }
            ConfigError::Structure {
                origin: origin.clone(),
                message: if path == "." || path.is_empty() {
                    inner
                } else {
                    format!("in `{path}`: {inner}")
                },
            }
        },
    )?;
    let design = Design::from_file(&file, &origin).map_err(|e| match e {
        ConfigError::Value {
            key,
            value,
            allowed,
            ..
        } if overrides.iter().any(|o| o.key() == key) => ConfigError::Override {
            arg: overrides
                .iter()
                .rev()
                .find(|o| o.key() == key)
                .map(|o| o.arg.clone())
                .unwrap_or_default(),
            message: format!("key `{key}` = {value}: {allowed}"),
        },
        other => other,
    })?;
    Ok((design, file))
}

/// Serialises a config back to TOML text (the form stored in recordings).
pub fn to_toml(file: &ConfigFile) -> String {
    toml::to_string(file).unwrap_or_else(|e| format!("# config could not be serialised: {e}\n"))
}

struct Checker<'a> {
    origin: &'a str,
}

impl Checker<'_> {
    fn err(&self, key: &str, value: impl std::fmt::Display, allowed: &str) -> ConfigError {
        ConfigError::Value {
            origin: self.origin.to_string(),
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
    fn finite(&self, key: &str, v: f64, unit: &str) -> Result<f64, ConfigError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(key, v, &format!("must be a finite number ({unit})")))
        }
    }
    fn positive(&self, key: &str, v: f64, unit: &str) -> Result<f64, ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                key,
                v,
                &format!("must be a positive finite number ({unit})"),
            ))
        }
    }
    fn non_negative(&self, key: &str, v: f64, unit: &str) -> Result<f64, ConfigError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                key,
                v,
                &format!("must be zero or a positive finite number ({unit})"),
            ))
        }
    }
    fn count(&self, key: &str, v: i64, max: i64) -> Result<usize, ConfigError> {
        if (1..=max).contains(&v) {
            Ok(v as usize)
        } else {
            Err(self.err(key, v, &format!("must be a whole number from 1 to {max}")))
        }
    }
    fn body(&self, section: &str, b: &BodyFile) -> Result<Body, ConfigError> {
        let k = |name: &str| format!("{section}.{name}");
        Ok(Body {
            lateral_stiffness_n_per_m: self.positive(
                &k("lateral_stiffness_n_per_m"),
                b.lateral_stiffness_n_per_m,
                "N/m",
            )?,
            lateral_mass_kg: self.positive(&k("lateral_mass_kg"), b.lateral_mass_kg, "kg")?,
            lateral_damping_n_s_per_m: self.non_negative(
                &k("lateral_damping_n_s_per_m"),
                b.lateral_damping_n_s_per_m,
                "N·s/m",
            )?,
            torsional_stiffness_n_per_m: self.positive(
                &k("torsional_stiffness_n_per_m"),
                b.torsional_stiffness_n_per_m,
                "N/m",
            )?,
            torsional_mass_kg: self.positive(&k("torsional_mass_kg"), b.torsional_mass_kg, "kg")?,
            torsional_damping_n_s_per_m: self.non_negative(
                &k("torsional_damping_n_s_per_m"),
                b.torsional_damping_n_s_per_m,
                "N·s/m",
            )?,
        })
    }
}

/// Most slices or contact lines accepted (keeps per-step work bounded).
pub const MAX_SLICES: i64 = 1000;
/// Most contact lines accepted.
pub const MAX_CONTACT_LINES: i64 = 16;
/// Fewest time steps per mesh cycle accepted: below this the time step
/// cannot resolve the mesh frequency.
pub const MIN_STEPS_PER_MESH: f64 = 2.0;

/// Checks that a time step of `time_step_s` (s) resolves a mesh frequency
/// of `frequency_hz` (Hz): at least [`MIN_STEPS_PER_MESH`] steps per mesh.
pub fn check_resolvable(
    origin: &str,
    frequency_hz: f64,
    time_step_s: f64,
) -> Result<(), ConfigError> {
    let steps_per_mesh = 1.0 / (frequency_hz * time_step_s);
    if steps_per_mesh.is_nan() || steps_per_mesh < MIN_STEPS_PER_MESH {
        return Err(Checker { origin }.err(
            "run.mesh_frequency_hz",
            frequency_hz,
            &format!(
                "the time step of {time_step_s} s cannot resolve it: at least {MIN_STEPS_PER_MESH} steps per mesh are needed, so the frequency must be at most {} Hz (or make run.time_step_s smaller)",
                1.0 / (MIN_STEPS_PER_MESH * time_step_s)
            ),
        ));
    }
    Ok(())
}

impl Design {
    /// Checks a file form into a design; `origin` names the file in errors.
    pub fn from_file(f: &ConfigFile, origin: &str) -> Result<Design, ConfigError> {
        let c = Checker { origin };
        if f.name.trim().is_empty()
            || !f
                .name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_' || ch == '.')
        {
            return Err(c.err(
                "name",
                format!("{:?}", f.name),
                "must be a non-empty name of letters, digits, '-', '_' and '.' (it names recording files)",
            ));
        }
        let m = &f.mesh;
        let mesh = Mesh {
            face_width_m: c.positive("mesh.face_width_m", m.face_width_m, "m")?,
            base_pitch_m: c.positive("mesh.base_pitch_m", m.base_pitch_m, "m")?,
            slices: c.count("mesh.slices", m.slices, MAX_SLICES)?,
            contact_lines: c.count("mesh.contact_lines", m.contact_lines, MAX_CONTACT_LINES)?,
            tan_base_helix: c.finite("mesh.tan_base_helix", m.tan_base_helix, "–")?,
            tooth_stiffness_n_per_m2: c.positive(
                "mesh.tooth_stiffness_n_per_m2",
                m.tooth_stiffness_n_per_m2,
                "N/m per m of contact line",
            )?,
            tooth_damping_n_s_per_m2: c.non_negative(
                "mesh.tooth_damping_n_s_per_m2",
                m.tooth_damping_n_s_per_m2,
                "N·s/m per m of contact line",
            )?,
            misalignment_m: c.finite("mesh.misalignment_m", m.misalignment_m, "m")?,
            tip_relief_m: c.non_negative("mesh.tip_relief_m", m.tip_relief_m, "m")?,
            relief_start_fraction: {
                let v = m.relief_start_fraction;
                if v.is_finite() && (0.0..0.5).contains(&v) {
                    v
                } else {
                    return Err(c.err(
                        "mesh.relief_start_fraction",
                        v,
                        "must be at least 0 and below 0.5 (fraction of a base pitch from the pitch point)",
                    ));
                }
            },
        };
        let r = &f.run;
        let phase = match r.phase.as_str() {
            "book" => Phase::Book,
            "exact" => Phase::Exact,
            other => {
                return Err(c.err(
                    "run.phase",
                    format!("{other:?}"),
                    "must be \"book\" or \"exact\"",
                ))
            }
        };
        let meshes = if (1..=10_000_000).contains(&r.meshes) {
            r.meshes as u32
        } else {
            return Err(c.err(
                "run.meshes",
                r.meshes,
                "must be a whole number from 1 to 10000000",
            ));
        };
        let run = Run {
            mean_load_n: c.positive("run.mean_load_n", r.mean_load_n, "N")?,
            mesh_frequency_hz: c.positive("run.mesh_frequency_hz", r.mesh_frequency_hz, "Hz")?,
            time_step_s: c.positive("run.time_step_s", r.time_step_s, "s")?,
            meshes,
            phase,
            settle_s: c.non_negative(
                "run.settle_s",
                r.settle_s.unwrap_or(DEFAULT_SETTLE_S),
                "s",
            )?,
        };
        check_resolvable(origin, run.mesh_frequency_hz, run.time_step_s)?;
        let design = Design {
            name: f.name.clone(),
            description: f.description.clone(),
            pinion: c.body("pinion", &f.pinion)?,
            wheel: c.body("wheel", &f.wheel)?,
            mesh,
            run,
        };
        let steps = design.total_steps();
        if steps > 2_000_000_000 {
            return Err(c.err(
                "run.meshes",
                r.meshes,
                &format!("gives {steps} time steps; at most 2000000000 are allowed"),
            ));
        }
        if design.settle_steps() >= steps {
            return Err(c.err(
                "run.settle_s",
                run.settle_s,
                &format!(
                    "must be shorter than the run ({} s = {} meshes); add meshes or shorten the settling time",
                    steps as f64 * run.time_step_s,
                    run.meshes
                ),
            ));
        }
        Ok(design)
    }

    /// Time steps per mesh cycle: `round(1/(f·dt))` in book mode; in exact
    /// mode `1/(f·dt)`, snapped to the nearest whole number when within
    /// 1e-9 of it, so that exact mode repeats book mode bit for bit there.
    pub fn steps_per_mesh(&self) -> f64 {
        let p = 1.0 / (self.run.mesh_frequency_hz * self.run.time_step_s);
        match self.run.phase {
            Phase::Book => p.round(),
            Phase::Exact => {
                if (p - p.round()).abs() <= 1e-9 * p {
                    p.round()
                } else {
                    p
                }
            }
        }
    }

    /// The mesh frequency actually simulated (Hz): the asked one in exact
    /// mode, the quantised `1/(kk·dt)` in book mode.
    pub fn simulated_frequency_hz(&self) -> f64 {
        match self.run.phase {
            Phase::Book => 1.0 / (self.steps_per_mesh() * self.run.time_step_s),
            Phase::Exact => self.run.mesh_frequency_hz,
        }
    }

    /// Number of integration steps in the run.
    pub fn total_steps(&self) -> u64 {
        let n = self.run.meshes as f64 * self.steps_per_mesh();
        n.round().max(1.0) as u64
    }

    /// The first integration step (1-based, as in the book) counted in peak
    /// figures: `round(settle_s / dt)`, at least 1 (book: 100).
    pub fn settle_steps(&self) -> u64 {
        ((self.run.settle_s / self.run.time_step_s).round() as u64).max(1)
    }

    /// Recording base name: `<variant>-<load>N-<frequency>Hz`.
    pub fn recording_stem(&self) -> String {
        format!(
            "{}-{}N-{}Hz",
            self.name,
            trim_number(self.run.mean_load_n),
            trim_number(self.run.mesh_frequency_hz)
        )
    }
}

/// Formats a number without a trailing `.0` (3000 → "3000", 812.5 → "812.5").
pub fn trim_number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

/// Every numeric key of a config, flattened as `section_key` (for example
/// `pinion_lateral_mass_kg`), in file order: the design parameters stored in
/// recordings.
pub fn numeric_values(file: &ConfigFile) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    if let Ok(toml::Value::Table(t)) = toml::Value::try_from(file) {
        for (section, v) in &t {
            if let toml::Value::Table(keys) = v {
                for (k, x) in keys {
                    let value = match x {
                        toml::Value::Float(f) => Some(*f),
                        toml::Value::Integer(i) => Some(*i as f64),
                        _ => None,
                    };
                    if let Some(value) = value {
                        out.push((format!("{section}_{k}"), value));
                    }
                }
            }
        }
    }
    out
}
