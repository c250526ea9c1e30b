//! Order analysis of a run-up or coast-down, simulated or measured: signals
//! resampled onto the mesh angle and transformed in windows of a whole
//! number of meshes (the order map), the same windows transformed in time
//! (the waterfall), and the amplitude of chosen orders against speed (the
//! order tracks).
//!
//! - **Resampling.** Each signal, known at instants of time `t_i` with the
//!   mesh phase `φ_i` (mesh cycles turned since the start, the integral of
//!   the mesh frequency), is interpolated at equal steps of phase,
//!   [`SAMPLES_PER_MESH`] a mesh, by a cubic through the four neighbouring
//!   instants (Catmull–Rom on the phase), so that an order keeps its
//!   amplitude whatever the speed.
//! - **Windows.** The angle samples are cut into windows of
//!   [`WINDOW_MESHES`] meshes (whole pinion revolutions with the teeth
//!   numbered, [`window_meshes`]), starting at equal steps of time at
//!   most half the shortest window apart; each is transformed whole
//!   (rustfft), with no taper: an order that turns a whole number of times
//!   in a window (orders in steps of `1/WINDOW_MESHES`) falls on one bin
//!   with its amplitude, `2·|X_k|/N`. A window's speed is its mean mesh
//!   frequency.
//! - **Orders** are counted in meshes (order 1 is the mesh frequency); with
//!   the teeth known, shaft order `n` of the pinion is mesh order `n/Z1`.
//! - **Waterfall.** The instants of each window (in time) are transformed
//!   the same way, after their mean is taken off: amplitude against
//!   frequency (Hz) at the window's speed.

use serde::{Deserialize, Serialize};

/// Angle samples per mesh cycle: orders up to half this are seen.
pub const SAMPLES_PER_MESH: usize = 32;
/// Mesh cycles per window without numbered teeth: the order resolution is
/// its inverse. With the teeth numbered a window is the fewest whole
/// pinion revolutions that hold at least this many meshes
/// ([`window_meshes`]), so that shaft orders fall on bins too.
pub const WINDOW_MESHES: usize = 16;
/// Most frequencies of the waterfall: a wider range is binned coarser.
pub const MAX_FREQUENCY_BINS: usize = 512;
/// The signals of a simulated run-up analysed, by the names the trace
/// files give them: the contact force, the pinion bearing force and the
/// pitch-point interference.
pub const RUNUP_SIGNALS: [&str; 3] = [
    "contact_force_n",
    "pinion_bearing_force_n",
    "pitch_interference_um",
];
/// The orders tracked against speed (mesh orders).
pub const TRACKED_ORDERS: [f64; 3] = [1.0, 2.0, 3.0];
/// Highest mesh order kept in the map.
pub const MAX_ORDER: f64 = 4.0;
/// Most windows analysed: a longer record is analysed in windows spread
/// evenly over it.
pub const MAX_WINDOWS: usize = 2000;

/// A signal of a run-up: its name (with its unit) and its values at the
/// instants.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal<'a> {
    /// Name with unit, as files name it (`contact_force_n`).
    pub name: &'a str,
    /// Value at each instant.
    pub values: &'a [f64],
}

/// The order map, waterfall and tracks of one signal. The map and the
/// waterfall are large: a summary's JSON leaves them out and the
/// recordings carry them as arrays of their own.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SignalOrders {
    /// The signal's name, with its unit.
    pub name: String,
    /// Order amplitude, window-major (`windows × orders`), in the signal's
    /// unit.
    #[serde(skip)]
    pub order_amplitude: Vec<f64>,
    /// Time-spectrum amplitude, window-major (`windows × frequencies`), in
    /// the signal's unit.
    #[serde(skip)]
    pub frequency_amplitude: Vec<f64>,
    /// Amplitude of each tracked order in each window (`tracks ×
    /// windows`), in the signal's unit.
    pub tracks: Vec<Vec<f64>>,
}

