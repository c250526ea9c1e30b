//! The book's peak-to-peak bearing-force measure from the spectrum of the
//! pinion displacement.

use rustfft::{num_complex::Complex, FftPlanner};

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
    thread_local! {
        /// Plans are cached per thread: sweeps and repeated runs reuse the
        /// twiddle factors of sizes seen before.
        static PLANNER: std::cell::RefCell<FftPlanner<f64>> = std::cell::RefCell::new(FftPlanner::new());
    }
    let mut buf: Vec<Complex<f64>> = x_um.iter().map(|&x| Complex::new(x, 0.0)).collect();
    let fft = PLANNER.with(|p| p.borrow_mut().plan_fft_forward(n));
    fft.process(&mut buf);
    let peak = buf[1..].iter().map(|c| c.norm()).fold(0.0, f64::max);
    support_n_per_um * 4.0 * peak / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_tone_gives_twice_its_peak_to_peak_in_force() {
        // x = 3 sin(2π·5k/n): |X_5| = 3n/2, so the measure is k·4·1.5 = 6k.
        let n = 400;
        let x: Vec<f64> = (0..n)
            .map(|k| 10.0 + 3.0 * (2.0 * std::f64::consts::PI * 5.0 * k as f64 / n as f64).sin())
            .collect();
        let pp = bearing_force_pp_n(&x, 20.0);
        assert!((pp - 120.0).abs() < 1e-9, "{pp}");
    }
}
