//! Shaft orders of a run whose teeth are numbered: the spectrum of the contact force and of the pinion
//! bearing force with the sidebands at `h·f_mesh ± n·f_shaft` of each
//! shaft picked out, and the time-synchronous average of both forces over
//! one revolution of each shaft.
//!
//! The spectrum is taken over the longest stretch after settling that is a
//! whole number of hunting periods (`lcm(Z1, Z2)` meshes; else of pinion
//! revolutions; else the whole stretch), with no window, so that every
//! shaft order falls on a bin: amplitudes `2·|X_k|/N` of the signal less
//! its mean, at `k/(N·dt)`, up to [`SPECTRUM_MESH_HARMONICS`] mesh
//! harmonics. Each sideband's amplitude is that of the bin nearest its
//! frequency.
//!
//! The revolution average folds the stretch onto the gear's angle,
//! `θ = 2π·((k/P) mod Z)/Z` for instant `k` of `P` steps per mesh (the
//! angle the tooth numbering starts from: tooth 1 of each gear on the
//! pitch line at the start of the run), in `Z·⌈P⌉` equal bins, and averages
//! each bin over the whole revolutions the stretch holds.

use serde::{Deserialize, Serialize};

use crate::config::Teeth;

/// Mesh harmonics the spectrum covers (it runs to this many times the mesh
/// frequency, and half a harmonic beyond).
pub const SPECTRUM_MESH_HARMONICS: u32 = 3;
/// Shaft orders either side of each mesh harmonic that are named.
pub const SIDEBAND_ORDERS: i32 = 3;
/// Sidebands the summary keeps, strongest first.
pub const TOP_SIDEBANDS: usize = 8;

/// One gear of the pair, for naming a shaft.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gear {
    /// The pinion (driving gear).
    Pinion,
    /// The wheel (driven gear).
    Wheel,
}

impl Gear {
    /// `pinion` or `wheel`.
    pub fn as_str(self) -> &'static str {
        match self {
            Gear::Pinion => "pinion",
            Gear::Wheel => "wheel",
        }
    }
}

/// A line of the spectrum at `harmonic·f_mesh + order·f_shaft` of one
/// shaft, with both forces' amplitudes there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sideband {
    /// How it is written: `2 f_mesh − 1 f_pinion`.
    pub label: String,
    /// The mesh harmonic it sits beside (1, 2, 3).
    pub harmonic: u32,
    /// The shaft whose orders it is counted in.
    pub shaft: Gear,
    /// Shaft orders from the mesh harmonic (−3 to 3, not 0).
    pub order: i32,
    /// Its frequency (Hz).
    pub frequency_hz: f64,
    /// Contact-force amplitude there (N).
    pub force_n: f64,
    /// Pinion-bearing-force amplitude there (N).
    pub bearing_n: f64,
}

/// A force averaged over one revolution of a gear.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Revolution {
    /// Teeth of the gear (the tooth boundaries are at `360/Z` degrees).
    pub teeth: u32,
    /// Whole revolutions averaged (0: the stretch held none).
    pub revolutions: usize,
    /// Angle of each bin's centre from tooth 1 on the pitch line (degrees).
    pub angle_deg: Vec<f64>,
    /// Average contact force in each bin (N).
    pub force_n: Vec<f64>,
    /// Average pinion bearing force in each bin (N).
    pub bearing_n: Vec<f64>,
}

/// The spectra and revolution averages of one run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ShaftAnalysis {
    /// Mesh frequency (Hz).
    pub mesh_frequency_hz: f64,
    /// Pinion shaft frequency, `f_mesh/Z1` (Hz).
    pub pinion_hz: f64,
    /// Wheel shaft frequency, `f_mesh/Z2` (Hz).
    pub wheel_hz: f64,
    /// Length of the stretch the spectrum is taken over (s).
    pub window_s: f64,
    /// What that stretch is a whole number of: `hunting periods`, `pinion
    /// revolutions`, or `samples`.
    pub window_of: String,
    /// Frequency of each bin (Hz), from 0.
    pub frequencies_hz: Vec<f64>,
    /// Contact-force amplitude of each bin (N).
    pub force_amplitude_n: Vec<f64>,
    /// Pinion-bearing-force amplitude of each bin (N).
    pub bearing_amplitude_n: Vec<f64>,
    /// The mesh harmonics and their shaft-order sidebands, every one named.
    pub lines: Vec<Sideband>,
    /// The forces over one pinion revolution.
    pub pinion_revolution: Revolution,
    /// The forces over one wheel revolution.
    pub wheel_revolution: Revolution,
}

impl ShaftAnalysis {
    /// The sidebands (not the mesh harmonics themselves), strongest
    /// contact force first, at most [`TOP_SIDEBANDS`].
    pub fn strongest_sidebands(&self) -> Vec<Sideband> {
        let mut s: Vec<Sideband> = self
            .lines
            .iter()
            .filter(|l| l.order != 0)
            .cloned()
            .collect();
        s.sort_by(|a, b| b.force_n.total_cmp(&a.force_n));
        s.truncate(TOP_SIDEBANDS);
        s
    }
}

