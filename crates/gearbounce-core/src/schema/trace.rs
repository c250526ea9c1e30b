//! One row of the per-step trace: every scalar the recorders write, all
//! evaluated at the same instant, with the entity (topic) name, label,
//! colour and unit of each.

use serde::{Deserialize, Serialize};

use crate::sim::Sample;

/// One scalar trace of every recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarTrace {
    /// `.rrd` entity path and MCAP topic; the unit is in the name.
    pub path: &'static str,
    /// Series name shown in plots and legends, with the unit.
    pub label: &'static str,
    /// Plot colour (RGB).
    pub rgb: [u8; 3],
    /// Factor from the SI value to the unit in the name (1e6 for µm).
    pub per_si: f64,
}

const fn trace(path: &'static str, label: &'static str, rgb: [u8; 3], per_si: f64) -> ScalarTrace {
    ScalarTrace {
        path,
        label,
        rgb,
        per_si,
    }
}

/// The scalar traces every recording carries, in this order.
pub const SCALAR_TRACES: [ScalarTrace; 8] = [
    trace(
        "/mesh/contact_force_n",
        "contact force (N)",
        [220, 50, 47],
        1.0,
    ),
    trace(
        "/mesh/pitch_interference_um",
        "pitch-point interference (µm)",
        [38, 139, 210],
        1e6,
    ),
    trace(
        "/mesh/relative_velocity_mm_per_s",
        "relative velocity (mm/s)",
        [133, 153, 0],
        1e3,
    ),
    trace(
        "/pinion/lateral_um",
        "pinion lateral (µm)",
        [203, 75, 22],
        1e6,
    ),
    trace(
        "/wheel/lateral_um",
        "wheel lateral (µm)",
        [108, 113, 196],
        1e6,
    ),
    trace(
        "/pinion/torsion_um",
        "pinion torsion × base radius (µm)",
        [181, 137, 0],
        1e6,
    ),
    trace(
        "/wheel/torsion_um",
        "wheel torsion × base radius (µm)",
        [42, 161, 152],
        1e6,
    ),
    trace(
        "/pinion/bearing_force_n",
        "pinion bearing force (N)",
        [211, 54, 130],
        1.0,
    ),
];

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
    /// Back-flank contact force (N; 0 without backlash or out of contact).
    pub back_contact_force_n: f64,
    /// Back-flank slices in contact.
    pub back_slices_in_contact: u32,
    /// Pinion tooth of the pair nearest the pitch point (0 when the design
    /// does not number its teeth).
    pub pinion_tooth: u32,
    /// Wheel tooth of the pair nearest the pitch point (0 likewise).
    pub wheel_tooth: u32,
    /// Mesh frequency at this instant (Hz).
    pub mesh_frequency_hz: f64,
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

/// Columns the trace CSV adds after [`CSV_COLUMNS`] for a design with
/// backlash (a design without keeps the twelve columns it always had).
pub const CSV_BACK_COLUMNS: [&str; 2] = ["back_contact_force_n", "back_slices_in_contact"];

/// Columns the trace CSV adds next for a design that numbers its teeth:
/// the pair nearest the pitch point.
pub const CSV_TEETH_COLUMNS: [&str; 2] = ["pinion_tooth", "wheel_tooth"];

/// The column a run-up's trace CSV adds next: the mesh frequency.
pub const CSV_RAMP_COLUMN: &str = "mesh_frequency_hz";

/// The columns a run-up's trace CSV adds after [`CSV_RAMP_COLUMN`] when
/// the teeth are numbered: each shaft's speed.
pub const CSV_SPEED_COLUMNS: [&str; 2] = ["pinion_speed_rpm", "wheel_speed_rpm"];

/// Which optional column groups a trace CSV has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CsvColumns {
    /// The back-flank columns.
    pub back: bool,
    /// The tooth numbers of the pitch line's pair.
    pub teeth: bool,
    /// The mesh frequency (and, with teeth, the shaft speeds) of a ramp.
    pub ramp: bool,
}

impl CsvColumns {
    /// Every column name, in order.
    pub fn names(self) -> Vec<&'static str> {
        let mut out: Vec<&'static str> = CSV_COLUMNS.to_vec();
        if self.back {
            out.extend(CSV_BACK_COLUMNS);
        }
        if self.teeth {
            out.extend(CSV_TEETH_COLUMNS);
        }
        if self.ramp {
            out.push(CSV_RAMP_COLUMN);
            if self.teeth {
                out.extend(CSV_SPEED_COLUMNS);
            }
        }
        out
    }

    /// The header line (without its newline).
    pub fn header(self) -> String {
        self.names().join(",")
    }

    /// The groups of a header line, if it is one this build writes.
    pub fn of_header(header: &str) -> Option<CsvColumns> {
        let header = header.trim();
        [false, true]
            .into_iter()
            .flat_map(|back| {
                [false, true].into_iter().flat_map(move |teeth| {
                    [false, true]
                        .into_iter()
                        .map(move |ramp| CsvColumns { back, teeth, ramp })
                })
            })
            .find(|c| c.header() == header)
    }
}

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
            back_contact_force_n: s.back_contact.force_n,
            back_slices_in_contact: s.back_contact.slices_in_contact,
            pinion_tooth: s.tooth_pair.map_or(0, |p| p.pinion),
            wheel_tooth: s.tooth_pair.map_or(0, |p| p.wheel),
            mesh_frequency_hz: s.mesh_frequency_hz,
        }
    }
}

impl TraceRow {
    /// The scalar traces in SI units, in [`SCALAR_TRACES`] order.
    pub fn scalars_si(&self) -> [f64; 8] {
        [
            self.contact_force_n,
            self.pitch_interference_m,
            self.relative_velocity_m_per_s,
            self.pinion_lateral_m,
            self.wheel_lateral_m,
            self.pinion_torsion_m,
            self.wheel_torsion_m,
            self.pinion_bearing_force_n,
        ]
    }

    /// The scalar traces in the units their names carry (N, µm, mm/s).
    pub fn scalars_in_trace_units(&self) -> [f64; 8] {
        let mut v = self.scalars_si();
        for (x, trace) in v.iter_mut().zip(SCALAR_TRACES) {
            *x *= trace.per_si;
        }
        v
    }

    /// Sets trace `k` ([`SCALAR_TRACES`] order) from a value in its unit.
    pub fn set_scalar_in_trace_units(&mut self, k: usize, value: f64) {
        let si = value / SCALAR_TRACES[k].per_si;
        match k {
            0 => self.contact_force_n = si,
            1 => self.pitch_interference_m = si,
            2 => self.relative_velocity_m_per_s = si,
            3 => self.pinion_lateral_m = si,
            4 => self.wheel_lateral_m = si,
            5 => self.pinion_torsion_m = si,
            6 => self.wheel_torsion_m = si,
            _ => self.pinion_bearing_force_n = si,
        }
    }
}

/// The signed local interference in the recordings' unit, µm as f32, from
/// the simulation's metres.
pub fn interference_um(interference_m: &[f64]) -> impl Iterator<Item = f32> + '_ {
    interference_m.iter().map(|&d| (d * 1e6) as f32)
}

/// Whether each contact line has a slice in contact, from the signed local
/// interference (line-major, `slices` per line).
pub fn lines_in_contact(interference_m: &[f64], slices: usize) -> impl Iterator<Item = bool> + '_ {
    interference_m
        .chunks(slices)
        .map(|line| line.iter().any(|&d| d > 0.0))
}
