//! Figures that describe a whole run, gathered while it steps: the book's
//! peak force and peak-to-peak bearing force after settling, the share of
//! time out of contact, and the loss-of-contact events.
//!
//! Windows (book convention, with `n0 = round(settle_s/dt)`, book 100): the
//! peak force is taken over the forces of integration steps `n0..N` (each
//! computed from the state at the start of its step, instants `n0−1..N−1`),
//! and the bearing-force FFT over the pinion displacement after those steps
//! (instants `n0..N`), or over the last [`MAX_SPECTRUM_SAMPLES`] of them
//! when the window is longer: the memory of a run is bounded whatever its
//! length (16 MiB here), and the last stretch of a long run is its settled
//! part. Contact share and events cover the whole run.

/// Most pinion-displacement samples kept for the bearing-force spectrum
/// (2²¹, 16 MiB; a window of 100 meshes of 20,000 steps fits).
pub const MAX_SPECTRUM_SAMPLES: usize = 1 << 21;

use serde::{Deserialize, Serialize};

use crate::config::Teeth;
use crate::linear::CampbellLine;
use crate::model::ToothPair;
use crate::sim::orders::{OrderAnalysis, Signal, RUNUP_SIGNALS};
use crate::sim::shaft::{Gear, ShaftAnalysis};

/// What the march knows of an instant beyond its figures: the pair of
/// teeth that loses or makes contact there (found only at a change of
/// contact, in a design that numbers its teeth) and, on a ramp, the mesh
/// frequency.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Context {
    /// The mesh frequency (Hz), on a ramp.
    pub mesh_frequency_hz: Option<f64>,
    /// The mesh phase at this instant (mesh cycles from the start), on a
    /// ramp.
    pub mesh_cycles: Option<f64>,
}

/// The run-up's share of a run's figures: where in frequency the teeth
/// part, and the peak force and where it happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunupSummary {
    /// Mesh frequency at the start (Hz).
    pub from_hz: f64,
    /// Mesh frequency at the end (Hz).
    pub to_hz: f64,
    /// Length of the ramp (s).
    pub seconds: f64,
    /// The frequency bands in which the teeth part (Hz, each from where
    /// contact is first lost to where it last returns, in the order the
    /// ramp meets them): losses of contact less than
    /// [`BAND_GAP_MESHES`] meshes apart belong to one band.
    pub bounce_bands_hz: Vec<[f64; 2]>,
    /// Peak contact force after settling (N).
    pub max_contact_force_n: f64,
    /// Mesh frequency at the peak (Hz).
    pub max_force_frequency_hz: f64,
    /// The order analysis of the contact force, the pinion bearing force
    /// and the pitch-point interference, when an observer wanted it (its
    /// maps travel beside the summary in the recordings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orders: Option<OrderAnalysis>,
    /// Why the order analysis is missing, when it was wanted and could not
    /// be made (a ramp shorter than one window, say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orders_error: Option<String>,
    /// The natural frequencies drawn across the waterfall (full contact
    /// and separated), with the order analysis.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub campbell: Vec<CampbellLine>,
}

/// Mesh periods of contact between two losses of contact that still count
/// them as one bounce band of a run-up.
pub const BAND_GAP_MESHES: f64 = 20.0;

/// The run-up signals kept for the order analysis: per instant, time, mesh
/// phase and the three signals analysed.
#[derive(Debug, Clone, Default)]
struct RampRecord {
    time_s: Vec<f64>,
    mesh_cycles: Vec<f64>,
    force_n: Vec<f64>,
    bearing_n: Vec<f64>,
    pitch_um: Vec<f64>,
}

/// Most instants of a run-up kept for its order analysis (about 160 MB);
/// a longer ramp is analysed over its first this many.
pub const MAX_ORDER_SAMPLES: usize = 1 << 22;

