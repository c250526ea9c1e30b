//! Design-variant configuration: reading a TOML file, applying overrides,
//! and checking every value into a [`Design`], the only form the simulator
//! takes. A `Design` can only be made by these checks (its fields are
//! private), so a library user cannot build one that skips them:
//!
//! ```compile_fail
//! // The parts of a design cannot be assembled by hand...
//! let d = gearbounce_core::config::Design { name: String::new() };
//! ```
//!
//! ```compile_fail
//! # fn f(design: &mut gearbounce_core::config::Design) {
//! // ...nor changed afterwards.
//! design.run.mean_load_n = f64::NAN;
//! # }
//! ```
//!
//! Every accepted value is finite and within a range wide enough for any
//! real gear pair (many orders of magnitude) and narrow enough that the
//! stepping and the linear analysis stay well conditioned; relief,
//! misalignment, backlash and the static deflection are bounded against
//! the base pitch. Each refusal names where the value came from (the file or
//! the option the user typed), the key, the value and what is allowed.

mod file;
mod limits;
mod overrides;

pub use file::{BodyFile, ConfigFile, ErrorsFile, MeshFile, RunFile};
pub use limits::{LimitError, Limits, Work};
pub use overrides::Override;

use std::path::Path;

/// Why a configuration could not be used. Every message names where the
/// value came from (file or option), the key, the value and what is
/// allowed, and gives each cause once.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read (missing, not a regular file, too
    /// large, not text).
    #[error("cannot read the config file {0}")]
    Read(crate::input::InputError),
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
        /// File name, or the option the value came from (`--load nan`).
        origin: String,
        /// Dotted key path, e.g. `pinion.lateral_mass_kg`.
        key: String,
        /// The offending value as written.
        value: String,
        /// What values are allowed.
        allowed: String,
    },
    /// An override (`--set`, `--load`, `--frequency`) is malformed or names
    /// an unknown key.
    #[error("{origin}: {message}")]
    Override {
        /// The override as typed (`--set gear.mass=3`).
        origin: String,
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

/// Declares a checked parameter struct with private fields and a getter per
/// field (the getter carries the field's documentation).
macro_rules! checked {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* $field:ident: $ty:ty,)* }) => {
        $(#[$m])*
        pub struct $name {
            $($field: $ty,)*
        }
        impl $name {
            $($(#[$fm])* #[inline] pub fn $field(&self) -> $ty { self.$field })*
        }
    };
}

checked! {
    /// One gear's checked parameters (see [`BodyFile`] for meanings).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Body {
        /// Bearing support stiffness along the line of action (N/m).
        lateral_stiffness_n_per_m: f64,
        /// Laterally moving mass (kg).
        lateral_mass_kg: f64,
        /// Bearing support damping (N·s/m).
        lateral_damping_n_s_per_m: f64,
        /// Torsional stiffness referred to the base radius (N/m).
        torsional_stiffness_n_per_m: f64,
        /// Rotary inertia referred to the base radius (kg).
        torsional_mass_kg: f64,
        /// Torsional damping referred to the base radius (N·s/m).
        torsional_damping_n_s_per_m: f64,
    }
}

checked! {
    /// Checked mesh parameters (see [`MeshFile`] for meanings).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Mesh {
        /// Face width (m).
        face_width_m: f64,
        /// Base pitch (m).
        base_pitch_m: f64,
        /// Slices across the face width (≥ 1).
        slices: usize,
        /// Contact lines modelled (≥ 1).
        contact_lines: usize,
        /// Tangent of the base helix angle (–).
        tan_base_helix: f64,
        /// Contact stiffness per metre of line (N/m²).
        tooth_stiffness_n_per_m2: f64,
        /// Contact damping per metre of line (N·s/m²).
        tooth_damping_n_s_per_m2: f64,
        /// Misalignment across the face (m).
        misalignment_m: f64,
        /// Tip relief at half a base pitch from the pitch point (m).
        tip_relief_m: f64,
        /// Start of relief as a fraction of the base pitch (–, in [0, 0.5)).
        relief_start_fraction: f64,
        /// Normal backlash along the line of action (m): the back flanks
        /// engage when the teeth separate by more than this. `None`: no back
        /// flank (the book's model).
        backlash_m: Option<f64>,
    }
}

