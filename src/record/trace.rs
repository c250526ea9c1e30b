//! One row of the per-step trace: every scalar the recorders write, all
//! evaluated at the same instant.

use serde::{Deserialize, Serialize};

use crate::sim::Sample;

/// The scalar state of the pair at instant `step` (time `step·dt`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TraceRow {
    /// Instant number (0 is the initial state).
    pub step: u64,
    /// Simulation time (s).
    pub time_s: f64,
    /// Total contact force (N).
    pub contact_force_n: f64,
    /// Interference at the pitch point (m).
    pub pitch_interference_m: f64,
    /// Relative velocity at the mesh (m/s, positive closing).
    pub relative_velocity_m_per_s: f64,
    /// Pinion lateral displacement (m).
    pub pinion_lateral_m: f64,
    /// Wheel lateral displacement (m).
    pub wheel_lateral_m: f64,
    /// Pinion rotation × base radius (m).
    pub pinion_torsion_m: f64,
    /// Wheel rotation × base radius (m).
    pub wheel_torsion_m: f64,
    /// Force carried by the pinion bearings (N).
    pub pinion_bearing_force_n: f64,
    /// Slices in contact.
    pub slices_in_contact: u32,
    /// Shift of the contact lines along the path of contact (m).
    pub mesh_shift_m: f64,
}

/// Column names of the trace CSV, in order.
pub const CSV_COLUMNS: [&str; 12] = [
    "step",
    "time_s",
    "contact_force_n",
    "pitch_interference_m",
    "relative_velocity_m_per_s",
    "pinion_lateral_m",
    "wheel_lateral_m",
    "pinion_torsion_m",
    "wheel_torsion_m",
    "pinion_bearing_force_n",
    "slices_in_contact",
    "mesh_shift_m",
];

impl TraceRow {
    /// The row for one observed instant.
    pub fn from_sample(s: &Sample<'_>) -> TraceRow {
        TraceRow {
            step: s.index,
            time_s: s.time_s,
            contact_force_n: s.contact.force_n,
            pitch_interference_m: s.pitch_interference_m,
            relative_velocity_m_per_s: s.relative_velocity_m_per_s,
            pinion_lateral_m: s.state.pinion_lateral_m,
            wheel_lateral_m: s.state.wheel_lateral_m,
            pinion_torsion_m: s.state.pinion_torsion_m,
            wheel_torsion_m: s.state.wheel_torsion_m,
            pinion_bearing_force_n: s.pinion_bearing_force_n,
            slices_in_contact: s.contact.slices_in_contact,
            mesh_shift_m: s.mesh_shift_m,
        }
    }
}