/// Amplitude spectrum of `x` (its mean taken off): `2·|X_k|/N` for bins
/// `0..bins`.
fn amplitudes(x: &[f64], bins: usize) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<rustfft::num_complex::Complex<f64>> = x
        .iter()
        .map(|&v| rustfft::num_complex::Complex::new(v - mean, 0.0))
        .collect();
    rustfft::FftPlanner::new()
        .plan_fft_forward(n)
        .process(&mut buf);
    buf.iter()
        .take(bins.min(n / 2 + 1))
        .map(|c| 2.0 * c.norm() / n as f64)
        .collect()
}

/// The average of `x` over the revolutions of a gear of `z` teeth, `x[i]`
/// at instant `first + i` of `p` steps per mesh.
fn revolution(x: &[f64], first: u64, p: f64, z: u32) -> (usize, Vec<f64>) {
    let per_rev = f64::from(z) * p;
    let bins = (z as usize) * (p.ceil() as usize).max(1);
    let revolutions = (x.len() as f64 / per_rev).floor() as usize;
    if revolutions == 0 {
        return (0, Vec::new());
    }
    // Whole revolutions from the first instant at the start of one.
    let k0 = first as f64;
    let start = ((k0 / per_rev).ceil() * per_rev - k0).round() as usize;
    let whole = ((x.len().saturating_sub(start)) as f64 / per_rev).floor() as usize;
    let (start, whole) = if whole == 0 {
        (0, revolutions)
    } else {
        (start, whole)
    };
    let end = (start as f64 + whole as f64 * per_rev).round() as usize;
    let mut sum = vec![0.0; bins];
    let mut count = vec![0usize; bins];
    for (i, &v) in x.iter().enumerate().take(end.min(x.len())).skip(start) {
        let turns = (((first + i as u64) as f64 / p) % f64::from(z)) / f64::from(z);
        // An instant on a bin's edge (to rounding) belongs to the bin it
        // starts.
        let b = ((turns * bins as f64 + 1e-9).floor() as usize) % bins;
        sum[b] += v;
        count[b] += 1;
    }
    let avg = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect();
    (whole, avg)
}

