//! The book's peak-to-peak bearing-force measure from the spectrum of the
//! pinion displacement: `max_{m≥1}|X_m|` of the window's DFT.
//!
//! A run's caller knows where the strong components should be: the mesh
//! frequency and its harmonics, and the natural frequencies of the pair.
//! So the bins near those are evaluated first, directly, and Parseval's
//! theorem says whether any other bin could beat the largest of them:
//! the energy not accounted for by the evaluated bins bounds every other
//! bin. When that bound proves the maximum, no transform is needed; when it
//! does not (a bouncing pair whose energy is spread), the whole spectrum is
//! computed by FFT. Either way the result is the maximum over all bins.
//!
//! The windows are odd lengths with large prime factors (the book's 7901 at
//! 50 Hz is prime), so a general FFT spends most of its time planning
//! lengths it will use a single time. Only magnitudes are needed, and
//! Bluestein's identity gives them from one circular convolution of
//! power-of-two length, whose plans all lengths share:
//! `X_m = w_m · Σ_k (x_k w_k) · conj(w_{m−k})` with the chirp
//! `w_k = exp(−iπk²/n)`, so `|X_m|` is the magnitude of that convolution.

use std::cell::RefCell;
use std::sync::{Arc, OnceLock};

use rustfft::{num_complex::Complex, Fft, FftPlanner};

#[cfg(target_arch = "x86_64")]
use crate::model::isa::Avx2;
use crate::model::isa::Isa;

/// Lengths whose prime factors are all at most this are transformed
/// directly; rustfft plans and runs those fast.
const SMOOTH_FACTOR_LIMIT: usize = 7;

/// Longest window sent through Bluestein's convolution. Its three buffers
/// of up to four times the window (16 bytes a value) would reach gigabytes
/// for runs of tens of millions of steps; beyond this length, where
/// planning is small beside the run itself, windows are transformed
/// directly.
const BLUESTEIN_MAX_LEN: usize = 1 << 20;

/// Whether a window of `n` samples goes through Bluestein's convolution.
fn uses_bluestein(n: usize) -> bool {
    n <= BLUESTEIN_MAX_LEN && largest_prime_factor(n) > SMOOTH_FACTOR_LIMIT
}

/// Peak-to-peak bearing force (N) from pinion displacement samples `x_um`
/// (µm) and support stiffness `support_n_per_um` (N/µm):
/// `k·4·max_{m≥1}|X_m| / n`, X the DFT of the samples. A harmonic's
/// amplitude is `2|X_m|/n`, so this is the peak-to-peak force of the
/// strongest non-constant harmonic, as the book computes it.
/// `expected_cycles_per_sample` are the frequencies (cycles per sample,
/// that is Hz × time step) where the strongest components are likely,
/// likeliest first; they
/// make the calculation faster when right and cost little when wrong, and
/// never change the result.
pub fn bearing_force_pp_n(
    x_um: &[f64],
    support_n_per_um: f64,
    expected_cycles_per_sample: &[f64],
) -> f64 {
    let n = x_um.len();
    if n < 2 {
        return 0.0;
    }
    support_n_per_um * 4.0 * peak_magnitude(x_um, expected_cycles_per_sample) / n as f64
}

/// `max_{1≤m<n} |X_m|`, X the DFT of `x` (two samples at least): from the
/// bins near `expected_cycles_per_sample` where Parseval's bound proves
/// that no other bin is larger, else from the whole spectrum.
pub fn peak_magnitude(x: &[f64], expected_cycles_per_sample: &[f64]) -> f64 {
    match certified_peak(x, expected_cycles_per_sample) {
        Some(peak) => peak,
        None => spectrum_peak(x),
    }
}

/// `max_{1≤m<n} |X_m|` from the whole spectrum (by FFT).
pub fn spectrum_peak(x: &[f64]) -> f64 {
    if uses_bluestein(x.len()) {
        bluestein_peak(x)
    } else {
        direct_peak(x)
    }
}

/// Bins taken on each side of an expected frequency's bin: the window is
/// rarely a whole number of its periods, so a component leaks into the
/// bins around it.
const BINS_AROUND_EXPECTED: usize = 3;

