//! The event log as the recorders write it, with the same wording, level
//! and colour in every file format: an entry when all drive-flank contact
//! is lost and one when it returns; for a design with backlash, an entry at
//! each back-flank impact and one when the back flanks part.

use crate::sim::RunSummary;

/// What an entry of the event log reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum EventKind {
    /// No drive-flank slice touches any more.
    LossOfContact,
    /// The drive flanks touch again (an impact), or a gap still open at
    /// the end of the run.
    ContactReturns,
    /// The back flanks touch: a back-flank (double-sided) impact.
    BackFlankImpact,
    /// The back flanks part again.
    BackFlankRelease,
}

impl EventKind {
    /// The name used in summaries, CSVs and messages.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::LossOfContact => "loss_of_contact",
            EventKind::ContactReturns => "contact_returns",
            EventKind::BackFlankImpact => "back_flank_impact",
            EventKind::BackFlankRelease => "back_flank_release",
        }
    }

    /// The rerun `TextLogLevel` (which the viewer colours): a loss of
    /// contact warns, a back-flank impact is an error, the returns are
    /// information and debug.
    pub fn level(self) -> &'static str {
        match self {
            EventKind::LossOfContact => WARN,
            EventKind::ContactReturns => INFO,
            EventKind::BackFlankImpact => ERROR,
            EventKind::BackFlankRelease => DEBUG,
        }
    }

    /// The kind a level read back from a file stands for.
    pub fn from_level(level: &str) -> EventKind {
        match level {
            WARN => EventKind::LossOfContact,
            ERROR => EventKind::BackFlankImpact,
            DEBUG => EventKind::BackFlankRelease,
            _ => EventKind::ContactReturns,
        }
    }
}

/// The log level of a warning (rerun's `TextLogLevel` name).
pub const WARN: &str = "WARN";
/// The log level of information.
pub const INFO: &str = "INFO";
/// The log level of an error.
pub const ERROR: &str = "ERROR";
/// The log level of debug output.
pub const DEBUG: &str = "DEBUG";

/// One entry of the event log.
#[derive(Debug, Clone, PartialEq)]
pub struct EventEntry {
    /// Instant of the entry.
    pub step: u64,
    /// Time of the entry (s).
    pub time_s: f64,
    /// What it reports.
    pub kind: EventKind,
    /// The text.
    pub text: String,
}

impl EventEntry {
    /// True for a loss of drive-flank contact.
    pub fn is_loss(&self) -> bool {
        self.kind == EventKind::LossOfContact
    }
}

/// What an event's text adds when the run knows it: the pair of teeth and,
/// on a ramp, the mesh frequency (`"; pinion tooth 7, wheel tooth 12, at
/// 812.4 Hz"`), or nothing.
fn where_(pair: Option<crate::model::ToothPair>, frequency_hz: Option<f64>) -> String {
    let mut parts = Vec::new();
    if let Some(p) = pair {
        parts.push(p.to_string());
    }
    if let Some(f) = frequency_hz {
        parts.push(format!("at {f:.1} Hz"));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!("; {}", parts.join(", "))
    }
}

/// The entries of a run, in time order.
pub fn event_log(summary: &RunSummary) -> Vec<EventEntry> {
    let mut out = Vec::with_capacity(2 * summary.events.len());
    for (n, ev) in summary.events.iter().enumerate() {
        let n = n + 1;
        out.push(EventEntry {
            step: ev.start_index,
            time_s: ev.start_time_s,
            kind: EventKind::LossOfContact,
            text: format!(
                "loss of contact #{n} at t = {:.3} ms{}",
                ev.start_time_s * 1e3,
                where_(ev.lost_pair, ev.start_frequency_hz)
            ),
        });
        let (step, time_s, text) = match (ev.impact_index, ev.impact_time_s) {
            (Some(i), Some(t)) => (
                i,
                t,
                format!(
                    "contact returns #{n} at t = {:.3} ms after a gap of {:.3} ms: deepest separation {:.2} µm, impact velocity {:.1} mm/s, peak force after impact {:.0} N{}",
                    t * 1e3,
                    ev.duration_s * 1e3,
                    ev.deepest_separation_m * 1e6,
                    ev.impact_velocity_m_per_s.unwrap_or(0.0) * 1e3,
                    ev.peak_force_after_impact_n.unwrap_or(0.0),
                    where_(ev.impact_pair, ev.impact_frequency_hz)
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
            kind: EventKind::ContactReturns,
            text,
        });
    }
    if let Some(back) = &summary.back_flank {
        for (n, ev) in back.events.iter().enumerate() {
            let n = n + 1;
            out.push(EventEntry {
                step: ev.impact_index,
                time_s: ev.impact_time_s,
                kind: EventKind::BackFlankImpact,
                text: format!(
                    "back-flank impact #{n} at t = {:.3} ms: closing velocity {:.1} mm/s, peak back-flank force {:.0} N (backlash {:.1} µm){}",
                    ev.impact_time_s * 1e3,
                    ev.impact_velocity_m_per_s * 1e3,
                    ev.peak_force_n,
                    back.backlash_m * 1e6,
                    where_(ev.pair, ev.frequency_hz)
                ),
            });
            if let (Some(step), Some(t)) = (ev.release_index, ev.release_time_s) {
                out.push(EventEntry {
                    step,
                    time_s: t,
                    kind: EventKind::BackFlankRelease,
                    text: format!(
                        "back flanks part #{n} at t = {:.3} ms after {:.3} ms in contact",
                        t * 1e3,
                        (t - ev.impact_time_s) * 1e3
                    ),
                });
            }
        }
    }
    // Stable: at the same instant, the drive-flank entries come first.
    out.sort_by_key(|e| e.step);
    out
}