/// The order analysis of a run-up.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OrderAnalysis {
    /// Mean mesh frequency of each window (Hz): the speed axis.
    pub speeds_hz: Vec<f64>,
    /// Start time of each window (s).
    pub window_start_s: Vec<f64>,
    /// Mesh cycles in each window.
    pub window_meshes: usize,
    /// The mesh orders of the map's columns (0 to [`MAX_ORDER`], by
    /// `1/window_meshes`).
    pub orders: Vec<f64>,
    /// The frequencies of the waterfall's columns (Hz, from 0 by the
    /// resolution of the longest window, or coarser to keep them to
    /// [`MAX_FREQUENCY_BINS`], to the largest speed times [`MAX_ORDER`]).
    pub frequencies_hz: Vec<f64>,
    /// The orders tracked ([`TRACKED_ORDERS`]).
    pub tracked_orders: Vec<f64>,
    /// Each signal's map, waterfall and tracks.
    pub signals: Vec<SignalOrders>,
}

/// Why a record cannot be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OrderError {
    /// Instants, phases and signals of different lengths.
    #[error("{what} has {found} values, the instants {expected}")]
    Lengths {
        /// What is short or long.
        what: String,
        /// Its length.
        found: usize,
        /// The instants' number.
        expected: usize,
    },
    /// The phase or the time does not increase.
    #[error("the {what} does not increase at instant {at}: a run-up or coast-down turns one way")]
    NotIncreasing {
        /// `mesh phase` or `time`.
        what: &'static str,
        /// The instant (0-based).
        at: usize,
    },
    /// Too short for one window.
    #[error("the record turns {meshes:.1} meshes; a window of the order analysis needs {needed}")]
    TooShort {
        /// Mesh cycles in the record.
        meshes: f64,
        /// Mesh cycles a window needs.
        needed: usize,
    },
    /// A value that is not finite.
    #[error("{what} is not finite at instant {at}")]
    NotFinite {
        /// What.
        what: String,
        /// The instant.
        at: usize,
    },
}

/// Amplitudes `2·|X_k|/N` of `x` (its mean taken off) for bins `0..bins`.
fn amplitudes(
    planner: &mut rustfft::FftPlanner<f64>,
    x: &[f64],
    bins: usize,
    buf: &mut Vec<rustfft::num_complex::Complex<f64>>,
) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return vec![0.0; bins];
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    buf.clear();
    buf.extend(
        x.iter()
            .map(|&v| rustfft::num_complex::Complex::new(v - mean, 0.0)),
    );
    planner.plan_fft_forward(n).process(buf);
    (0..bins)
        .map(|k| buf.get(k).map_or(0.0, |c| 2.0 * c.norm() / n as f64))
        .collect()
}

/// The value of `y` (known at increasing `x`) at `at`, by the cubic
/// through the four nearest points (Catmull–Rom in `x`; linear at the
/// ends); `hint` is where the search starts and is moved on.
fn cubic_at(x: &[f64], y: &[f64], at: f64, hint: &mut usize) -> f64 {
    let n = x.len();
    let mut i = (*hint).min(n.saturating_sub(2));
    while i + 1 < n - 1 && x[i + 1] < at {
        i += 1;
    }
    while i > 0 && x[i] > at {
        i -= 1;
    }
    *hint = i;
    let (x1, x2) = (x[i], x[i + 1]);
    let h = x2 - x1;
    let u = if h > 0.0 { (at - x1) / h } else { 0.0 };
    if i == 0 || i + 2 >= n {
        return y[i] + (y[i + 1] - y[i]) * u;
    }
    // Tangents from the neighbours, scaled to this interval's length.
    let m1 = (y[i + 1] - y[i - 1]) / (x[i + 1] - x[i - 1]) * h;
    let m2 = (y[i + 2] - y[i]) / (x[i + 2] - x[i]) * h;
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * y[i]
        + (u3 - 2.0 * u2 + u) * m1
        + (-2.0 * u3 + 3.0 * u2) * y[i + 1]
        + (u3 - u2) * m2
}

/// Mesh cycles in a window: [`WINDOW_MESHES`], or with `pinion_teeth`
/// known the fewest whole pinion revolutions holding at least as many.
pub fn window_meshes(pinion_teeth: Option<u32>) -> usize {
    match pinion_teeth {
        Some(z) if z > 0 => (z as usize) * WINDOW_MESHES.div_ceil(z as usize),
        _ => WINDOW_MESHES,
    }
}