/// The lowest bins, always evaluated: slow drifts and start-up transients
/// put their energy there.
const LOW_BINS: usize = 8;

/// Most bins evaluated directly; beyond this an FFT is cheaper.
const MAX_DIRECT_BINS: usize = 96;

/// The peak magnitude from the bins near the expected frequencies, when
/// Parseval's theorem proves it is the maximum over all bins; `None` when
/// it cannot (the caller then transforms the whole window).
///
/// With `y = x − mean`, `Σ_{m=1}^{n−1}|X_m|² = n·Σy² − (Σy)²`, and the
/// bins of a real signal pair up as `|X_m| = |X_{n−m}|`. If the evaluated
/// bins (each standing for its pair; the Nyquist bin, when there is one, is
/// always evaluated) leave energy `R`, every other pair holds at most `R`,
/// so no other bin exceeds `sqrt(R/2)`. When that is below the largest
/// evaluated bin, the largest evaluated bin is the answer. Candidates are
/// evaluated four at a time, the likeliest first (around the first
/// expected frequency, then the lowest bins, then around the others), and
/// the bound is tested after each four, so a clear peak is proved early.
fn certified_peak(x: &[f64], expected_cycles_per_sample: &[f64]) -> Option<f64> {
    let n = x.len();
    if n < 2 {
        return Some(0.0);
    }
    let half = n / 2;
    // Bins `1..=n/2` other than the Nyquist bin, which is summed apart.
    let last = if n % 2 == 0 { half - 1 } else { half };
    let around = |nu: f64| {
        // The bins around frequency ν, folded into 1..=n/2.
        let folded = (nu.abs() * n as f64) % n as f64;
        let centre = if folded > half as f64 {
            n as f64 - folded
        } else {
            folded
        };
        if !centre.is_finite() {
            return None;
        }
        let lo = (centre.floor() as usize).saturating_sub(BINS_AROUND_EXPECTED);
        let hi = centre.ceil() as usize + BINS_AROUND_EXPECTED;
        Some(lo.max(1)..=hi.min(last))
    };
    // Likeliest first: around the first expected frequency, the lowest
    // bins, then around the other expected frequencies; each bin once.
    let (first, others) =
        expected_cycles_per_sample.split_at(expected_cycles_per_sample.len().min(1));
    let mut chosen = vec![false; last + 1];
    let mut bins: Vec<usize> = first
        .iter()
        .map(|&nu| around(nu))
        .chain([Some(1..=LOW_BINS.min(last))])
        .chain(others.iter().map(|&nu| around(nu)))
        .flatten()
        .flatten()
        .filter(|&m| !std::mem::replace(&mut chosen[m], true))
        .collect();
    if last <= 2 * bins.len() && last <= 2 * MAX_DIRECT_BINS {
        // Nearly every bin is wanted anyway: take them all.
        bins = (1..=last).collect();
    } else if bins.len() > MAX_DIRECT_BINS {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let y: Vec<f64> = x.iter().map(|&v| v - mean).collect();
    let (sum, sum_sq) = y.iter().fold((0.0, 0.0), |(s, q), &v| (s + v, q + v * v));
    let energy = n as f64 * sum_sq - sum * sum;
    // Rounding in the sums is far below this margin (about n·ε of the
    // energy at worst).
    let margin = energy * (1e-9f64).max(16.0 * n as f64 * f64::EPSILON);
    let (mut accounted, mut largest) = (0.0, 0.0f64);
    if n % 2 == 0 {
        // X_{n/2} = Σ (−1)^k y_k, real, and unpaired.
        let nyquist: f64 = y
            .chunks(2)
            .map(|p| p[0] - p.get(1).copied().unwrap_or(0.0))
            .sum();
        accounted = nyquist * nyquist;
        largest = accounted;
    }
    let proved =
        |accounted: f64, largest: f64| largest > 0.0 && energy - accounted + margin < 2.0 * largest;
    if proved(accounted, largest) {
        return Some(largest.sqrt());
    }
    for group in bins.chunks(LANES) {
        let powers = group_powers(&y, group);
        for &p in &powers[..group.len()] {
            accounted += 2.0 * p;
            largest = largest.max(p);
        }
        if proved(accounted, largest) {
            return Some(largest.sqrt());
        }
    }
    None
}

/// Bins evaluated together, one per vector lane.
const LANES: usize = 4;

/// Samples per block: within a block each bin's twiddles come from a
/// small table, and blocks are joined by one complex product each.
const BLOCK: usize = 64;

/// Blocks between exact evaluations of a bin's block phase; in between it
/// advances by one complex product per block (within about 1e-14).
const PHASE_ANCHOR_EVERY: usize = 32;

/// `exp(−2πi·r/n)` as (real, imaginary), `r` reduced exactly modulo `n`
/// first so that the angle stays within (−π, π].
fn unit_root(r: u64, n: u64) -> (f64, f64) {
    let r = r % n;
    let r = if 2 * r > n {
        r as f64 - n as f64
    } else {
        r as f64
    };
    let (s, c) = (2.0 * std::f64::consts::PI * r / n as f64).sin_cos();
    (c, -s)
}

/// `|Y_m|²` for each bin `m` of `group` (at most four, each below
/// `y.len()`; unused lanes are zero), Y the DFT of `y`, evaluated directly:
/// `Y_m = Σ_b p_b Σ_j y_{bB+j} u_j` with the block phase
/// `p_b = exp(−2πi·m·bB/n)` and the in-block twiddle `u_j = exp(−2πi·m·j/n)`.
fn group_powers(y: &[f64], group: &[usize]) -> [f64; LANES] {
    match Isa::detect() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2(proof) => group_powers_avx2(proof, y, group),
        Isa::Portable => group_powers_lanes(y, group),
    }
}