/// One stretch of time during which no slice on any line touches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactEvent {
    /// First instant with no contact.
    pub start_index: u64,
    /// Time contact was lost (s).
    pub start_time_s: f64,
    /// First instant back in contact (the impact), if contact returned.
    pub impact_index: Option<u64>,
    /// Time of the impact (s), if contact returned.
    pub impact_time_s: Option<f64>,
    /// Length of the gap (s), up to the end of the run if contact never returned.
    pub duration_s: f64,
    /// Deepest separation during the gap: the largest, over the gap, of the
    /// smallest clearance between any pair of slices (m).
    pub deepest_separation_m: f64,
    /// Relative closing velocity at the mesh at the impact (m/s).
    pub impact_velocity_m_per_s: Option<f64>,
    /// Peak contact force from the impact until contact is next lost or the
    /// run ends (N).
    pub peak_force_after_impact_n: Option<f64>,
    /// The pair of teeth last in contact when contact was lost (in a design
    /// that numbers its teeth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lost_pair: Option<ToothPair>,
    /// The pair of teeth that struck at the impact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_pair: Option<ToothPair>,
    /// Mesh frequency when contact was lost (Hz), on a ramp.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_frequency_hz: Option<f64>,
    /// Mesh frequency at the impact (Hz), on a ramp.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_frequency_hz: Option<f64>,
}

/// One back-flank contact of a design with backlash: from the instant the
/// back flanks touch (a back-flank impact, the double-sided impact of the
/// literature) until they part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackFlankEvent {
    /// Instant of the impact (first instant with a back-flank slice in
    /// contact).
    pub impact_index: u64,
    /// Time of the impact (s).
    pub impact_time_s: f64,
    /// Closing velocity of the back flanks at the impact, `−ccpv` (m/s).
    pub impact_velocity_m_per_s: f64,
    /// First instant with the back flanks apart again, if they parted.
    pub release_index: Option<u64>,
    /// Time of the release (s), if they parted.
    pub release_time_s: Option<f64>,
    /// Peak back-flank force during the contact (N).
    pub peak_force_n: f64,
    /// The pair of teeth whose back flanks struck.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair: Option<ToothPair>,
    /// Mesh frequency at the impact (Hz), on a ramp.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
}

/// What the back flanks did in a run of a design with backlash.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackFlankSummary {
    /// Normal backlash (m).
    pub backlash_m: f64,
    /// Back-flank impacts (whole run).
    pub impacts: usize,
    /// Peak back-flank force (N, whole run; 0 without impacts).
    pub max_force_n: f64,
    /// Share of instants with a back-flank slice in contact (–).
    pub contact_fraction: f64,
    /// The contacts in time order.
    pub events: Vec<BackFlankEvent>,
}

/// How the teeth meet once the start-up transient has passed, in the
/// classes of Kahraman and Singh's clearance studies: never apart, apart
/// but meeting only on the drive flanks, or striking the back flanks too.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImpactRegime {
    /// The drive flanks never part after settling.
    None,
    /// The drive flanks part and strike again; the back flanks are never
    /// reached.
    SingleSided,
    /// The back flanks are struck too.
    DoubleSided,
}

impl ImpactRegime {
    /// Every regime, in order of severity.
    pub const ALL: [ImpactRegime; 3] = [
        ImpactRegime::None,
        ImpactRegime::SingleSided,
        ImpactRegime::DoubleSided,
    ];

    /// The name files use: `none`, `single_sided`, `double_sided`.
    pub fn as_str(self) -> &'static str {
        match self {
            ImpactRegime::None => "none",
            ImpactRegime::SingleSided => "single_sided",
            ImpactRegime::DoubleSided => "double_sided",
        }
    }

    /// Position in [`ImpactRegime::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Summary figures of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Integration steps taken.
    pub steps: u64,
    /// Time step (s).
    pub time_step_s: f64,
    /// Mesh frequency actually simulated (Hz).
    pub simulated_frequency_hz: f64,
    /// Mean load (N).
    pub mean_load_n: f64,
    /// First integration step counted in the peak figures (1-based).
    pub settle_steps: u64,
    /// Peak contact force after settling (N).
    pub max_contact_force_n: f64,
    /// Peak contact force after settling over mean load (–).
    pub dynamic_factor: f64,
    /// Peak-to-peak pinion bearing force, the book's FFT measure:
    /// `sp·4·max_{m≥1}|X_m|/n` of the pinion displacement after settling (N;
    /// over the last [`MAX_SPECTRUM_SAMPLES`] instants of a longer run).
    pub pinion_bearing_force_pp_n: f64,
    /// Share of instants with no slice in contact (–, whole run).
    pub loss_of_contact_fraction: f64,
    /// Number of loss-of-contact events (whole run).
    pub loss_of_contact_events: usize,
    /// The events in time order.
    pub events: Vec<ContactEvent>,
    /// The back flanks' contacts, for a design with backlash.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub back_flank: Option<BackFlankSummary>,
    /// Where the teeth part on a run-up or coast-down, its peak and its
    /// order analysis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runup: Option<Box<RunupSummary>>,
    /// What each tooth did and the strongest shaft-order sidebands, for a
    /// design that numbers its teeth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub teeth: Option<TeethSummary>,
    /// The spectra and revolution averages of the contact and bearing
    /// forces, for a design that numbers its teeth: for the recordings,
    /// not stored in the summary.
    #[serde(skip)]
    pub shaft: Option<Box<ShaftAnalysis>>,
    /// The contact pattern on the flank after settling, when an observer
    /// wanted it (see [`crate::sim::flank`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flank_pattern: Option<Box<crate::sim::flank::FlankPattern>>,
}

