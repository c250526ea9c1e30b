//! Natural frequencies, mode shapes and damping of the four-degree-of-freedom
//! pair with a constant mesh stiffness, and the stability limit of the
//! semi-implicit Euler scheme (from the spectral radius of its one-step
//! amplification matrix).

use nalgebra::{Matrix4, SMatrix, Schur, SymmetricEigen, Vector4};
use serde::Serialize;

use super::LinearError;
use crate::config::Design;
use crate::model::{ContactModel, Pair};

/// Most iterations an eigenvalue solve may take (a well-posed 8 × 8 takes
/// a few dozen): the solves end for any matrix, converged or not.
const MAX_EIGEN_ITERATIONS: usize = 10_000;

/// Eigenvalues of an 8 × 8 matrix, or why they could not be found.
fn eigenvalues_8(
    m: SMatrix<f64, 8, 8>,
    what: &'static str,
) -> Result<Vec<nalgebra::Complex<f64>>, LinearError> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(LinearError::NotFinite { what });
    }
    let schur = Schur::try_new(m, f64::EPSILON, MAX_EIGEN_ITERATIONS)
        .ok_or(LinearError::NotConverged { what })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Mass, stiffness and damping matrices of the pair, coordinates
/// `[yp, yw, rθp, rθw]` (m along the line of action).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSystem {
    /// Mass matrix, diagonal (kg).
    pub mass_kg: Matrix4<f64>,
    /// Stiffness matrix: supports on the diagonal plus the mesh stiffness
    /// coupling all four through `ccp = yp + yw + rθp + rθw` (N/m).
    pub stiffness_n_per_m: Matrix4<f64>,
    /// Damping matrix, built the same way (N·s/m).
    pub damping_n_s_per_m: Matrix4<f64>,
    /// Mesh stiffness used (N/m).
    pub mesh_stiffness_n_per_m: f64,
    /// Mesh damping used (N·s/m).
    pub mesh_damping_n_s_per_m: f64,
}

impl LinearSystem {
    /// Builds the matrices for a design with the given mesh stiffness (N/m)
    /// and mesh damping (N·s/m).
    pub fn new(design: &Design, mesh_stiffness_n_per_m: f64, mesh_damping_n_s_per_m: f64) -> Self {
        let p = Pair::new(design);
        let ones = Matrix4::from_element(1.0);
        LinearSystem {
            mass_kg: Matrix4::from_diagonal(&Vector4::new(p.mp(), p.mw(), p.iprr(), p.iwrr())),
            stiffness_n_per_m: Matrix4::from_diagonal(&Vector4::new(
                p.sp(),
                p.sw(),
                p.kpr(),
                p.kwr(),
            )) + ones * mesh_stiffness_n_per_m,
            damping_n_s_per_m: Matrix4::from_diagonal(&Vector4::new(
                p.bp(),
                p.bw(),
                p.qpr(),
                p.qwr(),
            )) + ones * mesh_damping_n_s_per_m,
            mesh_stiffness_n_per_m,
            mesh_damping_n_s_per_m,
        }
    }

    /// `M⁻¹` (1/kg).
    fn mass_inverse(&self) -> Matrix4<f64> {
        Matrix4::from_diagonal(&self.mass_kg.diagonal().map(|m| 1.0 / m))
    }