/// [`group_powers`] compiled for AVX2 (the four bins in one vector; no
/// fused multiply-adds, so the same bits as the portable build); `proof`
/// shows the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
fn group_powers_avx2(proof: Avx2, y: &[f64], group: &[usize]) -> [f64; LANES] {
    #[target_feature(enable = "avx2")]
    fn compiled(y: &[f64], group: &[usize]) -> [f64; LANES] {
        group_powers_lanes(y, group)
    }
    let _ = proof;
    // SAFETY: `proof` is an `Avx2` token, which only `Isa::detect` makes,
    // after checking that the CPU supports AVX2.
    unsafe { compiled(y, group) }
}

#[inline(always)]
#[allow(clippy::needless_range_loop)] // indexed lane loops vectorise here
fn group_powers_lanes(y: &[f64], group: &[usize]) -> [f64; LANES] {
    let mut out = [0.0; LANES];
    if group.is_empty() {
        return out;
    }
    let n = y.len() as u64;
    // Unused lanes repeat the group's last bin.
    let m: [u64; LANES] = std::array::from_fn(|l| group[l.min(group.len() - 1)] as u64);
    let mut u_re = [[0.0f64; LANES]; BLOCK];
    let mut u_im = [[0.0f64; LANES]; BLOCK];
    for l in 0..LANES {
        let (c1, s1) = unit_root(m[l], n);
        let (mut c, mut s) = (1.0, 0.0);
        for j in 0..BLOCK {
            u_re[j][l] = c;
            u_im[j][l] = s;
            (c, s) = (c * c1 - s * s1, c * s1 + s * c1);
        }
    }
    let mut step = [(0.0, 0.0); LANES];
    for l in 0..LANES {
        step[l] = unit_root(m[l] * BLOCK as u64, n);
    }
    let mut p_re = [0.0f64; LANES];
    let mut p_im = [0.0f64; LANES];
    let mut t_re = [0.0f64; LANES];
    let mut t_im = [0.0f64; LANES];
    for (b, block) in y.chunks(BLOCK).enumerate() {
        if b % PHASE_ANCHOR_EVERY == 0 {
            for l in 0..LANES {
                (p_re[l], p_im[l]) = unit_root(m[l] * (b * BLOCK) as u64, n);
            }
        }
        // Four partial sums per lane, so that the additions overlap.
        let mut a_re = [[0.0f64; LANES]; 4];
        let mut a_im = [[0.0f64; LANES]; 4];
        let quads = block.chunks_exact(4);
        let rest = quads.remainder();
        for (q, quad) in quads.enumerate() {
            for (i, &v) in quad.iter().enumerate() {
                let j = 4 * q + i;
                for l in 0..LANES {
                    a_re[i][l] += v * u_re[j][l];
                    a_im[i][l] += v * u_im[j][l];
                }
            }
        }
        let done = block.len() - rest.len();
        for (i, &v) in rest.iter().enumerate() {
            for l in 0..LANES {
                a_re[i][l] += v * u_re[done + i][l];
                a_im[i][l] += v * u_im[done + i][l];
            }
        }
        for l in 0..LANES {
            let s_re = (a_re[0][l] + a_re[1][l]) + (a_re[2][l] + a_re[3][l]);
            let s_im = (a_im[0][l] + a_im[1][l]) + (a_im[2][l] + a_im[3][l]);
            t_re[l] += s_re * p_re[l] - s_im * p_im[l];
            t_im[l] += s_re * p_im[l] + s_im * p_re[l];
            let (c, s) = step[l];
            (p_re[l], p_im[l]) = (p_re[l] * c - p_im[l] * s, p_re[l] * s + p_im[l] * c);
        }
    }
    for l in 0..group.len() {
        out[l] = t_re[l] * t_re[l] + t_im[l] * t_im[l];
    }
    out
}