/// The order analysis of a record: `time_s` the instants (s),
/// `mesh_cycles` the mesh phase at each (cycles turned from the start,
/// increasing), `signals` the signals at the instants, in windows of
/// `window_meshes` mesh cycles (see [`window_meshes`]).
pub fn analyse(
    time_s: &[f64],
    mesh_cycles: &[f64],
    signals: &[Signal<'_>],
    window_meshes: usize,
) -> Result<OrderAnalysis, OrderError> {
    let window_meshes = window_meshes.max(1);
    let n = time_s.len();
    let check = |what: &str, v: &[f64]| -> Result<(), OrderError> {
        if v.len() != n {
            return Err(OrderError::Lengths {
                what: what.to_string(),
                found: v.len(),
                expected: n,
            });
        }
        match v.iter().position(|x| !x.is_finite()) {
            Some(at) => Err(OrderError::NotFinite {
                what: what.to_string(),
                at,
            }),
            None => Ok(()),
        }
    };
    check("the mesh phase", mesh_cycles)?;
    check("the time", time_s)?;
    for s in signals {
        check(s.name, s.values)?;
    }
    for i in 1..n {
        if mesh_cycles[i] <= mesh_cycles[i - 1] {
            return Err(OrderError::NotIncreasing {
                what: "mesh phase",
                at: i,
            });
        }
        if time_s[i] <= time_s[i - 1] {
            return Err(OrderError::NotIncreasing {
                what: "time",
                at: i,
            });
        }
    }
    let turned = if n > 1 {
        mesh_cycles[n - 1] - mesh_cycles[0]
    } else {
        0.0
    };
    if turned < window_meshes as f64 {
        return Err(OrderError::TooShort {
            meshes: turned,
            needed: window_meshes,
        });
    }
    // Window starts equally spaced in time (so that a linear ramp's speed
    // axis is linear too), half the shortest window apart, or spread
    // evenly when there would be too many; each window a whole
    // `window_meshes` of phase from its start.
    let span = window_meshes as f64;
    let mut hint = 0usize;
    let mut time_at = |phase: f64| cubic_at(mesh_cycles, time_s, phase, &mut hint);
    let (p0, p_end) = (mesh_cycles[0], mesh_cycles[n - 1]);
    let (t_first, t_last) = (time_s[0], time_at(p_end - span));
    let shortest = (time_at(p0 + span) - t_first).min(time_s[n - 1] - t_last);
    let room = (t_last - t_first).max(0.0);
    let mut windows = if shortest > 0.0 {
        (room / (0.5 * shortest)).floor() as usize + 1
    } else {
        1
    };
    windows = windows.clamp(1, MAX_WINDOWS.max(1));
    let step_s = if windows > 1 {
        room / (windows - 1) as f64
    } else {
        0.0
    };
    let per_window = window_meshes * SAMPLES_PER_MESH;
    let order_bins = (MAX_ORDER * window_meshes as f64).round() as usize + 1;
    let orders: Vec<f64> = (0..order_bins)
        .map(|k| k as f64 / window_meshes as f64)
        .collect();
    let mut planner = rustfft::FftPlanner::new();
    let mut buf = Vec::with_capacity(per_window);
    let mut speeds_hz = Vec::with_capacity(windows);
    let mut window_start_s = Vec::with_capacity(windows);
    // Each window's start phase and instants in time, and its speed.
    let mut spans = Vec::with_capacity(windows);
    let mut hint_p = 0usize;
    let mut hint_t = 0usize;
    for w in 0..windows {
        let t0 = t_first + w as f64 * step_s;
        let start = if w == 0 {
            p0
        } else {
            cubic_at(time_s, mesh_cycles, t0, &mut hint_p).min(p_end - span)
        };
        let t1 = cubic_at(mesh_cycles, time_s, start + span, &mut hint_t);
        speeds_hz.push(span / (t1 - t0));
        window_start_s.push(t0);
        let i0 = time_s.partition_point(|&t| t < t0);
        let i1 = time_s.partition_point(|&t| t < t1);
        spans.push((start, i0, i1.max(i0 + 1)));
    }
    // The waterfall's frequencies: to the top order at the top speed, at
    // the resolution of the longest window.
    let longest_s = window_start_s
        .iter()
        .zip(&speeds_hz)
        .map(|(_, f)| span / f)
        .fold(0.0, f64::max);
    let top_hz = speeds_hz.iter().cloned().fold(0.0, f64::max) * MAX_ORDER;
    let df = if longest_s > 0.0 {
        1.0 / longest_s
    } else {
        1.0
    };
    let df = df.max(top_hz / (MAX_FREQUENCY_BINS - 1) as f64);
    let freq_bins = (top_hz / df).ceil() as usize + 1;
    let frequencies_hz: Vec<f64> = (0..freq_bins).map(|k| k as f64 * df).collect();
    let mut out_signals = Vec::with_capacity(signals.len());
    let mut angle = vec![0.0; per_window];
    for s in signals {
        let mut order_amplitude = Vec::with_capacity(windows * order_bins);
        let mut frequency_amplitude = Vec::with_capacity(windows * freq_bins);
        let mut tracks = vec![Vec::with_capacity(windows); TRACKED_ORDERS.len()];
        let mut hint = 0usize;
        for &(start, i0, i1) in &spans {
            for (k, a) in angle.iter_mut().enumerate() {
                let at = start + k as f64 / SAMPLES_PER_MESH as f64;
                *a = cubic_at(mesh_cycles, s.values, at, &mut hint);
            }
            let amps = amplitudes(&mut planner, &angle, order_bins, &mut buf);
            for (t, &o) in tracks.iter_mut().zip(&TRACKED_ORDERS) {
                let k = (o * window_meshes as f64).round() as usize;
                t.push(amps.get(k).copied().unwrap_or(0.0));
            }
            order_amplitude.extend(amps);
            // The same stretch in time, at this window's own resolution,
            // read onto the common frequencies.
            let slice = &s.values[i0.min(n)..i1.min(n)];
            let m = slice.len();
            let dt = if m > 1 {
                (time_s[i1.min(n) - 1] - time_s[i0]) / (m - 1) as f64
            } else {
                1.0
            };
            let own = amplitudes(&mut planner, slice, m / 2 + 1, &mut buf);
            let own_df = 1.0 / (m as f64 * dt);
            for &f in &frequencies_hz {
                let k = (f / own_df).round() as usize;
                frequency_amplitude.push(own.get(k).copied().unwrap_or(0.0));
            }
        }
        out_signals.push(SignalOrders {
            name: s.name.to_string(),
            order_amplitude,
            frequency_amplitude,
            tracks,
        });
    }
    Ok(OrderAnalysis {
        speeds_hz,
        window_start_s,
        window_meshes,
        orders,
        frequencies_hz,
        tracked_orders: TRACKED_ORDERS.to_vec(),
        signals: out_signals,
    })
}

/// The mesh phase (cycles from the first instant) of a record whose mesh
/// frequency `mesh_hz` is known at instants `time_s`: the integral of the
/// frequency by trapezoids (exact for a frequency that ramps linearly
/// between instants).
pub fn phase_of_frequency(time_s: &[f64], mesh_hz: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(time_s.len());
    let mut phase = 0.0;
    for i in 0..time_s.len().min(mesh_hz.len()) {
        if i > 0 {
            phase += 0.5 * (mesh_hz[i] + mesh_hz[i - 1]) * (time_s[i] - time_s[i - 1]);
        }
        out.push(phase);
    }
    out
}

/// The mesh phase of a record with a once-per-mesh tachometer: the times
/// of the pulses' rising edges (where `tacho` first exceeds half its range
/// after being below it) are whole meshes, and the phase between them is
/// interpolated linearly in time. Before the first and after the last
/// pulse the nearest interval's rate is used.
pub fn phase_of_tacho(time_s: &[f64], tacho: &[f64]) -> Vec<f64> {
    let (lo, hi) = tacho
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let mid = 0.5 * (lo + hi);
    let mut edges = Vec::new();
    for i in 1..tacho.len().min(time_s.len()) {
        if tacho[i - 1] < mid && tacho[i] >= mid {
            // The crossing, between the two instants.
            let u = (mid - tacho[i - 1]) / (tacho[i] - tacho[i - 1]);
            edges.push(time_s[i - 1] + u * (time_s[i] - time_s[i - 1]));
        }
    }
    if edges.len() < 2 {
        return vec![0.0; time_s.len()];
    }
    let mut out = Vec::with_capacity(time_s.len());
    let mut e = 0usize;
    for &t in time_s {
        while e + 2 < edges.len() && t > edges[e + 1] {
            e += 1;
        }
        let (a, b) = (edges[e], edges[e + 1]);
        out.push(e as f64 + (t - a) / (b - a));
    }
    // From the first instant.
    let first = out.first().copied().unwrap_or(0.0);
    out.iter().map(|p| p - first).collect()
}

/// A table of numbers read from a file: column names and values, every
/// column as long as the others.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column names, as in the header.
    pub names: Vec<String>,
    /// Values, column-major.
    pub columns: Vec<Vec<f64>>,
}