/// The teeth's share of a run's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeethSummary {
    /// Teeth of the pinion.
    pub pinion_teeth: u32,
    /// Teeth of the wheel.
    pub wheel_teeth: u32,
    /// Impacts, peak force and time apart of each tooth, after settling.
    pub per_tooth: PerTooth,
    /// The strongest sidebands of the contact force around the mesh
    /// harmonics, strongest first (at most [`crate::sim::shaft::TOP_SIDEBANDS`]).
    pub sidebands: Vec<crate::sim::shaft::Sideband>,
}

impl RunSummary {
    /// Back-flank impacts from the end of settling on (`None` without
    /// backlash).
    pub fn back_flank_impacts_after_settling(&self) -> Option<usize> {
        self.back_flank.as_ref().map(|b| {
            b.events
                .iter()
                .filter(|e| e.impact_index >= self.settle_steps)
                .count()
        })
    }

    /// The impact regime from the end of settling on.
    pub fn impact_regime(&self) -> ImpactRegime {
        if self.back_flank_impacts_after_settling().unwrap_or(0) > 0 {
            ImpactRegime::DoubleSided
        } else if self
            .events
            .iter()
            .any(|e| e.start_index >= self.settle_steps)
        {
            ImpactRegime::SingleSided
        } else {
            ImpactRegime::None
        }
    }
}

/// Gathers a [`RunSummary`] sample by sample.
#[derive(Debug, Clone)]
pub struct Summarizer {
    time_step_s: f64,
    settle_steps: u64,
    /// Support stiffness of the pinion (N/m), for the bearing force.
    pinion_support_n_per_m: f64,
    mean_load_n: f64,
    simulated_frequency_hz: f64,
    /// Frequencies where the pinion's response should be strongest, in
    /// cycles per sample (Hz × time step): hints for the spectrum.
    expected_cycles_per_sample: Vec<f64>,
    max_force_n: f64,
    /// Pinion displacement after settling (µm), for the FFT: the last
    /// [`MAX_SPECTRUM_SAMPLES`] at most, kept in a ring once full.
    pinion_um: Vec<f64>,
    /// Where the next sample goes once the ring is full.
    ring_next: usize,
    out_of_contact: u64,
    samples: u64,
    in_contact: bool,
    events: Vec<ContactEvent>,
    open: Option<ContactEvent>,
    last_force_n: f64,
    /// Backlash (m), once a back-flank sample has been taken.
    backlash_m: Option<f64>,
    back_events: Vec<BackFlankEvent>,
    back_open: Option<BackFlankEvent>,
    back_instants: u64,
    back_in_contact: bool,
    /// The teeth and the steps per mesh, when the contact force is kept for
    /// the shaft orders.
    shaft_orders: Option<(Teeth, f64)>,
    /// The teeth, when they are numbered.
    teeth: Option<Teeth>,
    /// Contact force after settling (N), alongside `pinion_um`, when kept.
    force_n: Vec<f64>,
    /// The largest load each pinion and each wheel tooth carried after
    /// settling (N), when the teeth are numbered.
    tooth_peak_n: Option<(Vec<f64>, Vec<f64>)>,
    /// A ramp's ends (Hz) and length (s), when the run is one.
    ramp: Option<(f64, f64, f64)>,
    /// A ramp's analysis plan, when wanted: mesh cycles per window and the
    /// Campbell lines.
    ramp_analysis: Option<(usize, Vec<CampbellLine>)>,
    /// The mesh frequency at the peak force (Hz), on a ramp.
    max_force_hz: f64,
    /// A ramp's signals, when its order analysis is wanted.
    ramp_record: Option<RampRecord>,
}

