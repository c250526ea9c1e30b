//! Run-ups and coast-downs: the mesh frequency ramped linearly from one
//! frequency to another over a time, the mesh position the integral of the
//! frequency (exact phase), from the book's static start.
//!
//! What the ramp assumes about the drive: the speed is imposed (the ramp
//! is kinematic) and the mean load is the design's throughout, as on a rig
//! whose loading machine holds the torque while its drive sets the speed.
//! The torque that accelerates the pair's own inertias is left out; its
//! size along the line of action, `(I/r²)·dv/dt` with `v = f·p_b` the speed
//! of the base circle, is [`Runup::inertia_force_n`], to be set against the
//! mean load (the book pair, 400 to 1400 Hz in 8 s: 199 N on the wheel's
//! 90 kg, 7 % of 3 kN).

use crate::config::{check_resolvable, ConfigError, Design, Override, Work};
use crate::sim::Simulation;

/// Why a run-up cannot be run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunupError {
    /// A frequency or the length is out of range.
    #[error("{option} {value}: {allowed}")]
    Value {
        /// The option as typed (`--seconds`).
        option: String,
        /// The value.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The design at the starting frequency is refused.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// Longest ramp accepted (s of simulated time).
pub const MAX_SECONDS: f64 = 1e5;

/// A checked run-up or coast-down of a design.
#[derive(Debug, Clone)]
pub struct Runup {
    /// The design at the starting frequency, in exact phase.
    design: Design,
    /// Starting mesh frequency (Hz).
    from_hz: f64,
    /// Final mesh frequency (Hz).
    to_hz: f64,
    /// Length of the ramp (s).
    seconds: f64,
    /// Integration steps of the ramp.
    steps: u64,
}

impl Runup {
    /// A ramp of `design`'s mesh frequency from `from_hz` to `to_hz` (Hz)
    /// over `seconds` (s): both frequencies resolvable by the design's time
    /// step, the length positive and at most [`MAX_SECONDS`].
    pub fn new(
        design: &Design,
        from_hz: f64,
        to_hz: f64,
        seconds: f64,
    ) -> Result<Runup, RunupError> {
        let dt = design.run().time_step_s();
        let bad = |option: &str, value: f64, allowed: &str| RunupError::Value {
            option: option.to_string(),
            value: crate::config::show(value),
            allowed: allowed.to_string(),
        };
        if !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_SECONDS) {
            return Err(bad(
                "--seconds",
                seconds,
                &format!("must be a length above 0 and at most {MAX_SECONDS} s"),
            ));
        }
        check_resolvable("--from", from_hz, dt)?;
        check_resolvable("--to", to_hz, dt)?;
        let steps = (seconds / dt).round();
        if steps < 1.0 {
            return Err(bad(
                "--seconds",
                seconds,
                &format!("is shorter than one time step of {} s", dt),
            ));
        }
        let at_start = design.with_overrides(&[
            Override::option(
                "--from",
                &crate::config::show(from_hz),
                "run.mesh_frequency_hz",
            )?,
            "run.phase=exact".parse()?,
        ])?;
        Ok(Runup {
            design: at_start,
            from_hz,
            to_hz,
            seconds,
            steps: steps as u64,
        })
    }

    /// The design at the starting frequency, in exact phase.
    pub fn design(&self) -> &Design {
        &self.design
    }

    /// Starting mesh frequency (Hz).
    pub fn from_hz(&self) -> f64 {
        self.from_hz
    }

    /// Final mesh frequency (Hz).
    pub fn to_hz(&self) -> f64 {
        self.to_hz
    }

    /// Length of the ramp (s).
    pub fn seconds(&self) -> f64 {
        self.seconds
    }

    /// Integration steps of the ramp.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The simulation of the ramp.
    pub fn simulation(&self) -> Simulation {
        Simulation::ramp(&self.design, self.to_hz, self.steps)
    }

    /// The work of the ramp, before it starts.
    pub fn work(&self) -> Work {
        Work::of_steps(self.steps, self.design.values_per_instant())
    }

    /// The force along the line of action (N) it would take to accelerate
    /// the heavier rotating inertia of the pair (`I/r²`, kg) at the ramp's
    /// rate, `(I/r²)·p_b·df/dt`: what the kinematic ramp leaves out.
    pub fn inertia_force_n(&self) -> f64 {
        let inertia_kg = self
            .design
            .pinion()
            .torsional_mass_kg()
            .max(self.design.wheel().torsional_mass_kg());
        inertia_kg * self.design.mesh().base_pitch_m() * (self.to_hz - self.from_hz).abs()
            / self.seconds
    }
}