checked! {
    /// Checked run settings.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Run {
        /// Mean transmitted load (N).
        mean_load_n: f64,
        /// Tooth mesh frequency asked for (Hz).
        mesh_frequency_hz: f64,
        /// Integration time step (s).
        time_step_s: f64,
        /// Tooth meshes to simulate.
        meshes: u32,
        /// How the mesh position advances.
        phase: Phase,
        /// Start-up time excluded from peak figures (s).
        settle_s: f64,
    }
}

/// A checked design variant: every value finite and in range. Made only by
/// [`Design::from_file`] (or [`load`] and [`parse`]), and changed only into
/// another checked design ([`Design::with`], [`Design::with_overrides`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    file: ConfigFile,
    origin: String,
    pinion: Body,
    wheel: Body,
    mesh: Mesh,
    run: Run,
    teeth: Option<Teeth>,
    errors: Option<ToothErrors>,
}

/// The tooth counts of a design that numbers its teeth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Teeth {
    pinion: u32,
    wheel: u32,
}

impl Teeth {
    /// Teeth of the pinion, `Z1`.
    pub fn pinion(&self) -> u32 {
        self.pinion
    }
    /// Teeth of the wheel, `Z2`.
    pub fn wheel(&self) -> u32 {
        self.wheel
    }
    /// Meshes of the hunting period, `lcm(Z1, Z2)`: after it every pair of
    /// teeth has met and the next meeting repeats the first.
    pub fn hunting_meshes(&self) -> u64 {
        let (a, b) = (u64::from(self.pinion), u64::from(self.wheel));
        let mut x = a;
        let mut y = b;
        while y != 0 {
            (x, y) = (y, x % y);
        }
        a / x * b
    }
}

/// Checked tooth errors: every value along the line of action (m), positive
/// adding interference.
#[derive(Debug, Clone, PartialEq)]
pub struct ToothErrors {
    /// Cumulative pitch deviation of each pinion tooth, tooth 1 first: the
    /// file's list plus the drawn deviations (m).
    pinion_pitch_m: Vec<f64>,
    /// Cumulative pitch deviation of each wheel tooth (m).
    wheel_pitch_m: Vec<f64>,
    /// Pinion runout amplitude (m) and its phase at the start (rad).
    pinion_runout: (f64, f64),
    /// Wheel runout amplitude (m) and its phase at the start (rad).
    wheel_runout: (f64, f64),
}

impl ToothErrors {
    /// Cumulative pitch deviation of each pinion tooth, tooth 1 first (m).
    pub fn pinion_pitch_m(&self) -> &[f64] {
        &self.pinion_pitch_m
    }
    /// Cumulative pitch deviation of each wheel tooth, tooth 1 first (m).
    pub fn wheel_pitch_m(&self) -> &[f64] {
        &self.wheel_pitch_m
    }
    /// Pinion runout: amplitude (m) and phase at the start of the run (rad).
    pub fn pinion_runout(&self) -> (f64, f64) {
        self.pinion_runout
    }
    /// Wheel runout: amplitude (m) and phase at the start of the run (rad).
    pub fn wheel_runout(&self) -> (f64, f64) {
        self.wheel_runout
    }
}

/// Fewest teeth accepted on a gear.
pub const MIN_TEETH: i64 = 3;
/// Most teeth accepted on a gear.
pub const MAX_TEETH: i64 = 1000;
/// Largest angle accepted for a runout phase (rad): a turn either way.
pub const MAX_PHASE_RAD: f64 = 2.0 * std::f64::consts::PI;
/// Largest seed of the random pitch deviations: 2⁵³, so that every seed
/// reads back from the TOML as the same number.
pub const MAX_SEED: i64 = 1 << 53;