impl Table {
    /// The values of the column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}

/// How the mesh phase of a table is known.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseSource {
    /// Integrated from a `mesh_frequency_hz` column.
    MeshFrequency,
    /// From the rising edges of a once-per-mesh pulse column.
    Tacho(String),
}

/// The column of a table's mesh frequency.
pub const MESH_FREQUENCY_COLUMN: &str = "mesh_frequency_hz";
/// The column of a table's time.
pub const TIME_COLUMN: &str = "time_s";
/// The column whose zeros are the teeth apart, when a table has it.
pub const CONTACT_FORCE_COLUMN: &str = "contact_force_n";

/// A run-up read from a table (measured on a rig, or a simulation's own
/// trace) and analysed as a simulated one is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRunup {
    /// The file it was read from, as given.
    pub source: String,
    /// How its mesh phase is known.
    pub phase: PhaseSource,
    /// Instants analysed.
    pub instants: usize,
    /// Mesh frequency at the first and the last instant (Hz).
    pub from_hz: f64,
    /// Mesh frequency at the last instant (Hz).
    pub to_hz: f64,
    /// Pinion teeth, when given (windows of whole pinion revolutions, and
    /// the speed in rpm).
    pub pinion_teeth: Option<u32>,
    /// The bands where the teeth were apart (Hz, in the order met), from a
    /// `contact_force_n` column: `None` when the table has none.
    pub bounce_bands_hz: Option<Vec<[f64; 2]>>,
    /// The order analysis of the chosen signals.
    pub orders: OrderAnalysis,
}