impl Summarizer {
    /// A summarizer for a run of `expected_steps` steps. `expected_response_hz`
    /// are the frequencies (Hz) where the pinion's response should be
    /// strongest; they speed up the bearing-force spectrum and do not change
    /// it (see [`crate::sim::spectrum`]).
    pub fn new(
        time_step_s: f64,
        settle_steps: u64,
        pinion_support_n_per_m: f64,
        mean_load_n: f64,
        simulated_frequency_hz: f64,
        expected_steps: u64,
        expected_response_hz: &[f64],
    ) -> Summarizer {
        // The spectrum's window: the instants from `settle_steps` on.
        let keep = expected_steps.saturating_sub(settle_steps) as usize + 1;
        Summarizer {
            time_step_s,
            settle_steps,
            pinion_support_n_per_m,
            mean_load_n,
            simulated_frequency_hz,
            expected_cycles_per_sample: expected_response_hz
                .iter()
                .map(|f| f * time_step_s)
                .collect(),
            max_force_n: f64::NEG_INFINITY,
            pinion_um: Vec::with_capacity(keep.min(MAX_SPECTRUM_SAMPLES)),
            ring_next: 0,
            out_of_contact: 0,
            samples: 0,
            in_contact: true,
            events: Vec::new(),
            open: None,
            last_force_n: 0.0,
            backlash_m: None,
            back_events: Vec::new(),
            back_open: None,
            back_instants: 0,
            back_in_contact: false,
            shaft_orders: None,
            teeth: None,
            force_n: Vec::new(),
            tooth_peak_n: None,
            ramp: None,
            ramp_analysis: None,
            max_force_hz: 0.0,
            ramp_record: None,
        }
    }

    /// Marks the run as a ramp from `from_hz` to `to_hz` (Hz) over
    /// `seconds` (s); with `analysis` (mesh cycles per window, Campbell
    /// lines), keeps its signals for the order analysis.
    pub fn ramp(
        &mut self,
        from_hz: f64,
        to_hz: f64,
        seconds: f64,
        analysis: Option<(usize, Vec<CampbellLine>)>,
    ) {
        self.ramp = Some((from_hz, to_hz, seconds));
        if analysis.is_some() {
            self.ramp_record = Some(RampRecord::default());
        }
        self.ramp_analysis = analysis;
    }

    /// Takes a ramp's instant for its order analysis: time (s), the pinion
    /// bearing force (N) and the pitch-point interference (m); the force
    /// and phase come with [`Summarizer::sample`].
    #[inline]
    pub fn sample_ramp(&mut self, time_s: f64, bearing_n: f64, pitch_m: f64) {
        if let Some(r) = self.ramp_record.as_mut() {
            if r.time_s.len() < MAX_ORDER_SAMPLES {
                r.time_s.push(time_s);
                r.bearing_n.push(bearing_n);
                r.pitch_um.push(pitch_m * 1e6);
            }
        }
    }

    /// Takes each line's largest force over a mesh cycle after settling
    /// (N) with the pair of teeth it carried: each tooth's largest load.
    pub fn tooth_peaks(&mut self, pairs: &[ToothPair], line_peak_n: &[f64]) {
        let Some((pinion, wheel)) = self.tooth_peak_n.as_mut() else {
            return;
        };
        for (p, &f) in pairs.iter().zip(line_peak_n) {
            let a = &mut pinion[p.pinion as usize - 1];
            *a = larger_of(*a, f);
            let b = &mut wheel[p.wheel as usize - 1];
            *b = larger_of(*b, f);
        }
    }

    /// Keeps the contact force after settling too, for the shaft orders of
    /// a design with `teeth` (bounded like the pinion's displacement).
    pub fn keep_force_for_shaft_orders(&mut self, teeth: Teeth, steps_per_mesh: f64) {
        self.shaft_orders = Some((teeth, steps_per_mesh));
        self.count_teeth(teeth);
        self.force_n.reserve(self.pinion_um.capacity());
    }