/// Random single-pitch deviations of `teeth` teeth with standard deviation
/// `std_m` (m) from `seed` on `stream`, as cumulative deviations: each
/// tooth's single-pitch deviation is drawn from a normal distribution, the
/// draws are made to close around the gear (their mean taken off, since
/// the pitches of a whole revolution add up to one turn), summed tooth by
/// tooth, and the sums taken about their mean (a common offset of every
/// tooth is a thicker or thinner gear, not a pitch error).
fn drawn_pitch_m(teeth: usize, std_m: f64, seed: u64, stream: u64) -> Vec<f64> {
    use rand::SeedableRng as _;
    use rand_distr::Distribution as _;
    let mut out = vec![0.0; teeth];
    if std_m == 0.0 || teeth == 0 {
        return out;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    let Ok(normal) = rand_distr::Normal::new(0.0, std_m) else {
        return out;
    };
    let single: Vec<f64> = (0..teeth).map(|_| normal.sample(&mut rng)).collect();
    let mean = single.iter().sum::<f64>() / teeth as f64;
    let mut sum = 0.0;
    for (o, f) in out.iter_mut().zip(&single) {
        sum += f - mean;
        *o = sum;
    }
    let mean = out.iter().sum::<f64>() / teeth as f64;
    for o in &mut out {
        *o -= mean;
    }
    out
}

/// Default start-up window excluded from peaks (s): the book's 100 steps of
/// 50 µs.
pub const DEFAULT_SETTLE_S: f64 = 0.005;

/// Most slices accepted.
pub const MAX_SLICES: i64 = 1000;
/// Most contact lines accepted.
pub const MAX_CONTACT_LINES: i64 = 16;
/// Most meshes one run may simulate.
pub const MAX_MESHES: i64 = 10_000_000;
/// Fewest time steps per mesh cycle accepted: below this the time step
/// cannot resolve the mesh frequency.
pub const MIN_STEPS_PER_MESH: f64 = 2.0;
/// Most time steps per mesh cycle accepted (a mesh cycle of a billion
/// steps: a frequency near zero, or a step near zero).
pub const MAX_STEPS_PER_MESH: f64 = 1e9;
/// Largest relief, misalignment and static tooth deflection, as a share of
/// the base pitch: beyond it the contact would be off the tooth.
pub const MAX_SHARE_OF_PITCH: f64 = 0.05;
/// Largest backlash, as a share of the base pitch.
pub const MAX_BACKLASH_SHARE_OF_PITCH: f64 = 0.25;
/// Largest static deflection of the shafts and supports under the mean
/// load, `load·(1/Kp + 1/sp + 1/sw + 1/Kw)` (m).
pub const MAX_STATIC_DEFLECTION_M: f64 = 0.1;

/// Reads a config file, applies overrides in order, and checks it.
pub fn load(path: &Path, overrides: &[Override]) -> Result<Design, ConfigError> {
    let text = crate::input::read_text(path, "config file")?;
    parse(&text, &path.display().to_string(), overrides)
}

/// Parses config text (from `origin`, used in messages), applies overrides
/// and checks it.
pub fn parse(text: &str, origin: &str, overrides: &[Override]) -> Result<Design, ConfigError> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ConfigError::Syntax {
            origin: origin.to_string(),
            message: e.to_string().trim().to_string(),
        })?;
    from_table(table, origin, overrides)
}

/// Applies overrides to a parsed table and checks it into a design.
fn from_table(
    mut table: toml::Table,
    origin: &str,
    overrides: &[Override],
) -> Result<Design, ConfigError> {
    for o in overrides {
        o.apply(&mut table)?;
    }
    let file: ConfigFile = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(
        |e: serde_path_to_error::Error<toml::de::Error>| {
            let path = e.path().to_string();
            let inner = e.inner().message().trim().to_string();
            // A value that came from an override is reported as the user typed it.
            if let Some(o) = overrides.iter().rev().find(|o| o.key() == path) {
                return ConfigError::Override {
                    origin: o.origin.clone(),
                    message: inner,
                };
            }
            if let Some(o) = overrides.iter().rev().find(|o| {
                o.path.len() == 2
                    && o.path[0] == path
                    && inner.contains(&format!("`{}`", o.path[1]))
            }) {
                return ConfigError::Override {
                    origin: o.origin.clone(),
                    message: format!("in [{path}]: {inner}"),
                };
            }
            ConfigError::Structure {
                origin: origin.to_string(),
                message: if path == "." || path.is_empty() {
                    inner
                } else {
                    format!("in `{path}`: {inner}")
                },
            }
        },
    )?;
    Design::from_file(&file, origin).map_err(|e| match e {
        // A value that came from an override names the override.
        ConfigError::Value {
            key,
            value,
            allowed,
            origin,
        } => match overrides.iter().rev().find(|o| o.key() == key) {
            Some(o) => ConfigError::Value {
                origin: o.origin.clone(),
                key,
                value,
                allowed,
            },
            None => ConfigError::Value {
                origin,
                key,
                value,
                allowed,
            },
        },
        other => other,
    })
}

