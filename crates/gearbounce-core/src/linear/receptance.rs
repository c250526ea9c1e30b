//! The book's section 5.1 linear model: the relative movement at the mesh
//! is the sum of the four receptances (pinion and wheel, lateral and
//! torsional, each a mass on its spring and damper) and the contact
//! compliance, driven by the transmission error; and the static
//! transmission error under load, found by force balance at each mesh
//! position.

use nalgebra::Complex;
use serde::Serialize;

use crate::config::Design;
use crate::model::{ContactModel, Pair};

/// Pitch-point interference (m) at which the static contact force (no
/// velocity) carries `load_n` (N) with the contact lines at `mesh_shift_m`
/// (m): the static transmission error under load. The force grows
/// piecewise linearly with interference (each slice adds its stiffness once
/// it touches), so Newton steps from above the root land on it in a few
/// iterations; a bracket keeps every step safe and falls back to bisection.
pub fn static_interference_m(contact: &ContactModel, load_n: f64, mesh_shift_m: f64) -> f64 {
    let mut relief = vec![0.0; contact.slices() * contact.lines()];
    let mut gap = vec![0.0; contact.lines()];
    contact.relief_pattern(mesh_shift_m, &mut relief, &mut gap);
    static_interference_relieved_m(contact, load_n, &relief, &gap)
}

/// [`static_interference_m`] with the relief pattern and line gaps already
/// computed by [`ContactModel::relief_pattern`].
pub fn static_interference_relieved_m(
    contact: &ContactModel,
    load_n: f64,
    relief: &[f64],
    gap: &[f64],
) -> f64 {
    let slice_stiffness_n_per_m = contact.tooth_stiffness_n_per_m2() * contact.slice_width_m();
    // The force grows piecewise linearly with interference, so Newton steps
    // from above land on the root in a few iterations; a bracket keeps every
    // step safe and falls back to bisection.
    solve_static(
        |ccp| contact.evaluate(ccp, 0.0, relief, gap, None),
        slice_stiffness_n_per_m,
        load_n,
    )
}

/// One mesh position of the static transmission error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StaticPoint {
    /// Mesh progress through the cycle (–, 0 to 1).
    pub mesh_fraction: f64,
    /// Static transmission error: pitch-point approach that carries the load (m).
    pub transmission_error_m: f64,
    /// Mesh stiffness there: `k·w·(slices in contact)` (N/m).
    pub mesh_stiffness_n_per_m: f64,
    /// Slices in contact.
    pub slices_in_contact: u32,
    /// Load carried by each slice, line-major (N).
    pub slice_load_n: Vec<f64>,
}

/// Static transmission error over one mesh cycle at `positions` positions.
pub fn static_transmission_error(design: &Design, positions: usize) -> Vec<StaticPoint> {
    let contact = ContactModel::new(design.mesh());
    let load = design.run().mean_load_n();
    let mut delta = vec![0.0; contact.slices() * contact.lines()];
    let mut relief = vec![0.0; contact.slices() * contact.lines()];
    let mut gap = vec![0.0; contact.lines()];
    (1..=positions)
        .map(|p| {
            let shift = contact.mesh_shift_m(p as f64, positions as f64);
            contact.relief_pattern(shift, &mut relief, &mut gap);
            let ccp = static_interference_relieved_m(&contact, load, &relief, &gap);
            let f = contact.evaluate(ccp, 0.0, &relief, &gap, Some(&mut delta));
            let per_slice = contact.tooth_stiffness_n_per_m2() * contact.slice_width_m();
            StaticPoint {
                mesh_fraction: p as f64 / positions as f64,
                transmission_error_m: ccp,
                mesh_stiffness_n_per_m: per_slice * f.slices_in_contact as f64,
                slices_in_contact: f.slices_in_contact,
                slice_load_n: delta.iter().map(|&d| per_slice * d.max(0.0)).collect(),
            }
        })
        .collect()
}