    /// Keeps each tooth's largest load, for a design with `teeth` (see
    /// [`Summarizer::tooth_peaks`]).
    pub fn count_teeth(&mut self, teeth: Teeth) {
        self.teeth = Some(teeth);
        if self.tooth_peak_n.is_none() {
            self.tooth_peak_n = Some((
                vec![0.0; teeth.pinion() as usize],
                vec![0.0; teeth.wheel() as usize],
            ));
        }
    }

    /// Takes the back flanks at instant `index` of a design with backlash
    /// `backlash_m` (m): their force (N), slices in contact and closing
    /// velocity `−ccpv` (m/s).
    #[inline]
    pub fn sample_back(
        &mut self,
        index: u64,
        backlash_m: f64,
        force_n: f64,
        slices_in_contact: u32,
        closing_velocity_m_per_s: f64,
        context: Context,
    ) -> bool {
        self.backlash_m = Some(backlash_m);
        let t = index as f64 * self.time_step_s;
        let was_in_contact = self.back_in_contact;
        self.back_in_contact = slices_in_contact > 0;
        if slices_in_contact > 0 {
            self.back_instants += 1;
            match self.back_open.as_mut() {
                Some(e) => e.peak_force_n = e.peak_force_n.max(force_n),
                None => {
                    self.back_open = Some(BackFlankEvent {
                        impact_index: index,
                        impact_time_s: t,
                        impact_velocity_m_per_s: closing_velocity_m_per_s,
                        release_index: None,
                        release_time_s: None,
                        peak_force_n: force_n,
                        pair: None,
                        frequency_hz: context.mesh_frequency_hz,
                    })
                }
            }
        } else if let Some(mut e) = self.back_open.take() {
            e.release_index = Some(index);
            e.release_time_s = Some(t);
            self.back_events.push(e);
        }
        was_in_contact != self.back_in_contact
    }

    /// Names the pair of teeth that made the back flanks' contact at the
    /// instant last taken, when [`Summarizer::sample_back`] said contact
    /// changed there (a release names no pair).
    #[cold]
    pub fn name_back_change(&mut self, pair: ToothPair) {
        if let (true, Some(e)) = (self.back_in_contact, self.back_open.as_mut()) {
            e.pair = Some(pair);
        }
    }