    /// Undamped modes, lowest first.
    pub fn modes(&self) -> Result<Vec<Mode>, LinearError> {
        let m_half_inv = Matrix4::from_diagonal(&self.mass_kg.diagonal().map(|m| 1.0 / m.sqrt()));
        let a = m_half_inv * self.stiffness_n_per_m * m_half_inv;
        if a.iter().any(|x| !x.is_finite()) {
            return Err(LinearError::NotFinite {
                what: "the undamped modes",
            });
        }
        let eig = SymmetricEigen::try_new(a, f64::EPSILON, MAX_EIGEN_ITERATIONS).ok_or(
            LinearError::NotConverged {
                what: "the undamped modes",
            },
        )?;
        let damped = self.damped_eigenvalues()?;
        let mut modes: Vec<Mode> = (0..4)
            .map(|r| {
                let omega2 = eig.eigenvalues[r].max(0.0);
                let omega = omega2.sqrt();
                let mut shape = m_half_inv * eig.eigenvectors.column(r);
                let big = shape
                    .iter()
                    .copied()
                    .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
                if big != 0.0 {
                    shape /= big;
                }
                // The damped eigenvalue closest in magnitude gives the damping ratio.
                let zeta = damped
                    .iter()
                    .filter(|l| l.im >= 0.0)
                    .min_by(|a, b| {
                        (a.norm() - omega)
                            .abs()
                            .total_cmp(&(b.norm() - omega).abs())
                    })
                    .map(|l| -l.re / l.norm())
                    .unwrap_or(0.0);
                Mode {
                    natural_frequency_hz: omega / (2.0 * std::f64::consts::PI),
                    angular_frequency_rad_per_s: omega,
                    damping_ratio: zeta,
                    shape: [shape[0], shape[1], shape[2], shape[3]],
                }
            })
            .collect();
        modes.sort_by(|a, b| a.natural_frequency_hz.total_cmp(&b.natural_frequency_hz));
        Ok(modes)
    }

    /// Eigenvalues of the damped first-order system `ż = A z`, `z = (x, v)` (1/s).
    pub fn damped_eigenvalues(&self) -> Result<Vec<nalgebra::Complex<f64>>, LinearError> {
        let mi = self.mass_inverse();
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        a.fixed_view_mut::<4, 4>(0, 4)
            .copy_from(&Matrix4::identity());
        a.fixed_view_mut::<4, 4>(4, 0)
            .copy_from(&(-mi * self.stiffness_n_per_m));
        a.fixed_view_mut::<4, 4>(4, 4)
            .copy_from(&(-mi * self.damping_n_s_per_m));
        eigenvalues_8(a, "the damped modes")
    }

    /// Spectral radius of one semi-implicit Euler step of `dt_s` (s):
    /// `v' = v + dt·M⁻¹(−Kx − Cv)`, `x' = x + dt·v'`. Solved in the scaled
    /// coordinates `(x, v·dt)`, a similarity transform that leaves the
    /// eigenvalues as they are and makes every entry dimensionless (the
    /// products `dt²k/m` and `dt·c/m`), so that the solve stays well
    /// conditioned for any units and magnitudes.
    pub fn step_spectral_radius(&self, dt_s: f64) -> Result<f64, LinearError> {
        let mi = self.mass_inverse();
        let kk = mi * self.stiffness_n_per_m * (dt_s * dt_s);
        let cc = mi * self.damping_n_s_per_m * dt_s;
        let i = Matrix4::<f64>::identity();
        // u' = u − K̃x − C̃u,  x' = x + u'.
        let uu = i - cc;
        let mut g = SMatrix::<f64, 8, 8>::zeros();
        g.fixed_view_mut::<4, 4>(0, 0).copy_from(&(i - kk));
        g.fixed_view_mut::<4, 4>(0, 4).copy_from(&uu);
        g.fixed_view_mut::<4, 4>(4, 0).copy_from(&(-kk));
        g.fixed_view_mut::<4, 4>(4, 4).copy_from(&uu);
        Ok(eigenvalues_8(g, "the time step's amplification")?
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max))
    }

    /// Whether semi-implicit Euler steps of `dt_s` (s) are stable: no
    /// eigenvalue of the step grows (spectral radius within 1e-9 of 1).
    pub fn step_is_stable(&self, dt_s: f64) -> Result<bool, LinearError> {
        Ok(self.step_spectral_radius(dt_s)? <= 1.0 + 1e-9)
    }
}

/// One natural mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Undamped natural frequency (Hz).
    pub natural_frequency_hz: f64,
    /// Undamped natural angular frequency (rad/s).
    pub angular_frequency_rad_per_s: f64,
    /// Damping ratio from the damped eigenvalue, `−Re λ/|λ|` (–).
    pub damping_ratio: f64,
    /// Mode shape `[yp, yw, rθp, rθw]`, largest entry 1 (–).
    pub shape: [f64; 4],
}

