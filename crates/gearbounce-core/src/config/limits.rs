//! Work is bounded before it starts: every command estimates the time
//! steps, the slice evaluations (steps × slices × lines, what the time goes
//! into) and the bytes it will write, from the design and the command line
//! alone, and refuses, with the figure and the limit, what exceeds its
//! [`Limits`]. The options `--max-steps`, `--max-slice-steps` and
//! `--max-output-bytes` raise them.

/// The most one command may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Most integration steps, over every run and point of the command.
    pub max_steps: u64,
    /// Most slice evaluations (steps × slices × lines): about a minute of
    /// one core at the default.
    pub max_slice_steps: u64,
    /// Most bytes written to disk, as estimated before starting.
    pub max_output_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_steps: 2_000_000_000,
            max_slice_steps: 200_000_000_000,
            max_output_bytes: 4 << 30,
        }
    }
}

/// An upper bound on what a command will do.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Work {
    /// Integration steps.
    pub steps: u64,
    /// Slice evaluations: steps × slices × lines.
    pub slice_steps: u64,
    /// Bytes written (estimated).
    pub output_bytes: u64,
}

impl Work {
    /// `steps` steps of a design with `values` slices × lines, writing
    /// nothing.
    pub fn of_steps(steps: u64, values: usize) -> Work {
        Work {
            steps,
            slice_steps: steps.saturating_mul(values as u64),
            output_bytes: 0,
        }
    }

    /// This work `n` times over.
    pub fn times(self, n: u64) -> Work {
        Work {
            steps: self.steps.saturating_mul(n),
            slice_steps: self.slice_steps.saturating_mul(n),
            output_bytes: self.output_bytes.saturating_mul(n),
        }
    }

    /// This work and `other`'s.
    pub fn plus(self, other: Work) -> Work {
        Work {
            steps: self.steps.saturating_add(other.steps),
            slice_steps: self.slice_steps.saturating_add(other.slice_steps),
            output_bytes: self.output_bytes.saturating_add(other.output_bytes),
        }
    }

    /// This work, writing `bytes` more.
    pub fn writing(self, bytes: u64) -> Work {
        Work {
            output_bytes: self.output_bytes.saturating_add(bytes),
            ..self
        }
    }
}

/// A command that would do more than its limits allow.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LimitError {
    /// Too many time steps.
    #[error("{what} would take up to {steps:.3e} time steps, more than the limit of {limit:.3e}; raise it with --max-steps N, or ask for less (fewer meshes or points, a larger time step)")]
    Steps {
        /// What was asked for, in the user's terms.
        what: String,
        /// The estimate.
        steps: f64,
        /// The limit.
        limit: f64,
    },
    /// Too many slice evaluations.
    #[error("{what} would take up to {slice_steps:.3e} slice evaluations (time steps × slices × lines), more than the limit of {limit:.3e} (about a minute of one core); raise it with --max-slice-steps N, or ask for less")]
    SliceSteps {
        /// What was asked for.
        what: String,
        /// The estimate.
        slice_steps: f64,
        /// The limit.
        limit: f64,
    },
    /// Too many bytes to write.
    #[error("{what} would write about {bytes:.3e} bytes, more than the limit of {limit:.3e}; raise it with --max-output-bytes N, or write less (--no-rrd, --no-mcap, no --csv or --detail)")]
    OutputBytes {
        /// What was asked for.
        what: String,
        /// The estimate (bytes).
        bytes: f64,
        /// The limit (bytes).
        limit: f64,
    },
}

impl Limits {
    /// Refuses `work` beyond the limits; `what` describes the command in
    /// the user's terms ("the run (run.meshes = 20 of 25 steps)").
    pub fn check(&self, what: &str, work: &Work) -> Result<(), LimitError> {
        if work.steps > self.max_steps {
            return Err(LimitError::Steps {
                what: what.to_string(),
                steps: work.steps as f64,
                limit: self.max_steps as f64,
            });
        }
        if work.slice_steps > self.max_slice_steps {
            return Err(LimitError::SliceSteps {
                what: what.to_string(),
                slice_steps: work.slice_steps as f64,
                limit: self.max_slice_steps as f64,
            });
        }
        if work.output_bytes > self.max_output_bytes {
            return Err(LimitError::OutputBytes {
                what: what.to_string(),
                bytes: work.output_bytes as f64,
                limit: self.max_output_bytes as f64,
            });
        }
        Ok(())
    }
}