    /// Takes the instant `index` with its force, slices in contact, largest
    /// local interference, relative velocity and pinion displacement.
    /// `is_last` marks the final instant, whose force belongs to no step.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn sample(
        &mut self,
        index: u64,
        force_n: f64,
        slices_in_contact: u32,
        max_interference_m: f64,
        relative_velocity_m_per_s: f64,
        pinion_lateral_m: f64,
        is_last: bool,
        context: Context,
    ) -> bool {
        if !is_last && index + 1 >= self.settle_steps && force_n > self.max_force_n {
            self.max_force_n = force_n;
            if let Some(f) = context.mesh_frequency_hz {
                self.max_force_hz = f;
            }
        }
        if let (Some(r), Some(cycles)) = (self.ramp_record.as_mut(), context.mesh_cycles) {
            if r.mesh_cycles.len() < MAX_ORDER_SAMPLES {
                r.mesh_cycles.push(cycles);
                r.force_n.push(force_n);
            }
        }
        if index >= self.settle_steps {
            let x_um = pinion_lateral_m * 1e6;
            let keep_force = self.shaft_orders.is_some();
            if self.pinion_um.len() < MAX_SPECTRUM_SAMPLES {
                self.pinion_um.push(x_um);
                if keep_force {
                    self.force_n.push(force_n);
                }
            } else {
                self.pinion_um[self.ring_next] = x_um;
                if keep_force {
                    self.force_n[self.ring_next] = force_n;
                }
                self.ring_next = (self.ring_next + 1) % MAX_SPECTRUM_SAMPLES;
            }
        }
        self.samples += 1;
        self.last_force_n = force_n;
        let touching = slices_in_contact > 0;
        if !touching {
            self.out_of_contact += 1;
        }
        let t = index as f64 * self.time_step_s;
        match (self.in_contact, touching) {
            (true, false) => {
                if let Some(done) = self.open.take() {
                    self.events.push(done);
                }
                self.open = Some(ContactEvent {
                    start_index: index,
                    start_time_s: t,
                    impact_index: None,
                    impact_time_s: None,
                    duration_s: 0.0,
                    deepest_separation_m: -max_interference_m,
                    impact_velocity_m_per_s: None,
                    peak_force_after_impact_n: None,
                    lost_pair: None,
                    impact_pair: None,
                    start_frequency_hz: context.mesh_frequency_hz,
                    impact_frequency_hz: None,
                });
            }
            (false, false) => {
                if let Some(e) = self.open.as_mut() {
                    e.deepest_separation_m = e.deepest_separation_m.max(-max_interference_m);
                }
            }
            (false, true) => {
                if let Some(e) = self.open.as_mut() {
                    e.impact_index = Some(index);
                    e.impact_time_s = Some(t);
                    e.duration_s = t - e.start_time_s;
                    e.impact_velocity_m_per_s = Some(relative_velocity_m_per_s);
                    e.peak_force_after_impact_n = Some(force_n);
                    e.impact_frequency_hz = context.mesh_frequency_hz;
                }
            }
            (true, true) => {
                if let Some(e) = self.open.as_mut() {
                    if let Some(p) = e.peak_force_after_impact_n.as_mut() {
                        if force_n > *p {
                            *p = force_n;
                        }
                    }
                }
            }
        }
        let changed = self.in_contact != touching;
        self.in_contact = touching;
        changed
    }

    /// Names the pair of teeth that lost contact, or made it again, at the
    /// instant last taken, when [`Summarizer::sample`] said contact changed
    /// there.
    #[cold]
    pub fn name_change(&mut self, pair: ToothPair) {
        if let Some(e) = self.open.as_mut() {
            if self.in_contact {
                e.impact_pair = Some(pair);
            } else {
                e.lost_pair = Some(pair);
            }
        }
    }

    /// Finishes the figures; `steps` is the number of steps taken and
    /// `end_time_s` the time of the last instant.
    pub fn finish(mut self, steps: u64) -> RunSummary {
        let end_time_s = steps as f64 * self.time_step_s;
        if let Some(mut e) = self.open.take() {
            if e.impact_index.is_none() {
                e.duration_s = end_time_s - e.start_time_s;
            }
            self.events.push(e);
        }
        if let Some(e) = self.back_open.take() {
            self.back_events.push(e);
        }
        let back_flank = self.backlash_m.map(|backlash_m| BackFlankSummary {
            backlash_m,
            impacts: self.back_events.len(),
            max_force_n: self
                .back_events
                .iter()
                .map(|e| e.peak_force_n)
                .fold(0.0, f64::max),
            contact_fraction: if self.samples == 0 {
                0.0
            } else {
                self.back_instants as f64 / self.samples as f64
            },
            events: std::mem::take(&mut self.back_events),
        });
        let max_contact_force_n = if self.max_force_n.is_finite() {
            self.max_force_n
        } else {
            self.last_force_n
        };
        // The ring in time order: the oldest sample first.
        self.pinion_um.rotate_left(self.ring_next);
        if !self.force_n.is_empty() {
            self.force_n.rotate_left(self.ring_next);
        }
        let pp = crate::sim::spectrum::bearing_force_pp_n(
            &self.pinion_um,
            self.pinion_support_n_per_m / 1e6,
            &self.expected_cycles_per_sample,
        );
        let shaft = self.shaft_orders.map(|(teeth, steps_per_mesh)| {
            let bearing_n: Vec<f64> = self
                .pinion_um
                .iter()
                .map(|x_um| -self.pinion_support_n_per_m * x_um * 1e-6)
                .collect();
            let first = (steps + 1).saturating_sub(bearing_n.len() as u64);
            Box::new(crate::sim::shaft::analyse(
                &self.force_n,
                &bearing_n,
                first,
                self.time_step_s,
                steps_per_mesh,
                teeth,
            ))
        });
        let (window_meshes, campbell) = self.ramp_analysis.take().unwrap_or_default();
        let analysed = self.ramp_record.take().map(|r| {
            let n = r.time_s.len().min(r.mesh_cycles.len());
            let values = [&r.force_n[..n], &r.bearing_n[..n], &r.pitch_um[..n]];
            let signals: Vec<Signal<'_>> = RUNUP_SIGNALS
                .iter()
                .zip(values)
                .map(|(&name, values)| Signal { name, values })
                .collect();
            crate::sim::orders::analyse(
                &r.time_s[..n],
                &r.mesh_cycles[..n],
                &signals,
                window_meshes,
            )
        });
        let runup = self.ramp.map(|(from_hz, to_hz, seconds)| {
            let (orders, orders_error) = match analysed {
                Some(Ok(a)) => (Some(a), None),
                Some(Err(e)) => (None, Some(e.to_string())),
                None => (None, None),
            };
            Box::new(RunupSummary {
                from_hz,
                to_hz,
                seconds,
                bounce_bands_hz: bounce_bands(&self.events),
                max_contact_force_n,
                max_force_frequency_hz: self.max_force_hz,
                campbell: if orders.is_some() {
                    campbell
                } else {
                    Vec::new()
                },
                orders,
                orders_error,
            })
        });
        RunSummary {
            flank_pattern: None,
            runup,
            steps,
            time_step_s: self.time_step_s,
            simulated_frequency_hz: self.simulated_frequency_hz,
            mean_load_n: self.mean_load_n,
            settle_steps: self.settle_steps,
            max_contact_force_n,
            dynamic_factor: max_contact_force_n / self.mean_load_n,
            pinion_bearing_force_pp_n: pp,
            loss_of_contact_fraction: if self.samples == 0 {
                0.0
            } else {
                self.out_of_contact as f64 / self.samples as f64
            },
            loss_of_contact_events: self.events.len(),
            teeth: self.teeth.map(|t| TeethSummary {
                pinion_teeth: t.pinion(),
                wheel_teeth: t.wheel(),
                per_tooth: PerTooth::of_events(
                    t,
                    &self.events,
                    back_flank.as_ref().map(|b| b.events.as_slice()),
                    self.settle_steps,
                )
                .with_peak_loads(self.tooth_peak_n.as_ref()),
                sidebands: shaft
                    .as_ref()
                    .map_or(Vec::new(), |s| s.strongest_sidebands()),
            }),
            shaft,
            events: self.events,
            back_flank,
        }
    }
}

