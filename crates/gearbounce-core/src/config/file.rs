//! The TOML file as written by a user: one struct per table, every key
//! documented with its unit. Unknown keys are rejected. These structs only
//! mirror the file; [`crate::config::Design`] is the checked form the
//! simulator uses.

use serde::{Deserialize, Serialize};

/// A whole design-variant file (`configs/*.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    /// Short name of the design variant, used in recording file names.
    pub name: String,
    /// What this variant is and what it shows.
    pub description: String,
    /// The pinion (driving gear) and its supports.
    pub pinion: BodyFile,
    /// The wheel (driven gear) and its supports.
    pub wheel: BodyFile,
    /// Tooth contact geometry and stiffness.
    pub mesh: MeshFile,
    /// Operating point and time stepping.
    pub run: RunFile,
    /// Tooth errors (pitch deviations, runout) along the line of action.
    /// Optional; absent means ideal teeth, as in the book's model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub errors: Option<ErrorsFile>,
}

/// One gear: lateral support and torsional system, all along the line of
/// action. Torsional values are referred to the base radius (`I/r²` in kg,
/// `K/r²` in N/m, `q/r²` in N·s/m), as in the book.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyFile {
    /// Bearing support stiffness along the line of action (N/m).
    pub lateral_stiffness_n_per_m: f64,
    /// Mass moving laterally with the gear (kg).
    pub lateral_mass_kg: f64,
    /// Bearing support damping (N·s/m).
    pub lateral_damping_n_s_per_m: f64,
    /// Shaft torsional stiffness referred to the base radius, `K/r²` (N/m).
    pub torsional_stiffness_n_per_m: f64,
    /// Rotary inertia referred to the base radius, `I/r²` (kg).
    pub torsional_mass_kg: f64,
    /// Torsional damping referred to the base radius, `q/r²` (N·s/m).
    pub torsional_damping_n_s_per_m: f64,
    /// Number of teeth. Optional (both gears or neither); with them every
    /// contact line belongs to a numbered pair of teeth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub teeth: Option<i64>,
}

/// The helical mesh cut into slices on several contact lines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshFile {
    /// Face width of the mesh (m).
    pub face_width_m: f64,
    /// Base pitch: distance between successive contact lines along the path
    /// of contact (m).
    pub base_pitch_m: f64,
    /// Number of slices across the face width (book: 21).
    pub slices: i64,
    /// Number of contact lines modelled, one base pitch apart (book: 4).
    pub contact_lines: i64,
    /// Tangent of the base helix angle (0 for spur gears; book: 0.18).
    pub tan_base_helix: f64,
    /// Tooth contact stiffness per metre of contact line (N/m per m, N/m²).
    pub tooth_stiffness_n_per_m2: f64,
    /// Contact damping per metre of contact line, acting only where the
    /// teeth touch (N·s/m per m).
    pub tooth_damping_n_s_per_m2: f64,
    /// Misalignment across the face width (m).
    pub misalignment_m: f64,
    /// Linear tip relief at half a base pitch from the pitch point (m).
    pub tip_relief_m: f64,
    /// Where the relief starts, as a fraction of a base pitch from the pitch
    /// point (book: 0.2; must be below 0.5).
    pub relief_start_fraction: f64,
    /// Normal backlash along the line of action (m): when the teeth
    /// separate by more than this the back flanks touch. Optional; absent
    /// means no back flank, as in the book's model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_m: Option<f64>,
}

/// Operating point and integration settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunFile {
    /// Mean transmitted load along the line of action: input torque over
    /// pinion base radius (N).
    pub mean_load_n: f64,
    /// Tooth mesh frequency (Hz).
    pub mesh_frequency_hz: f64,
    /// Integration time step (s; book: 5e-5).
    pub time_step_s: f64,
    /// Number of tooth meshes to simulate (book: 20).
    pub meshes: i64,
    /// `"book"`: whole steps per mesh, `round(1/(f·dt))`, as printed;
    /// `"exact"`: mesh position follows `f·t`.
    pub phase: String,
    /// Start-up time excluded from peak force and bearing-force figures
    /// (s; default 0.005, the book's 100 steps of 50 µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_s: Option<f64>,
}

/// Tooth errors, every value along the line of action in metres; positive
/// is more interference (a tooth ahead of its place, a centre moved towards
/// the mesh). Every key is optional.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorsFile {
    /// Cumulative pitch deviation of each pinion tooth, tooth 1 first (m):
    /// one value per tooth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_pitch_m: Option<Vec<f64>>,
    /// Cumulative pitch deviation of each wheel tooth, tooth 1 first (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_pitch_m: Option<Vec<f64>>,
    /// Pinion runout (eccentricity): amplitude of its once-per-revolution
    /// displacement along the line of action (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_runout_m: Option<f64>,
    /// Phase of the pinion runout at the start of the run (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_runout_phase_rad: Option<f64>,
    /// Wheel runout amplitude (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_runout_m: Option<f64>,
    /// Phase of the wheel runout at the start of the run (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_runout_phase_rad: Option<f64>,
    /// Standard deviation of random single-pitch deviations of the pinion
    /// (m), drawn from `seed` and added to `pinion_pitch_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_pitch_std_m: Option<f64>,
    /// Standard deviation of random single-pitch deviations of the wheel (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_pitch_std_m: Option<f64>,
    /// Seed of the random pitch deviations (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<i64>,
}