/// Largest time step (s) for which one semi-implicit Euler step does not
/// grow any solution (spectral radius ≤ 1), found by bisection to 1e-10
/// relative (at most a few hundred solves, whatever the design).
pub fn semi_implicit_euler_limit_s(system: &LinearSystem) -> Result<f64, LinearError> {
    let omega_max = system
        .modes()?
        .last()
        .map(|m| m.angular_frequency_rad_per_s)
        .unwrap_or(1.0)
        .max(1e-12);
    let mut lo = 0.0;
    let mut hi = 2.0 / omega_max;
    while system.step_is_stable(hi)? {
        lo = hi;
        hi *= 2.0;
        if hi > 1e6 {
            return Ok(f64::INFINITY);
        }
    }
    // To 1e-10 relative: far finer than any use of the limit (refusing a
    // step, advising one), in about 35 eigenvalue solves.
    for _ in 0..200 {
        if hi - lo <= 1e-10 * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if system.step_is_stable(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// Mesh stiffness at static equilibrium under the mean load at `positions`
/// evenly spaced mesh positions over one cycle (N/m each), with the
/// pitch-point interference that carries the load there (m).
pub fn mesh_stiffness_over_cycle(design: &Design, positions: usize) -> Vec<(f64, f64)> {
    let contact = ContactModel::new(design.mesh());
    let load = design.run().mean_load_n();
    let mut relief = vec![0.0; contact.slices() * contact.lines()];
    let mut gap = vec![0.0; contact.lines()];
    (1..=positions)
        .map(|p| {
            let shift = contact.mesh_shift_m(p as f64, positions as f64);
            contact.relief_pattern(shift, &mut relief, &mut gap);
            let ccp = crate::linear::receptance::static_interference_relieved_m(
                &contact, load, &relief, &gap,
            );
            let f = contact.evaluate(ccp, 0.0, &relief, &gap, None);
            (
                contact.tooth_stiffness_n_per_m2()
                    * contact.slice_width_m()
                    * f.slices_in_contact as f64,
                ccp,
            )
        })
        .collect()
}

/// Everything `gearbounce modes` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ModeAnalysis {
    /// Label of the mesh stiffness used.
    pub case: String,
    /// Mesh stiffness (N/m).
    pub mesh_stiffness_n_per_m: f64,
    /// Mesh damping (N·s/m).
    pub mesh_damping_n_s_per_m: f64,
    /// Modes, lowest first.
    pub modes: Vec<Mode>,
    /// Period of the highest mode (s).
    pub shortest_period_s: f64,
    /// The book's rule: a tenth of the shortest period (s).
    pub book_rule_step_s: f64,
    /// Stability limit of the semi-implicit Euler scheme (s).
    pub stability_limit_s: f64,
    /// The book's damping check: mesh damping × highest natural angular
    /// frequency over mesh stiffness (–; the book wants about 0.1 or less).
    pub damping_check: f64,
}

impl ModeAnalysis {
    /// Analyses the system built with the given mesh stiffness and damping.
    pub fn new(
        design: &Design,
        case: &str,
        mesh_k: f64,
        mesh_c: f64,
    ) -> Result<ModeAnalysis, LinearError> {
        let system = LinearSystem::new(design, mesh_k, mesh_c);
        let modes = system.modes()?;
        let top = modes
            .last()
            .map(|m| m.angular_frequency_rad_per_s)
            .unwrap_or(0.0);
        let shortest_period_s = 2.0 * std::f64::consts::PI / top;
        Ok(ModeAnalysis {
            case: case.to_string(),
            mesh_stiffness_n_per_m: mesh_k,
            mesh_damping_n_s_per_m: mesh_c,
            shortest_period_s,
            book_rule_step_s: shortest_period_s / 10.0,
            stability_limit_s: semi_implicit_euler_limit_s(&system)?,
            damping_check: mesh_c * top / mesh_k,
            modes,
        })
    }
}