/// What one tooth did after settling.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ToothStats {
    /// The tooth (from 1).
    pub tooth: u32,
    /// Impacts on the drive flanks in which this tooth's pair struck.
    pub impacts: u32,
    /// Largest peak force after such an impact (N; 0 without impacts).
    pub peak_force_n: f64,
    /// Time apart after this tooth's pair was the last in contact (s).
    pub time_apart_s: f64,
    /// Largest peak force after the impacts that ended those times apart
    /// (N; 0 without them): what this tooth's release led to, whichever
    /// pair struck. On a mesh that bounces every cycle a proud tooth holds
    /// the mesh apart and its follower strikes when it leaves: the proud
    /// tooth is the one whose release is followed by the hardest impact.
    /// Absent in files written before it was kept (read as 0).
    #[serde(default)]
    pub release_peak_force_n: f64,
    /// The largest load the tooth itself carried (N): the force of the
    /// contact line its pair was on.
    pub peak_load_n: f64,
    /// Back-flank impacts in which this tooth's pair struck.
    pub back_impacts: u32,
    /// Largest back-flank force of those (N).
    pub back_peak_force_n: f64,
}

/// The per-tooth table of a run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PerTooth {
    /// Each pinion tooth, tooth 1 first.
    pub pinion: Vec<ToothStats>,
    /// Each wheel tooth, tooth 1 first.
    pub wheel: Vec<ToothStats>,
}

impl PerTooth {
    /// The table of `teeth` from a run's events from `settle_steps` on: each
    /// impact counted for the two teeth of the pair that struck, each gap
    /// for the two teeth of the pair last in contact.
    pub fn of_events(
        teeth: Teeth,
        events: &[ContactEvent],
        back_events: Option<&[BackFlankEvent]>,
        settle_steps: u64,
    ) -> PerTooth {
        let table = |z: u32| -> Vec<ToothStats> {
            (1..=z)
                .map(|tooth| ToothStats {
                    tooth,
                    ..ToothStats::default()
                })
                .collect()
        };
        let mut t = PerTooth {
            pinion: table(teeth.pinion()),
            wheel: table(teeth.wheel()),
        };
        for e in events.iter().filter(|e| e.start_index >= settle_steps) {
            if let Some(pair) = e.lost_pair {
                let after = e.peak_force_after_impact_n.unwrap_or(0.0);
                for s in t.stats_mut(pair) {
                    s.time_apart_s += e.duration_s;
                    s.release_peak_force_n = s.release_peak_force_n.max(after);
                }
            }
            if let Some(pair) = e.impact_pair {
                let peak = e.peak_force_after_impact_n.unwrap_or(0.0);
                for s in t.stats_mut(pair) {
                    s.impacts += 1;
                    s.peak_force_n = s.peak_force_n.max(peak);
                }
            }
        }
        for e in back_events
            .unwrap_or(&[])
            .iter()
            .filter(|e| e.impact_index >= settle_steps)
        {
            if let Some(pair) = e.pair {
                for s in t.stats_mut(pair) {
                    s.back_impacts += 1;
                    s.back_peak_force_n = s.back_peak_force_n.max(e.peak_force_n);
                }
            }
        }
        t
    }

