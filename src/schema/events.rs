//! The loss-of-contact event log as the recorders write it: an entry when
//! all contact is lost (a warning) and one when it returns (information),
//! with the same wording in every file format.

use crate::sim::RunSummary;

/// One entry of the event log.
#[derive(Debug, Clone, PartialEq)]
pub struct EventEntry {
    /// Instant of the entry.
    pub step: u64,
    /// Time of the entry (s).
    pub time_s: f64,
    /// True for a loss of contact, false for its return (or an open gap at
    /// the end of the run).
    pub is_loss: bool,
    /// Log level: `WARN` for a loss of contact, `INFO` for its return.
    pub level: &'static str,
    /// The text.
    pub text: String,
}

/// The log level of a warning (rerun's `TextLogLevel` name).
pub const WARN: &str = "WARN";
/// The log level of information (rerun's `TextLogLevel` name).
pub const INFO: &str = "INFO";

/// The entries of a run, in time order.
pub fn event_log(summary: &RunSummary) -> Vec<EventEntry> {
    let mut out = Vec::with_capacity(2 * summary.events.len());
    for (n, ev) in summary.events.iter().enumerate() {
        let n = n + 1;
        out.push(EventEntry {
            step: ev.start_index,
            time_s: ev.start_time_s,
            is_loss: true,
            level: WARN,
            text: format!(
                "loss of contact #{n} at t = {:.3} ms",
                ev.start_time_s * 1e3
            ),
        });
        let (step, time_s, text) = match (ev.impact_index, ev.impact_time_s) {
            (Some(i), Some(t)) => (
                i,
                t,
                format!(
                    "contact returns #{n} at t = {:.3} ms after a gap of {:.3} ms: deepest separation {:.2} µm, impact velocity {:.1} mm/s, peak force after impact {:.0} N",
                    t * 1e3,
                    ev.duration_s * 1e3,
                    ev.deepest_separation_m * 1e6,
                    ev.impact_velocity_m_per_s.unwrap_or(0.0) * 1e3,
                    ev.peak_force_after_impact_n.unwrap_or(0.0)
                ),
            ),
            _ => (
                summary.steps,
                summary.steps as f64 * summary.time_step_s,
                format!(
                    "loss of contact #{n} still open at the end of the run ({:.3} ms long so far, deepest separation {:.2} µm)",
                    ev.duration_s * 1e3,
                    ev.deepest_separation_m * 1e6
                ),
            ),
        };
        out.push(EventEntry {
            step,
            time_s,
            is_loss: false,
            level: INFO,
            text,
        });
    }
    out.sort_by_key(|e| e.step);
    out
}