/// Why a table cannot be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TableError {
    /// A column needed is not there.
    #[error("has no column {wanted}; its columns are {found}")]
    MissingColumn {
        /// What was looked for.
        wanted: String,
        /// The columns it has.
        found: String,
    },
    /// A signal's name ends in no unit.
    #[error("column {0}: a signal's name must end in its unit (contact_force_n, accel_m_s2, ...)")]
    NoUnit(String),
    /// No signals to analyse.
    #[error("has no signal columns with a unit in their names besides time_s, the mesh frequency and the tacho")]
    NoSignals,
    /// The analysis refused the record.
    #[error(transparent)]
    Orders(#[from] OrderError),
}

/// The order analysis of `table`: time from [`TIME_COLUMN`], the phase
/// from `tacho` (a once-per-mesh pulse column) when given, else from
/// [`MESH_FREQUENCY_COLUMN`], else from a column whose name starts with
/// `tacho`; the `signals` named, or every other column whose name ends in
/// a unit (the step count, rpm and tooth numbers left out).
pub fn analyse_table(
    table: &Table,
    source: &str,
    signals: &[String],
    tacho: Option<&str>,
    pinion_teeth: Option<u32>,
) -> Result<TableRunup, TableError> {
    let listed = || table.names.join(", ");
    let need = |name: &str| {
        table.column(name).ok_or_else(|| TableError::MissingColumn {
            wanted: name.to_string(),
            found: listed(),
        })
    };
    let time_s = need(TIME_COLUMN)?;
    let tacho_name = tacho.map(str::to_string).or_else(|| {
        table
            .column(MESH_FREQUENCY_COLUMN)
            .is_none()
            .then(|| {
                table
                    .names
                    .iter()
                    .find(|n| n.to_ascii_lowercase().starts_with("tacho"))
                    .cloned()
            })
            .flatten()
    });
    let (phase, mesh_cycles) = match &tacho_name {
        Some(t) => (
            PhaseSource::Tacho(t.clone()),
            phase_of_tacho(time_s, need(t)?),
        ),
        None => {
            let hz = table.column(MESH_FREQUENCY_COLUMN).ok_or_else(|| {
                TableError::MissingColumn {
                    wanted: format!("{MESH_FREQUENCY_COLUMN} (or a once-per-mesh tacho column, named with --tacho)"),
                    found: listed(),
                }
            })?;
            (PhaseSource::MeshFrequency, phase_of_frequency(time_s, hz))
        }
    };
    let skip = |n: &str| {
        n == TIME_COLUMN
            || n == MESH_FREQUENCY_COLUMN
            || Some(n) == tacho_name.as_deref()
            || n == "step"
            || n.ends_with("_rpm")
            || n.ends_with("_tooth")
    };
    let chosen: Vec<String> = if signals.is_empty() {
        table
            .names
            .iter()
            .filter(|n| !skip(n) && describe_signal(n).is_some())
            .cloned()
            .collect()
    } else {
        signals.to_vec()
    };
    if chosen.is_empty() {
        return Err(TableError::NoSignals);
    }
    let mut picked = Vec::with_capacity(chosen.len());
    for name in &chosen {
        if describe_signal(name).is_none() {
            return Err(TableError::NoUnit(name.clone()));
        }
        picked.push(Signal {
            name: name.as_str(),
            values: need(name)?,
        });
    }
    let window = window_meshes(pinion_teeth);
    let orders = analyse(time_s, &mesh_cycles, &picked, window)?;
    // The frequency at each instant, from the phase.
    let n = time_s.len();
    let hz_at = |i: usize| -> f64 {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        if b > a {
            (mesh_cycles[b] - mesh_cycles[a]) / (time_s[b] - time_s[a])
        } else {
            0.0
        }
    };
    let bounce_bands_hz = table
        .column(CONTACT_FORCE_COLUMN)
        .map(|force| apart_bands(&mesh_cycles, force, &hz_at));
    Ok(TableRunup {
        source: source.to_string(),
        phase,
        instants: n,
        from_hz: hz_at(0),
        to_hz: hz_at(n - 1),
        pinion_teeth,
        bounce_bands_hz,
        orders,
    })
}

