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
//!   [`WINDOW_MESHES`] meshes, half overlapping; each is transformed whole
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
    // Window starts, in mesh cycles from the first instant, half a window
    // apart, or spread evenly when there would be too many.
    let span = window_meshes as f64;
    let room = turned - span;
    let step = (span / 2.0).max(room / MAX_WINDOWS.max(1) as f64);
    let windows = (room / step).floor() as usize + 1;
    let per_window = window_meshes * SAMPLES_PER_MESH;
    let order_bins = (MAX_ORDER * window_meshes as f64).round() as usize + 1;
    let orders: Vec<f64> = (0..order_bins)
        .map(|k| k as f64 / window_meshes as f64)
        .collect();
    let mut planner = rustfft::FftPlanner::new();
    let mut buf = Vec::with_capacity(per_window);
    let mut speeds_hz = Vec::with_capacity(windows);
    let mut window_start_s = Vec::with_capacity(windows);
    // Each window's instants in time, and its speed.
    let mut spans = Vec::with_capacity(windows);
    let mut hint_t = 0usize;
    for w in 0..windows {
        let start = mesh_cycles[0] + w as f64 * step;
        let t0 = cubic_at(mesh_cycles, time_s, start, &mut hint_t);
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