/// Serialises a config back to TOML text (the form stored in recordings).
pub fn to_toml(file: &ConfigFile) -> String {
    toml::to_string(file).unwrap_or_else(|e| format!("# config could not be serialised: {e}\n"))
}

/// A number as a person would write it: plain for ordinary magnitudes,
/// scientific for very small or large ones, and no more digits than it
/// takes to read back the same value.
pub fn show(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e6).contains(&a) || !a.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Checks values one by one, naming the origin in errors.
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

    /// A finite value in `[lo, hi]` (`lo` excluded when `open_low`).
    fn range(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
        open_low: bool,
        unit: &str,
    ) -> Result<f64, ConfigError> {
        let low_ok = if open_low { v > lo } else { v >= lo };
        if v.is_finite() && low_ok && v <= hi {
            Ok(v)
        } else {
            let allowed = if open_low {
                format!(
                    "must be a finite number above {} and at most {} {unit}",
                    show(lo),
                    show(hi)
                )
            } else {
                format!(
                    "must be a finite number from {} to {} {unit}",
                    show(lo),
                    show(hi)
                )
            };
            Err(self.err(key, show(v), &allowed))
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
        let stiffness = |name: &str, v: f64| self.range(&k(name), v, 1e2, 1e16, false, "N/m");
        let mass = |name: &str, v: f64| self.range(&k(name), v, 1e-4, 1e5, false, "kg");
        let damping = |name: &str, v: f64| self.range(&k(name), v, 0.0, 1e8, false, "N·s/m");
        Ok(Body {
            lateral_stiffness_n_per_m: stiffness(
                "lateral_stiffness_n_per_m",
                b.lateral_stiffness_n_per_m,
            )?,
            lateral_mass_kg: mass("lateral_mass_kg", b.lateral_mass_kg)?,
            lateral_damping_n_s_per_m: damping(
                "lateral_damping_n_s_per_m",
                b.lateral_damping_n_s_per_m,
            )?,
            torsional_stiffness_n_per_m: stiffness(
                "torsional_stiffness_n_per_m",
                b.torsional_stiffness_n_per_m,
            )?,
            torsional_mass_kg: mass("torsional_mass_kg", b.torsional_mass_kg)?,
            torsional_damping_n_s_per_m: damping(
                "torsional_damping_n_s_per_m",
                b.torsional_damping_n_s_per_m,
            )?,
        })
    }

    /// The tooth counts, both or neither.
    fn teeth(&self, f: &ConfigFile) -> Result<Option<Teeth>, ConfigError> {
        let one = |key: &str, v: i64| -> Result<u32, ConfigError> {
            if (MIN_TEETH..=MAX_TEETH).contains(&v) {
                Ok(v as u32)
            } else {
                Err(self.err(
                    key,
                    v,
                    &format!("must be a whole number from {MIN_TEETH} to {MAX_TEETH}"),
                ))
            }
        };
        match (f.pinion.teeth, f.wheel.teeth) {
            (None, None) => Ok(None),
            (Some(p), Some(w)) => Ok(Some(Teeth {
                pinion: one("pinion.teeth", p)?,
                wheel: one("wheel.teeth", w)?,
            })),
            (Some(p), None) => Err(self.err(
                "pinion.teeth",
                p,
                "needs wheel.teeth too: tooth pairs are numbered on both gears",
            )),
            (None, Some(w)) => Err(self.err(
                "wheel.teeth",
                w,
                "needs pinion.teeth too: tooth pairs are numbered on both gears",
            )),
        }
    }

    /// The tooth errors of a design with `teeth`, against the base pitch
    /// `base_pitch_m` (m): each deviation within the share of a base pitch
    /// that relief and misalignment have, each list one value per tooth.
    fn errors(
        &self,
        e: &ErrorsFile,
        teeth: Teeth,
        base_pitch_m: f64,
    ) -> Result<ToothErrors, ConfigError> {
        let share = MAX_SHARE_OF_PITCH * base_pitch_m;
        let of_pitch = format!("m ({MAX_SHARE_OF_PITCH} of the base pitch of {base_pitch_m} m)");
        let list = |key: &str, v: &Option<Vec<f64>>, n: u32| -> Result<Vec<f64>, ConfigError> {
            let Some(v) = v else {
                return Ok(vec![0.0; n as usize]);
            };
            if v.len() != n as usize {
                return Err(self.err(
                    key,
                    format!("a list of {}", v.len()),
                    &format!("must have one value per tooth: {n} values"),
                ));
            }
            for (i, &x) in v.iter().enumerate() {
                self.range(
                    &format!("{key}[{}]", i + 1),
                    x,
                    -share,
                    share,
                    false,
                    &of_pitch,
                )?;
            }
            Ok(v.clone())
        };
        let mut pinion_pitch_m = list("errors.pinion_pitch_m", &e.pinion_pitch_m, teeth.pinion)?;
        let mut wheel_pitch_m = list("errors.wheel_pitch_m", &e.wheel_pitch_m, teeth.wheel)?;
        let amplitude = |key: &str, v: Option<f64>| match v {
            None => Ok(0.0),
            Some(x) => self.range(key, x, 0.0, share, false, &of_pitch),
        };
        let phase = |key: &str, v: Option<f64>| match v {
            None => Ok(0.0),
            Some(x) => self.range(key, x, -MAX_PHASE_RAD, MAX_PHASE_RAD, false, "rad"),
        };
        let std_limit = share / 4.0;
        let std_unit = format!(
            "m (a quarter of {MAX_SHARE_OF_PITCH} of the base pitch, so that four standard deviations stay within it)"
        );
        let std = |key: &str, v: Option<f64>| match v {
            None => Ok(0.0),
            Some(x) => self.range(key, x, 0.0, std_limit, false, &std_unit),
        };
        let seed = match e.seed {
            None => 0,
            Some(s) if (0..=MAX_SEED).contains(&s) => s as u64,
            Some(s) => {
                return Err(self.err(
                    "errors.seed",
                    s,
                    &format!("must be a whole number from 0 to {MAX_SEED}"),
                ))
            }
        };
        let pinion_std = std("errors.pinion_pitch_std_m", e.pinion_pitch_std_m)?;
        let wheel_std = std("errors.wheel_pitch_std_m", e.wheel_pitch_std_m)?;
        for (out, drawn) in [
            (
                &mut pinion_pitch_m,
                drawn_pitch_m(teeth.pinion as usize, pinion_std, seed, 1),
            ),
            (
                &mut wheel_pitch_m,
                drawn_pitch_m(teeth.wheel as usize, wheel_std, seed, 2),
            ),
        ] {
            for (o, d) in out.iter_mut().zip(drawn) {
                *o += d;
            }
        }
        Ok(ToothErrors {
            pinion_pitch_m,
            wheel_pitch_m,
            pinion_runout: (
                amplitude("errors.pinion_runout_m", e.pinion_runout_m)?,
                phase("errors.pinion_runout_phase_rad", e.pinion_runout_phase_rad)?,
            ),
            wheel_runout: (
                amplitude("errors.wheel_runout_m", e.wheel_runout_m)?,
                phase("errors.wheel_runout_phase_rad", e.wheel_runout_phase_rad)?,
            ),
        })
    }

    fn mesh(&self, m: &MeshFile) -> Result<Mesh, ConfigError> {
        let face_width_m =
            self.range("mesh.face_width_m", m.face_width_m, 1e-4, 2.0, false, "m")?;
        let base_pitch_m =
            self.range("mesh.base_pitch_m", m.base_pitch_m, 1e-4, 1.0, false, "m")?;
        let slices = self.count("mesh.slices", m.slices, MAX_SLICES)?;
        let contact_lines = self.count("mesh.contact_lines", m.contact_lines, MAX_CONTACT_LINES)?;
        let tan_base_helix = self.range(
            "mesh.tan_base_helix",
            m.tan_base_helix,
            -3.0,
            3.0,
            false,
            "(a base helix angle within ±71.6°)",
        )?;
        let tooth_stiffness_n_per_m2 = self.range(
            "mesh.tooth_stiffness_n_per_m2",
            m.tooth_stiffness_n_per_m2,
            1e7,
            1e13,
            false,
            "N/m per m of contact line",
        )?;
        let tooth_damping_n_s_per_m2 = self.range(
            "mesh.tooth_damping_n_s_per_m2",
            m.tooth_damping_n_s_per_m2,
            0.0,
            1e9,
            false,
            "N·s/m per m of contact line",
        )?;
        let pitch_share = MAX_SHARE_OF_PITCH * base_pitch_m;
        let of_pitch = format!(
            "m ({} of the base pitch of {base_pitch_m} m)",
            MAX_SHARE_OF_PITCH
        );
        let misalignment_m = self.range(
            "mesh.misalignment_m",
            m.misalignment_m,
            -pitch_share,
            pitch_share,
            false,
            &of_pitch,
        )?;
        let tip_relief_m = self.range(
            "mesh.tip_relief_m",
            m.tip_relief_m,
            0.0,
            pitch_share,
            false,
            &of_pitch,
        )?;
        let relief_start_fraction = {
            let v = m.relief_start_fraction;
            if v.is_finite() && (0.0..0.5).contains(&v) {
                v
            } else {
                return Err(self.err(
                    "mesh.relief_start_fraction",
                    show(v),
                    "must be at least 0 and below 0.5 (fraction of a base pitch from the pitch point)",
                ));
            }
        };
        let backlash_m = match m.backlash_m {
            None => None,
            Some(b) => Some(self.range(
                "mesh.backlash_m",
                b,
                0.0,
                MAX_BACKLASH_SHARE_OF_PITCH * base_pitch_m,
                true,
                &format!(
                    "m ({} of the base pitch of {base_pitch_m} m); leave the key out for no back flank",
                    MAX_BACKLASH_SHARE_OF_PITCH
                ),
            )?),
        };
        Ok(Mesh {
            face_width_m,
            base_pitch_m,
            slices,
            contact_lines,
            tan_base_helix,
            tooth_stiffness_n_per_m2,
            tooth_damping_n_s_per_m2,
            misalignment_m,
            tip_relief_m,
            relief_start_fraction,
            backlash_m,
        })
    }
}