/// The bands (Hz) where `force_n` is zero or below (the teeth apart): each
/// from the frequency at the first instant apart to the one at the first
/// instant back in contact, merged with the next when fewer than
/// [`crate::sim::BAND_GAP_MESHES`] meshes of contact lie between.
fn apart_bands(
    mesh_cycles: &[f64],
    force_n: &[f64],
    hz_at: &dyn Fn(usize) -> f64,
) -> Vec<[f64; 2]> {
    let mut bands: Vec<[f64; 2]> = Vec::new();
    let mut last_end: Option<f64> = None;
    let mut start: Option<usize> = None;
    let n = force_n.len().min(mesh_cycles.len());
    for i in 0..=n {
        let apart = i < n && force_n.get(i).is_some_and(|f| *f <= 0.0);
        match (apart, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                let end = i.min(n - 1);
                let close =
                    last_end.is_some_and(|c| mesh_cycles[s] - c < crate::sim::BAND_GAP_MESHES);
                match bands.last_mut() {
                    Some(b) if close => b[1] = hz_at(end),
                    _ => bands.push([hz_at(s), hz_at(end)]),
                }
                last_end = Some(mesh_cycles[end]);
                start = None;
            }
            _ => {}
        }
    }
    bands
}

/// Units a column or signal name may end in (`_n` for newtons), and how
/// they are written.
pub const UNIT_SUFFIXES: [(&str, &str); 14] = [
    ("_m_s2", "m/s²"),
    ("_m_per_s2", "m/s²"),
    ("_m_s", "m/s"),
    ("_m_per_s", "m/s"),
    ("_um", "µm"),
    ("_mm", "mm"),
    ("_nm", "N·m"),
    ("_m", "m"),
    ("_n", "N"),
    ("_g", "g"),
    ("_pa", "Pa"),
    ("_v", "V"),
    ("_rad", "rad"),
    ("_db", "dB"),
];