/// The power-of-two convolution length for a window of `n` samples.
fn bluestein_len(n: usize) -> usize {
    (2 * n - 1).next_power_of_two()
}

/// Largest prime factor of `n` (1 for 1).
fn largest_prime_factor(mut n: usize) -> usize {
    let mut largest = 1;
    let mut p = 2;
    while p * p <= n {
        while n % p == 0 {
            largest = p;
            n /= p;
        }
        p += 1;
    }
    largest.max(n)
}

/// A forward plan of length `len`. Power-of-two plans (the Bluestein
/// sizes, which every window shares) are made once per process, each size
/// on its own so that threads planning different sizes do not wait for one
/// another; other lengths are cached per thread.
fn plan(len: usize) -> Arc<dyn Fft<f64>> {
    const SIZES: usize = usize::BITS as usize;
    static POW2: [OnceLock<Arc<dyn Fft<f64>>>; SIZES] = [const { OnceLock::new() }; SIZES];
    thread_local! {
        static PLANNER: RefCell<FftPlanner<f64>> = RefCell::new(FftPlanner::new());
    }
    if len.is_power_of_two() {
        POW2[len.trailing_zeros() as usize]
            .get_or_init(|| FftPlanner::new().plan_fft_forward(len))
            .clone()
    } else {
        PLANNER.with(|p| p.borrow_mut().plan_fft_forward(len))
    }
}