    /// The table with each tooth's largest load (pinion, wheel; N).
    fn with_peak_loads(mut self, peaks: Option<&(Vec<f64>, Vec<f64>)>) -> PerTooth {
        if let Some((pinion, wheel)) = peaks {
            for (s, &p) in self.pinion.iter_mut().zip(pinion) {
                s.peak_load_n = p;
            }
            for (s, &p) in self.wheel.iter_mut().zip(wheel) {
                s.peak_load_n = p;
            }
        }
        self
    }

    /// The rows of both teeth of `pair`.
    fn stats_mut(&mut self, pair: ToothPair) -> impl Iterator<Item = &mut ToothStats> {
        let pinion = (pair.pinion as usize).checked_sub(1);
        let wheel = (pair.wheel as usize).checked_sub(1);
        let pinion = pinion.and_then(|i| self.pinion.get_mut(i));
        let wheel = wheel.and_then(|i| self.wheel.get_mut(i));
        pinion.into_iter().chain(wheel)
    }

    /// The rows of `gear`.
    pub fn of(&self, gear: Gear) -> &[ToothStats] {
        match gear {
            Gear::Pinion => &self.pinion,
            Gear::Wheel => &self.wheel,
        }
    }

    /// The tooth of `gear` whose impacts were followed by the largest force
    /// (the hardest striker), if any tooth struck.
    pub fn hardest(&self, gear: Gear) -> Option<&ToothStats> {
        self.of(gear)
            .iter()
            .filter(|s| s.impacts > 0)
            .max_by(|a, b| a.peak_force_n.total_cmp(&b.peak_force_n))
    }

    /// The tooth of `gear` whose release (its pair the last in contact)
    /// was followed by the largest force, if contact was ever lost and
    /// made again.
    pub fn hardest_release(&self, gear: Gear) -> Option<&ToothStats> {
        self.of(gear)
            .iter()
            .filter(|s| s.release_peak_force_n > 0.0)
            .max_by(|a, b| a.release_peak_force_n.total_cmp(&b.release_peak_force_n))
    }

    /// The tooth of `gear` that carried the largest load of its own.
    pub fn hardest_by_load(&self, gear: Gear) -> Option<&ToothStats> {
        self.of(gear)
            .iter()
            .max_by(|a, b| a.peak_load_n.total_cmp(&b.peak_load_n))
    }
}

/// The larger of two loads, as one compare and select.
#[inline(always)]
fn larger_of(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// The frequency bands of a ramp's losses of contact: each event from the
/// frequency contact was lost at to the one it returned at, merged with
/// the next when contact lasted less than [`BAND_GAP_MESHES`] meshes in
/// between; in the ramp's order.
pub fn bounce_bands(events: &[ContactEvent]) -> Vec<[f64; 2]> {
    let mut bands: Vec<[f64; 2]> = Vec::new();
    let mut last_end_s: Option<f64> = None;
    for e in events {
        let Some(start_hz) = e.start_frequency_hz else {
            continue;
        };
        let end_hz = e.impact_frequency_hz.unwrap_or(start_hz);
        let end_s = e.impact_time_s.unwrap_or(e.start_time_s + e.duration_s);
        let close = last_end_s.is_some_and(|t| (e.start_time_s - t) * start_hz < BAND_GAP_MESHES);
        match bands.last_mut() {
            Some(b) if close => b[1] = end_hz,
            _ => bands.push([start_hz, end_hz]),
        }
        last_end_s = Some(end_s);
    }
    bands
}
