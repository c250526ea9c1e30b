//! Keeps a run in memory: every trace row, optionally every interference
//! array, and the final summary.

use crate::schema::TraceRow;
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// A run held in memory.
#[derive(Debug, Default, Clone)]
pub struct MemoryRecorder {
    /// Whether to keep the interference arrays.
    pub keep_interference: bool,
    /// What the run said about itself before starting.
    pub info: Option<RunInfo>,
    /// One row per instant.
    pub rows: Vec<TraceRow>,
    /// Signed local interference per instant (m, lines × slices), if kept.
    pub interference_m: Vec<Vec<f64>>,
    /// How the run ended.
    pub termination: Option<Termination>,
    /// Summary figures.
    pub summary: Option<RunSummary>,
}

impl MemoryRecorder {
    /// A recorder that also keeps every interference array.
    pub fn with_interference() -> MemoryRecorder {
        MemoryRecorder {
            keep_interference: true,
            ..MemoryRecorder::default()
        }
    }
}

impl Observer for MemoryRecorder {
    fn wants_interference(&self) -> bool {
        self.keep_interference
    }
    /// A run kept in memory keeps its teeth's analysis too.
    fn wants_tooth_analysis(&self) -> bool {
        true
    }
    /// And a run-up's order analysis.
    fn wants_order_analysis(&self) -> bool {
        true
    }
    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        self.rows.reserve(info.total_steps as usize + 1);
        self.info = Some(info.clone());
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        self.rows.push(TraceRow::from_sample(s));
        if let Some(i) = s.interference_m {
            self.interference_m.push(i.to_vec());
        }
        Ok(())
    }
    fn finish(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        self.termination = Some(t);
        self.summary = Some(summary.clone());
        Ok(())
    }
}