/// A signal's name in words and its unit, from the unit it ends in (the
/// longest suffix first: `_nm` before `_m`)
/// (`pinion_bearing_force_n` is "pinion bearing force", "N"); `None` when
/// the name ends in no known unit.
pub fn describe_signal(name: &str) -> Option<(String, &'static str)> {
    let lower = name.to_ascii_lowercase();
    UNIT_SUFFIXES.iter().find_map(|(suffix, unit)| {
        let stem = lower.strip_suffix(suffix)?;
        (!stem.is_empty()).then(|| (stem.replace('_', " "), *unit))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear chirp of the mesh frequency with known orders: each comes
    /// back at its order and amplitude.
    #[test]
    fn known_orders_of_a_chirp_come_back() {
        let (f0, f1, seconds, dt) = (200.0, 800.0, 2.0, 2e-5);
        let n = (seconds / dt) as usize + 1;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let hz: Vec<f64> = t.iter().map(|&t| f0 + (f1 - f0) * t / seconds).collect();
        let phase: Vec<f64> = t
            .iter()
            .map(|&t| f0 * t + 0.5 * (f1 - f0) * t * t / seconds)
            .collect();
        let tau = std::f64::consts::TAU;
        let x: Vec<f64> = phase
            .iter()
            .map(|&p| 5.0 + 3.0 * (tau * p).cos() + 1.5 * (tau * 2.5 * p + 0.4).sin())
            .collect();
        let a = analyse(
            &t,
            &phase,
            &[Signal {
                name: "x_n",
                values: &x,
            }],
            WINDOW_MESHES,
        )
        .expect("analysis");
        let s = &a.signals[0];
        let bins = a.orders.len();
        for (w, row) in s.order_amplitude.chunks(bins).enumerate() {
            // The two largest bins are orders 1 and 2.5.
            let mut idx: Vec<usize> = (1..bins).collect();
            idx.sort_by(|&i, &j| row[j].total_cmp(&row[i]));
            let (o1, o2) = (a.orders[idx[0]], a.orders[idx[1]]);
            assert!((o1 - 1.0).abs() <= 0.005, "window {w}: {o1}");
            assert!((o2 - 2.5).abs() <= 0.005 * 2.5, "window {w}: {o2}");
            assert!(
                (row[idx[0]] / 3.0 - 1.0).abs() < 0.01,
                "window {w}: {}",
                row[idx[0]]
            );
            assert!(
                (row[idx[1]] / 1.5 - 1.0).abs() < 0.01,
                "window {w}: {}",
                row[idx[1]]
            );
        }
        // The speed of each window is the chirp's frequency there.
        for (w, &speed) in a.speeds_hz.iter().enumerate() {
            let mid = a.window_start_s[w] + 0.5 * WINDOW_MESHES as f64 / speed;
            let want = f0 + (f1 - f0) * mid / seconds;
            assert!(
                (speed / want - 1.0).abs() < 1e-3,
                "window {w}: {speed} against {want}"
            );
        }
        // The track of order 1 is flat at 3.
        assert!(s.tracks[0].iter().all(|&v| (v / 3.0 - 1.0).abs() < 0.01));
        // The phase from the frequency and from a tacho agree.
        let integrated = phase_of_frequency(&t, &hz);
        assert!(integrated
            .iter()
            .zip(&phase)
            .all(|(a, b)| (a - b).abs() < 1e-9));
        let tacho: Vec<f64> = phase
            .iter()
            .map(|p| if p.fract() < 0.1 { 1.0 } else { 0.0 })
            .collect();
        let from_tacho = phase_of_tacho(&t, &tacho);
        let mid = n / 2;
        assert!(
            ((from_tacho[mid] - from_tacho[0]) - (phase[mid] - phase[0])).abs() < 0.05,
            "{} against {}",
            from_tacho[mid],
            phase[mid]
        );
    }

    #[test]
    fn records_that_cannot_be_analysed_are_refused() {
        let t = [0.0, 1.0, 2.0];
        let short = analyse(&t, &[0.0, 1.0, 2.0], &[], WINDOW_MESHES);
        assert!(
            matches!(short, Err(OrderError::TooShort { .. })),
            "{short:?}"
        );
        let back = analyse(&t, &[0.0, 2.0, 1.0], &[], WINDOW_MESHES);
        assert!(
            matches!(back, Err(OrderError::NotIncreasing { .. })),
            "{back:?}"
        );
        let nan = analyse(&t, &[0.0, f64::NAN, 1.0], &[], WINDOW_MESHES);
        assert!(matches!(nan, Err(OrderError::NotFinite { .. })), "{nan:?}");
    }
}
