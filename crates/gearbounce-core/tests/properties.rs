//! Property tests: claims that must hold for every input, checked on
//! generated ones (proptest shrinks a failure to its smallest case).
//!
//! - The bearing-force spectrum: the peak proved from a few bins by
//!   Parseval's bound equals the whole spectrum's, and the whole spectrum's
//!   equals a direct DFT written here.
//! - `--set`: a value set through an override is the value the design
//!   holds, bit for bit, and a design written back as TOML reads back as
//!   the same design.

mod common;

use gearbounce_core::__bench::{bearing_force_pp_n, spectrum_peak};
use proptest::prelude::*;

/// `max_{1≤m<n} |X_m|` by the definition of the DFT, in O(n²).
fn direct_dft_peak(x: &[f64]) -> f64 {
    let n = x.len();
    (1..n)
        .map(|m| {
            let (mut re, mut im) = (0.0f64, 0.0f64);
            for (k, &v) in x.iter().enumerate() {
                let a = -2.0 * std::f64::consts::PI * ((m * k) % n) as f64 / n as f64;
                re += v * a.cos();
                im += v * a.sin();
            }
            re.hypot(im)
        })
        .fold(0.0, f64::max)
}

/// A signal like a pinion's displacement: a few tones, an offset and noise.
fn signal(max_len: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (
        16usize..max_len,
        prop::collection::vec((0.0f64..0.5, 0.0f64..50.0, 0.0f64..6.3), 1..4),
        -200.0f64..200.0,
        0.0f64..5.0,
        any::<u64>(),
        prop::collection::vec(0.0f64..0.5, 0..4),
    )
        .prop_map(|(n, tones, offset, noise, seed, guesses)| {
            // A small deterministic generator for the noise.
            let mut s = seed | 1;
            let mut next = move || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let x = (0..n)
                .map(|k| {
                    offset
                        + tones
                            .iter()
                            .map(|&(f, a, p)| {
                                a * (2.0 * std::f64::consts::PI * f * k as f64 + p).sin()
                            })
                            .sum::<f64>()
                        + noise * next()
                })
                .collect();
            // Guesses of where the tones are: sometimes right, sometimes not.
            let mut expected: Vec<f64> = tones.iter().map(|t| t.0).take(2).collect();
            expected.extend(guesses);
            (x, expected)
        })
}

proptest! {
    // 512 cases each; failures are reported with their shrunk input
    // rather than stored beside the sources.
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_proved_peak_is_the_whole_spectrum_peak((x, expected) in signal(3000)) {
        let n = x.len() as f64;
        let proved = bearing_force_pp_n(&x, 1.0, &expected);
        let whole = 4.0 * spectrum_peak(&x) / n;
        prop_assert!(
            (proved - whole).abs() <= 1e-9 * whole.abs().max(1e-12),
            "proved {proved}, whole spectrum {whole}"
        );
    }

    #[test]
    fn the_spectrum_peak_is_the_dft_peak((x, _) in signal(300)) {
        let ours = spectrum_peak(&x);
        let direct = direct_dft_peak(&x);
        prop_assert!(
            (ours - direct).abs() <= 1e-9 * direct.max(1e-9),
            "FFT {ours}, direct DFT {direct}"
        );
    }

    #[test]
    fn a_set_value_is_the_value_the_design_holds(
        relief in 0.0f64..800e-6,
        load in 1.0f64..2e4,
        misalignment in 0.0f64..800e-6,
        slices in 1u32..60,
    ) {
        let design = common::design(&[
            &format!("mesh.tip_relief_m={relief:e}"),
            &format!("run.mean_load_n={load:e}"),
            &format!("mesh.misalignment_m={misalignment:e}"),
            &format!("mesh.slices={slices}"),
        ]);
        prop_assert_eq!(design.mesh().tip_relief_m().to_bits(), relief.to_bits());
        prop_assert_eq!(design.run().mean_load_n().to_bits(), load.to_bits());
        prop_assert_eq!(design.mesh().misalignment_m().to_bits(), misalignment.to_bits());
        prop_assert_eq!(design.mesh().slices(), slices as usize);
        // Written back as TOML and read again: the same design.
        let again = gearbounce_core::config::parse(&design.config_toml(), "round trip", &[])
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(again.config_toml(), design.config_toml());
        prop_assert_eq!(again.numeric_values(), design.numeric_values());
    }
}
