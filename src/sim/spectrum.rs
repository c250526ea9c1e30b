//! The book's peak-to-peak bearing-force measure from the spectrum of the
//! pinion displacement.
//!
//! The windows are odd lengths with large prime factors (the book's 7901 at
//! 50 Hz is prime, and a sweep meets every length once), so a general FFT
//! spends most of its time planning lengths it will use a single time.
//! Only magnitudes are needed, and Bluestein's identity gives them from one
//! circular convolution of power-of-two length, whose plans all lengths
//! share: `X_m = w_m · Σ_k (x_k w_k) · conj(w_{m−k})` with the chirp
//! `w_k = exp(−iπk²/n)`, so `|X_m|` is the magnitude of that convolution.

use std::cell::RefCell;
use std::sync::{Arc, OnceLock};

use rustfft::{num_complex::Complex, Fft, FftPlanner};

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
pub fn bearing_force_pp_n(x_um: &[f64], support_n_per_um: f64) -> f64 {
    let n = x_um.len();
    if n < 2 {
        return 0.0;
    }
    support_n_per_um * 4.0 * peak_magnitude(x_um) / n as f64
}

/// `max_{1≤m<n} |X_m|`, X the DFT of `x` (two samples at least).
pub fn peak_magnitude(x: &[f64]) -> f64 {
    if uses_bluestein(x.len()) {
        bluestein_peak(x)
    } else {
        direct_peak(x)
    }
}

/// Makes, ahead of time, the plans that [`bearing_force_pp_n`] needs for a
/// window of `len` samples (plans are kept for the life of the process).
pub fn prepare(len: usize) {
    if len < 2 {
        return;
    }
    if uses_bluestein(len) {
        plan(bluestein_len(len));
    } else {
        plan(len);
    }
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

    #[test]
    fn pure_tone_gives_twice_its_peak_to_peak_in_force() {
        // x = 3 sin(2π·5k/n): |X_5| = 3n/2, so the measure is k·4·1.5 = 6k.
        for n in [400, 401, 7901] {
            let x: Vec<f64> = (0..n)
                .map(|k| {
                    10.0 + 3.0 * (2.0 * std::f64::consts::PI * 5.0 * k as f64 / n as f64).sin()
                })
                .collect();
            let pp = bearing_force_pp_n(&x, 20.0);
            assert!((pp - 120.0).abs() < 1e-9, "n = {n}: {pp}");
        }
    }

    #[test]
    fn both_paths_equal_a_plain_dft() {
        // Smooth lengths take the direct FFT, others Bluestein's.
        for n in [2, 3, 30, 97, 101, 210, 1001, 1543] {
            let x: Vec<f64> = (0..n)
                .map(|k| ((k * k) as f64 * 0.37).sin() + 0.2 * (k as f64 * 0.011).cos())
                .collect();
            let dft = (1..n)
                .map(|m| {
                    let (mut re, mut im) = (0.0, 0.0);
                    for (k, &v) in x.iter().enumerate() {
                        let a = -2.0 * std::f64::consts::PI * ((m * k) % n) as f64 / n as f64;
                        re += v * a.cos();
                        im += v * a.sin();
                    }
                    re.hypot(im)
                })
                .fold(0.0, f64::max);
            let fast = peak_magnitude(&x);
            assert!(
                (fast - dft).abs() <= 1e-12 * dft,
                "n = {n}: {fast} against {dft}"
            );
        }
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
        let peak = peak_magnitude(&x);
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