/// The shaft orders of a run: `force_n` and `bearing_n` the contact and
/// pinion bearing forces (N) at instants `first, first + 1, …` (after
/// settling), `dt` the step (s), `steps_per_mesh` the steps of a mesh
/// cycle, `teeth` the tooth counts.
pub fn analyse(
    force_n: &[f64],
    bearing_n: &[f64],
    first: u64,
    dt: f64,
    steps_per_mesh: f64,
    teeth: Teeth,
) -> ShaftAnalysis {
    let p = steps_per_mesh;
    let mesh_hz = 1.0 / (p * dt);
    let (z1, z2) = (teeth.pinion(), teeth.wheel());
    let n = force_n.len().min(bearing_n.len());
    // The longest whole number of hunting periods, else of pinion turns.
    let hunting = teeth.hunting_meshes() as f64 * p;
    let turn = f64::from(z1) * p;
    let (len, window_of) = if n as f64 >= hunting {
        (
            ((n as f64 / hunting).floor() * hunting).round() as usize,
            "hunting periods",
        )
    } else if n as f64 >= turn {
        (
            ((n as f64 / turn).floor() * turn).round() as usize,
            "pinion revolutions",
        )
    } else {
        (n, "samples")
    };
    let len = len.min(n);
    // The last `len` instants: the most settled.
    let (f, b) = (&force_n[n - len..n], &bearing_n[n - len..n]);
    let df = if len > 0 {
        1.0 / (len as f64 * dt)
    } else {
        0.0
    };
    let top_hz = (f64::from(SPECTRUM_MESH_HARMONICS) + 0.5) * mesh_hz;
    let bins = if df > 0.0 {
        (top_hz / df).ceil() as usize + 1
    } else {
        0
    };
    let force_amplitude_n = amplitudes(f, bins);
    let bearing_amplitude_n = amplitudes(b, bins);
    let frequencies_hz: Vec<f64> = (0..force_amplitude_n.len())
        .map(|k| k as f64 * df)
        .collect();
    let at = |amps: &[f64], hz: f64| -> f64 {
        if df <= 0.0 {
            return 0.0;
        }
        let k = (hz / df).round();
        if k < 0.0 {
            return 0.0;
        }
        amps.get(k as usize).copied().unwrap_or(0.0)
    };
    let (fp, fw) = (mesh_hz / f64::from(z1), mesh_hz / f64::from(z2));
    let mut lines = Vec::new();
    for h in 1..=SPECTRUM_MESH_HARMONICS {
        let centre = f64::from(h) * mesh_hz;
        let mesh_label = if h == 1 {
            "f_mesh".to_string()
        } else {
            format!("{h} f_mesh")
        };
        lines.push(Sideband {
            label: mesh_label.clone(),
            harmonic: h,
            shaft: Gear::Pinion,
            order: 0,
            frequency_hz: centre,
            force_n: at(&force_amplitude_n, centre),
            bearing_n: at(&bearing_amplitude_n, centre),
        });
        for (gear, fs) in [(Gear::Pinion, fp), (Gear::Wheel, fw)] {
            for order in (-SIDEBAND_ORDERS..=SIDEBAND_ORDERS).filter(|&o| o != 0) {
                let hz = centre + f64::from(order) * fs;
                let sign = if order < 0 { '−' } else { '+' };
                lines.push(Sideband {
                    label: format!("{mesh_label} {sign} {} f_{}", order.abs(), gear.as_str()),
                    harmonic: h,
                    shaft: gear,
                    order,
                    frequency_hz: hz,
                    force_n: at(&force_amplitude_n, hz),
                    bearing_n: at(&bearing_amplitude_n, hz),
                });
            }
        }
    }
    let first_kept = first + (n - len) as u64;
    let rev = |z: u32| {
        let (revolutions, force) = revolution(f, first_kept, p, z);
        let (_, bearing) = revolution(b, first_kept, p, z);
        let bins = force.len();
        Revolution {
            teeth: z,
            revolutions,
            angle_deg: (0..bins)
                .map(|i| (i as f64 + 0.5) * 360.0 / bins as f64)
                .collect(),
            force_n: force,
            bearing_n: bearing,
        }
    };
    ShaftAnalysis {
        mesh_frequency_hz: mesh_hz,
        pinion_hz: fp,
        wheel_hz: fw,
        window_s: len as f64 * dt,
        window_of: window_of.to_string(),
        frequencies_hz,
        force_amplitude_n,
        bearing_amplitude_n,
        lines,
        pinion_revolution: rev(z1),
        wheel_revolution: rev(z2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn teeth(z1: i64, z2: i64) -> Teeth {
        let overrides: Vec<crate::config::Override> =
            [format!("pinion.teeth={z1}"), format!("wheel.teeth={z2}")]
                .iter()
                .map(|o| o.parse().expect("override"))
                .collect();
        crate::config::parse(
            include_str!("../../../../configs/smith-helical.toml"),
            "smith-helical.toml",
            &overrides,
        )
        .expect("design")
        .teeth()
        .expect("teeth")
    }

    /// A signal of known lines at the mesh frequency and its sidebands:
    /// each comes back at its amplitude, the revolution average shows the
    /// once-per-turn wave.
    #[test]
    fn known_sidebands_and_a_once_per_turn_wave_come_back() {
        let t = teeth(5, 7);
        let (dt, mesh) = (1e-4, 500.0); // 20 steps per mesh
        let (fp, fw) = (mesh / 5.0, mesh / 7.0);
        let n = 20 * 35 * 3; // three hunting periods
        let tau = std::f64::consts::TAU;
        let force: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                1000.0
                    + 50.0 * (tau * mesh * t).cos()
                    + 7.0 * (tau * (mesh + fp) * t).sin()
                    + 3.0 * (tau * (2.0 * mesh - 2.0 * fw) * t).cos()
                    + 11.0 * (tau * fp * t).cos()
            })
            .collect();
        let bearing = vec![0.0; n];
        let a = analyse(&force, &bearing, 0, dt, 20.0, t);
        assert_eq!(a.window_of, "hunting periods");
        let line = |label: &str| {
            a.lines
                .iter()
                .find(|l| l.label == label)
                .unwrap_or_else(|| panic!("no line {label}"))
                .force_n
        };
        assert!((line("f_mesh") - 50.0).abs() < 1e-9);
        assert!((line("f_mesh + 1 f_pinion") - 7.0).abs() < 1e-9);
        assert!((line("2 f_mesh − 2 f_wheel") - 3.0).abs() < 1e-9);
        assert!(line("f_mesh − 1 f_pinion") < 1e-9);
        let top = a.strongest_sidebands();
        assert_eq!(top[0].label, "f_mesh + 1 f_pinion");
        assert_eq!(top[1].label, "2 f_mesh − 2 f_wheel");
        // Over a pinion turn a once-per-turn wave stays and a wheel order
        // averages out (21 pinion turns are 15 wheel turns).
        let once: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                1000.0 + 11.0 * (tau * fp * t).cos() + 3.0 * (tau * fw * t).cos()
            })
            .collect();
        let a = analyse(&once, &bearing, 0, dt, 20.0, t);
        let r = &a.pinion_revolution;
        assert_eq!(r.revolutions, 21);
        assert_eq!(r.force_n.len(), 5 * 20);
        for (angle, f) in r.angle_deg.iter().zip(&r.force_n) {
            // Bins are a step wide: the wave at the bin's first instant.
            let start = angle.to_radians() - std::f64::consts::PI / r.force_n.len() as f64;
            assert!(
                (f - (1000.0 + 11.0 * start.cos())).abs() < 1e-6,
                "{angle}: {f}"
            );
        }
        let w = &a.wheel_revolution;
        assert_eq!(w.revolutions, 15);
    }
}