/// Checks that a time step of `time_step_s` (s) resolves a mesh frequency
/// of `frequency_hz` (Hz) and that a mesh cycle is not absurdly long:
/// between [`MIN_STEPS_PER_MESH`] and [`MAX_STEPS_PER_MESH`] steps per
/// mesh. `origin` names where the frequency came from.
pub fn check_resolvable(
    origin: &str,
    frequency_hz: f64,
    time_step_s: f64,
) -> Result<(), ConfigError> {
    let c = Checker { origin };
    if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
        return Err(c.err(
            "run.mesh_frequency_hz",
            show(frequency_hz),
            "must be a positive finite frequency (Hz)",
        ));
    }
    let steps_per_mesh = 1.0 / (frequency_hz * time_step_s);
    if steps_per_mesh.is_nan() || steps_per_mesh < MIN_STEPS_PER_MESH {
        return Err(c.err(
            "run.mesh_frequency_hz",
            show(frequency_hz),
            &format!(
                "the time step of {} s cannot resolve it: at least {MIN_STEPS_PER_MESH} steps per mesh are needed, so the frequency must be at most {} Hz (or make run.time_step_s smaller)",
                show(time_step_s),
                show(1.0 / (MIN_STEPS_PER_MESH * time_step_s))
            ),
        ));
    }
    if steps_per_mesh > MAX_STEPS_PER_MESH {
        return Err(c.err(
            "run.mesh_frequency_hz",
            show(frequency_hz),
            &format!(
                "one mesh cycle would take {steps_per_mesh:.3e} steps of {} s; at most {MAX_STEPS_PER_MESH:e} are allowed, so the frequency must be at least {:.3e} Hz",
                show(time_step_s),
                1.0 / (MAX_STEPS_PER_MESH * time_step_s)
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
            || f.name.len() > 100
            || !f
                .name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_' || ch == '.')
            || f.name.starts_with('.')
        {
            return Err(c.err(
                "name",
                format!("{:?}", f.name),
                "must be 1 to 100 letters, digits, '-', '_' and '.', not starting with '.' (it names recording files)",
            ));
        }
        let pinion = c.body("pinion", &f.pinion)?;
        let wheel = c.body("wheel", &f.wheel)?;
        let mesh = c.mesh(&f.mesh)?;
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
        let meshes = if (1..=MAX_MESHES).contains(&r.meshes) {
            r.meshes as u32
        } else {
            return Err(c.err(
                "run.meshes",
                r.meshes,
                &format!("must be a whole number from 1 to {MAX_MESHES}"),
            ));
        };
        let mean_load_n = c.range("run.mean_load_n", r.mean_load_n, 0.0, 1e9, true, "N")?;
        let mesh_frequency_hz = c.range(
            "run.mesh_frequency_hz",
            r.mesh_frequency_hz,
            0.0,
            1e9,
            true,
            "Hz",
        )?;
        let time_step_s = c.range("run.time_step_s", r.time_step_s, 1e-10, 1e-2, false, "s")?;
        let settle_s = c.range(
            "run.settle_s",
            r.settle_s.unwrap_or(DEFAULT_SETTLE_S),
            0.0,
            1e6,
            false,
            "s",
        )?;
        check_resolvable(origin, mesh_frequency_hz, time_step_s)?;
        // The mean load against the pair's compliance: the teeth and the
        // shafts may not deflect beyond the geometry the model describes.
        let tooth_deflection_m = mean_load_n / (mesh.tooth_stiffness_n_per_m2 * mesh.face_width_m);
        if tooth_deflection_m > MAX_SHARE_OF_PITCH * mesh.base_pitch_m {
            return Err(c.err(
                "run.mean_load_n",
                show(mean_load_n),
                &format!(
                    "it would deflect the teeth by {tooth_deflection_m:.3e} m (load / (mesh.tooth_stiffness_n_per_m2 × mesh.face_width_m)); at most {} of the base pitch, {:.3e} m, so the load must be at most {:.3e} N",
                    MAX_SHARE_OF_PITCH,
                    MAX_SHARE_OF_PITCH * mesh.base_pitch_m,
                    MAX_SHARE_OF_PITCH * mesh.base_pitch_m * mesh.tooth_stiffness_n_per_m2 * mesh.face_width_m
                ),
            ));
        }
        let compliance_m_per_n = 1.0 / pinion.torsional_stiffness_n_per_m
            + 1.0 / pinion.lateral_stiffness_n_per_m
            + 1.0 / wheel.lateral_stiffness_n_per_m
            + 1.0 / wheel.torsional_stiffness_n_per_m;
        let static_deflection_m = mean_load_n * compliance_m_per_n;
        if static_deflection_m > MAX_STATIC_DEFLECTION_M {
            return Err(c.err(
                "run.mean_load_n",
                show(mean_load_n),
                &format!(
                    "it would deflect the shafts and supports by {static_deflection_m:.3e} m in all (load × the sum of 1/stiffness of both supports and both shafts); at most {MAX_STATIC_DEFLECTION_M} m, so the load must be at most {:.3e} N",
                    MAX_STATIC_DEFLECTION_M / compliance_m_per_n
                ),
            ));
        }
        let run = Run {
            mean_load_n,
            mesh_frequency_hz,
            time_step_s,
            meshes,
            phase,
            settle_s,
        };
        let teeth = c.teeth(f)?;
        let errors = match (&f.errors, teeth) {
            (None, _) => None,
            (Some(_), None) => {
                return Err(c.err(
                    "errors",
                    "[errors]",
                    "needs the tooth counts: give [pinion] teeth and [wheel] teeth",
                ))
            }
            (Some(e), Some(t)) => Some(c.errors(e, t, mesh.base_pitch_m)?),
        };
        let design = Design {
            file: f.clone(),
            origin: origin.to_string(),
            pinion,
            wheel,
            mesh,
            run,
            teeth,
            errors,
        };
        let steps = design.total_steps();
        if design.settle_steps() >= steps {
            return Err(c.err(
                "run.settle_s",
                show(run.settle_s),
                &format!(
                    "must be shorter than the run ({} s = {} meshes); add meshes or shorten the settling time",
                    steps as f64 * run.time_step_s,
                    run.meshes
                ),
            ));
        }
        Ok(design)
    }

    /// The same design at another load (N) and mesh frequency (Hz),
    /// checked as a file with those values would be.
    pub fn with(&self, mean_load_n: f64, mesh_frequency_hz: f64) -> Result<Design, ConfigError> {
        let mut f = self.file.clone();
        f.run.mean_load_n = mean_load_n;
        f.run.mesh_frequency_hz = mesh_frequency_hz;
        Design::from_file(&f, &self.origin)
    }

    /// The same design with another settling time (s), checked.
    pub fn with_settle_s(&self, settle_s: f64) -> Result<Design, ConfigError> {
        let mut f = self.file.clone();
        f.run.settle_s = Some(settle_s);
        Design::from_file(&f, &self.origin)
    }

    /// The same design with another time step (s), checked.
    pub fn with_time_step_s(&self, time_step_s: f64) -> Result<Design, ConfigError> {
        let mut f = self.file.clone();
        f.run.time_step_s = time_step_s;
        Design::from_file(&f, &self.origin)
    }

    /// The same design with overrides applied, checked exactly as `--set`
    /// on the command line is.
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Design, ConfigError> {
        let table = match toml::Value::try_from(&self.file) {
            Ok(toml::Value::Table(t)) => t,
            _ => {
                return Err(ConfigError::Structure {
                    origin: self.origin.clone(),
                    message: "the design could not be turned back into a table".to_string(),
                })
            }
        };
        from_table(table, &self.origin, overrides)
    }

    /// Variant name.
    pub fn name(&self) -> &str {
        &self.file.name
    }
    /// What the variant shows.
    pub fn description(&self) -> &str {
        &self.file.description
    }
    /// Pinion parameters.
    pub fn pinion(&self) -> &Body {
        &self.pinion
    }
    /// Wheel parameters.
    pub fn wheel(&self) -> &Body {
        &self.wheel
    }
    /// Mesh parameters.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    /// Run settings.
    pub fn run(&self) -> &Run {
        &self.run
    }
    /// The tooth counts, when the design numbers its teeth.
    pub fn teeth(&self) -> Option<Teeth> {
        self.teeth
    }
    /// The tooth errors, when the design has an `[errors]` section.
    pub fn errors(&self) -> Option<&ToothErrors> {
        self.errors.as_ref()
    }
    /// The file form the design was checked from (after overrides).
    pub fn file(&self) -> &ConfigFile {
        &self.file
    }
    /// Where the design came from (a file name), for messages.
    pub fn origin(&self) -> &str {
        &self.origin
    }
    /// The config as TOML text (the form stored in recordings).
    pub fn config_toml(&self) -> String {
        to_toml(&self.file)
    }
    /// Every numeric key, flattened (see [`numeric_values`]).
    pub fn numeric_values(&self) -> Vec<(String, f64)> {
        numeric_values(&self.file)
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

    /// Slices times contact lines: the values of one interference array.
    pub fn values_per_instant(&self) -> usize {
        self.mesh.slices * self.mesh.contact_lines
    }

    /// The work of one run of this design, before it starts.
    pub fn work(&self) -> Work {
        Work::of_steps(self.total_steps(), self.values_per_instant())
    }

    /// Recording base name: `<variant>-<load>N-<frequency>Hz`.
    pub fn recording_stem(&self) -> String {
        format!(
            "{}-{}N-{}Hz",
            self.name(),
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

impl From<crate::input::InputError> for ConfigError {
    fn from(e: crate::input::InputError) -> ConfigError {
        ConfigError::Read(e)
    }
}