/// The static transmission error of a design whose teeth are numbered, over
/// `meshes` mesh cycles from the start of a run at `positions` positions a
/// cycle, each cycle with its pairs' pitch deviations on its lines (runout
/// left out: this is the error of the teeth). Without tooth errors every
/// cycle repeats [`static_transmission_error`].
pub fn static_transmission_error_of_teeth(
    design: &Design,
    positions: usize,
    meshes: u64,
) -> Vec<StaticPoint> {
    let contact = ContactModel::new(design.mesh());
    let teeth = crate::model::ToothMesh::new(design, &contact);
    let load = design.run().mean_load_n();
    let lines = contact.lines();
    let mut offsets = vec![0.0; lines];
    let mut relief = vec![0.0; contact.slices() * lines];
    let mut delta = vec![0.0; contact.slices() * lines];
    let mut gap = vec![0.0; lines];
    let per_slice = contact.tooth_stiffness_n_per_m2() * contact.slice_width_m();
    let mut out = Vec::with_capacity(positions * meshes as usize);
    for cycle in 0..meshes {
        if let Some(t) = &teeth {
            t.line_errors_m(cycle, &mut offsets);
        }
        for p in 1..=positions {
            let shift = contact.mesh_shift_m(p as f64, positions as f64);
            contact.relief_pattern(shift, &mut relief, &mut gap);
            let eval = |ccp: f64| contact.evaluate_offset(ccp, 0.0, &relief, &gap, &offsets, None);
            let ccp = solve_static(eval, per_slice, load);
            let f = contact.evaluate_offset(ccp, 0.0, &relief, &gap, &offsets, Some(&mut delta));
            out.push(StaticPoint {
                mesh_fraction: cycle as f64 + p as f64 / positions as f64,
                transmission_error_m: ccp,
                mesh_stiffness_n_per_m: per_slice * f.slices_in_contact as f64,
                slices_in_contact: f.slices_in_contact,
                slice_load_n: delta.iter().map(|&d| per_slice * d.max(0.0)).collect(),
            });
        }
    }
    out
}

/// The pitch-point interference (m) at which the static contact force
/// `eval` (N, of the interference) carries `load_n` (N): safeguarded Newton
/// steps from above on the piecewise-linear force, `slice_stiffness` (N/m)
/// the stiffness a touching slice adds.
fn solve_static(
    eval: impl Fn(f64) -> crate::model::ContactForce,
    slice_stiffness: f64,
    load_n: f64,
) -> f64 {
    let mut lo = -1e-3;
    let mut hi = 1e-6;
    while eval(hi).force_n < load_n && hi < 1.0 {
        lo = hi;
        hi *= 2.0;
    }
    let mut x = hi;
    for _ in 0..200 {
        let f = eval(x);
        let residual_n = f.force_n - load_n;
        if residual_n == 0.0 || hi - lo <= 1e-18 {
            return x;
        }
        if residual_n > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let slope = slice_stiffness * f64::from(f.slices_in_contact);
        let newton = x - residual_n / slope;
        let next = if slope > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if next == x {
            return x;
        }
        x = next;
    }
    x
}

/// The four receptances and the contact compliance at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Receptances {
    /// Sum of the four body receptances (m/N).
    pub bodies_m_per_n: Complex<f64>,
    /// Contact compliance `1/(k + iωc)` (m/N).
    pub contact_m_per_n: Complex<f64>,
}

/// Receptance of a mass on a spring and damper, `1/(k − mω² + iωc)` (m/N).
fn single(k: f64, m: f64, c: f64, omega: f64) -> Complex<f64> {
    Complex::new(1.0, 0.0) / Complex::new(k - m * omega * omega, omega * c)
}

/// Receptances at `frequency_hz` (Hz) with mesh stiffness `mesh_k` (N/m) and
/// damping `mesh_c` (N·s/m).
pub fn receptances(design: &Design, frequency_hz: f64, mesh_k: f64, mesh_c: f64) -> Receptances {
    let p = Pair::new(design);
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    Receptances {
        bodies_m_per_n: single(p.sp(), p.mp(), p.bp(), w)
            + single(p.sw(), p.mw(), p.bw(), w)
            + single(p.kpr(), p.iprr(), p.qpr(), w)
            + single(p.kwr(), p.iwrr(), p.qwr(), w),
        contact_m_per_n: Complex::new(1.0, 0.0) / Complex::new(mesh_k, w * mesh_c),
    }
}

/// Dynamic mesh force per metre of transmission error (N/m, complex):
/// `1/(Σα + 1/(k + iωc))`.
pub fn force_per_te(design: &Design, frequency_hz: f64, mesh_k: f64, mesh_c: f64) -> Complex<f64> {
    let r = receptances(design, frequency_hz, mesh_k, mesh_c);
    Complex::new(1.0, 0.0) / (r.bodies_m_per_n + r.contact_m_per_n)
}

/// Mean mesh stiffness at the static load over one cycle (N/m) and the
/// amplitude of the first mesh harmonic of the static transmission error (m).
pub fn mean_stiffness_and_te_harmonic(points: &[StaticPoint]) -> (f64, f64) {
    let n = points.len().max(1) as f64;
    let k = points.iter().map(|p| p.mesh_stiffness_n_per_m).sum::<f64>() / n;
    let (mut re, mut im) = (0.0, 0.0);
    for p in points {
        let a = 2.0 * std::f64::consts::PI * p.mesh_fraction;
        re += p.transmission_error_m * a.cos();
        im += p.transmission_error_m * a.sin();
    }
    (k, 2.0 * (re * re + im * im).sqrt() / n)
}