/// Per-thread work buffers, kept between windows.
#[derive(Default)]
struct Buffers {
    signal: Vec<Complex<f64>>,
    kernel: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

thread_local! {
    static BUFFERS: RefCell<Buffers> = RefCell::new(Buffers::default());
}

fn max_norm_sqr(values: &[Complex<f64>]) -> f64 {
    values.iter().map(|c| c.norm_sqr()).fold(0.0, f64::max)
}

/// A plain FFT of the whole window.
fn direct_peak(x: &[f64]) -> f64 {
    let n = x.len();
    let fft = plan(n);
    BUFFERS.with(|b| {
        let b = &mut *b.borrow_mut();
        b.signal.clear();
        b.signal.extend(x.iter().map(|&v| Complex::new(v, 0.0)));
        b.scratch
            .resize(fft.get_inplace_scratch_len(), Complex::default());
        fft.process_with_scratch(&mut b.signal, &mut b.scratch);
        max_norm_sqr(&b.signal[1..]).sqrt()
    })
}

/// Samples between exact evaluations of the chirp; in between it advances
/// by two complex products per sample, within about 1e-14.
const CHIRP_ANCHOR_EVERY: usize = 32;

/// `exp(−iπ·r/n)` for an integer `r`, reduced exactly modulo `2n` first so
/// that the angle stays within (−π, π].
fn chirp_root(r: u64, n: usize) -> Complex<f64> {
    let two_n = 2 * n as u64;
    let r = r % two_n;
    let r = if r > n as u64 {
        r as f64 - two_n as f64
    } else {
        r as f64
    };
    let (s, c) = (r * std::f64::consts::PI / n as f64).sin_cos();
    Complex::new(c, -s)
}

/// Bluestein's chirp convolution at the next power of two of at least
/// `2n − 1`. Only forward transforms are used: the inverse transform of a
/// sequence at index `j` is its forward transform at `−j` divided by the
/// length, and only magnitudes are wanted.
fn bluestein_peak(x: &[f64]) -> f64 {
    let n = x.len();
    let m = bluestein_len(n);
    let fft = plan(m);
    BUFFERS.with(|b| {
        let b = &mut *b.borrow_mut();
        b.signal.clear();
        b.signal.resize(m, Complex::default());
        b.kernel.clear();
        b.kernel.resize(m, Complex::default());
        // w_k = exp(−iπk²/n), advanced as w_{k+1} = w_k·d_k with
        // d_k = exp(−iπ(2k+1)/n) and d_{k+1} = d_k·exp(−2πi/n).
        let turn = chirp_root(2, n);
        let mut w = Complex::default();
        let mut d = Complex::default();
        for (k, &xk) in x.iter().enumerate() {
            if k % CHIRP_ANCHOR_EVERY == 0 {
                let k = k as u64;
                w = chirp_root(k * k, n);
                d = chirp_root(2 * k + 1, n);
            }
            b.signal[k] = w * xk;
            // The kernel holds conj(w_k) at ±k.
            let conj = w.conj();
            b.kernel[k] = conj;
            if k > 0 {
                b.kernel[m - k] = conj;
            }
            w *= d;
            d *= turn;
        }
        b.scratch
            .resize(fft.get_inplace_scratch_len(), Complex::default());
        fft.process_with_scratch(&mut b.signal, &mut b.scratch);
        fft.process_with_scratch(&mut b.kernel, &mut b.scratch);
        for (s, k) in b.signal.iter_mut().zip(&b.kernel) {
            *s *= *k;
        }
        fft.process_with_scratch(&mut b.signal, &mut b.scratch);
        // |X_j| = |FFT(product)_{m−j}| / m for 1 ≤ j < n (|w_j| = 1).
        max_norm_sqr(&b.signal[m - n + 1..]).sqrt() / m as f64
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// `max_{1≤m<n} |X_m|` by the definition, O(n²).
    fn plain_dft_peak(x: &[f64]) -> f64 {
        let n = x.len();
        (1..n)
            .map(|m| {
                let (mut re, mut im) = (0.0, 0.0);
                for (k, &v) in x.iter().enumerate() {
                    let a = -TAU * ((m * k) % n) as f64 / n as f64;
                    re += v * a.cos();
                    im += v * a.sin();
                }
                re.hypot(im)
            })
            .fold(0.0, f64::max)
    }

    /// `Σ_i a_i·cos(2π f_i k)` plus an offset, for tones `(a_i, f_i)` in
    /// cycles per sample.
    fn tones(n: usize, offset: f64, tones: &[(f64, f64)]) -> Vec<f64> {
        (0..n)
            .map(|k| {
                offset
                    + tones
                        .iter()
                        .map(|&(a, f)| a * (TAU * f * k as f64).cos())
                        .sum::<f64>()
            })
            .collect()
    }

    #[test]
    fn pure_tone_gives_twice_its_peak_to_peak_in_force() {
        // x = 3 sin(2π·5k/n): |X_5| = 3n/2, so the measure is k·4·1.5 = 6k.
        for n in [400, 401, 7901] {
            let x: Vec<f64> = (0..n)
                .map(|k| 10.0 + 3.0 * (TAU * 5.0 * k as f64 / n as f64).sin())
                .collect();
            for expected in [&[][..], &[5.0 / n as f64], &[0.3]] {
                let pp = bearing_force_pp_n(&x, 20.0, expected);
                assert!((pp - 120.0).abs() < 1e-9, "n = {n}, {expected:?}: {pp}");
            }
        }
    }

    #[test]
    fn every_path_equals_a_plain_dft() {
        // Smooth lengths take the direct FFT, others Bluestein's; the
        // expected frequencies are right (tones at 0.0589 and 0.00175
        // cycles per sample), wrong, or absent.
        let right = [0.37 / TAU, 0.011 / TAU];
        for n in [2, 3, 30, 97, 101, 210, 1001, 1543] {
            let x: Vec<f64> = (0..n)
                .map(|k| ((k * k) as f64 * 0.37).sin() + 0.2 * (k as f64 * 0.011).cos())
                .collect();
            let dft = plain_dft_peak(&x);
            for (what, fast) in [
                ("fft", spectrum_peak(&x)),
                ("expected", peak_magnitude(&x, &right)),
                ("wrong", peak_magnitude(&x, &[0.31, 0.47])),
                ("none", peak_magnitude(&x, &[])),
            ] {
                assert!(
                    (fast - dft).abs() <= 1e-12 * dft,
                    "n = {n}, {what}: {fast} against {dft}"
                );
            }
        }
    }

    #[test]
    fn expected_bins_prove_the_peak_without_a_transform() {
        // A mesh-like tone with harmonics, off the bin grid, and a decaying
        // transient: the bins near the given frequencies carry enough of
        // the energy for Parseval's bound to decide.
        let n = 7901;
        let mut x = tones(n, -150.0, &[(1.0, 0.0025), (0.3, 0.005), (0.1, 0.0075)]);
        for (k, v) in x.iter_mut().enumerate() {
            *v += 0.5 * (-(k as f64) / 400.0).exp() * (TAU * 0.0055 * k as f64).sin();
        }
        let expected = [0.0025, 0.005, 0.0075, 0.0055];
        let peak = certified_peak(&x, &expected).expect("proved from the expected bins");
        let dft = plain_dft_peak(&x);
        assert!((peak - dft).abs() <= 1e-12 * dft, "{peak} against {dft}");
    }

    #[test]
    fn a_stronger_component_elsewhere_is_never_missed() {
        // The strongest tone sits far from every expected frequency and only
        // 1 % above the expected one: the bound cannot exclude it, so the
        // whole spectrum is used and the true peak comes back.
        let n = 1543;
        let x = tones(n, 2.0, &[(1.0, 20.0 / n as f64), (1.01, 300.0 / n as f64)]);
        let expected = [20.0 / n as f64];
        assert_eq!(certified_peak(&x, &expected), None);
        let peak = peak_magnitude(&x, &expected);
        let dft = plain_dft_peak(&x);
        assert!((peak - dft).abs() <= 1e-12 * dft, "{peak} against {dft}");
        assert!((peak - 1.01 * n as f64 / 2.0).abs() < 1e-9 * n as f64);
        // Energy spread thinly over many bins, each below the expected
        // tone but together more than it: not provable either.
        let spread: Vec<(f64, f64)> = (100..400)
            .map(|m| (0.2, m as f64 / n as f64))
            .chain([(1.0, 20.0 / n as f64)])
            .collect();
        let x = tones(n, 0.0, &spread);
        assert_eq!(certified_peak(&x, &expected), None);
        let dft = plain_dft_peak(&x);
        assert!((peak_magnitude(&x, &expected) - dft).abs() <= 1e-12 * dft);
    }

    #[test]
    fn long_windows_are_transformed_directly() {
        assert!(uses_bluestein(7901));
        assert!(!uses_bluestein(2100));
        // 1_048_583 is prime, and past the Bluestein limit.
        assert_eq!(largest_prime_factor(1_048_583), 1_048_583);
        assert!(!uses_bluestein(1_048_583));
        let n = 1_048_583;
        let x: Vec<f64> = (0..n)
            .map(|k| 2.0 * (2.0 * std::f64::consts::PI * 7.0 * k as f64 / n as f64).cos())
            .collect();
        // |X_7| = n for a cosine of amplitude 2.
        let peak = spectrum_peak(&x);
        assert!((peak - n as f64).abs() <= 1e-9 * n as f64, "{peak}");
    }

    #[test]
    fn largest_prime_factors() {
        assert_eq!(largest_prime_factor(1), 1);
        assert_eq!(largest_prime_factor(7901), 7901);
        assert_eq!(largest_prime_factor(7900), 79);
        assert_eq!(largest_prime_factor(1024), 2);
        assert_eq!(largest_prime_factor(2100), 7);
    }
}
