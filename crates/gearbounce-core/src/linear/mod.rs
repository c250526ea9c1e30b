//! Linear analysis of the pair with the mesh replaced by a constant
//! stiffness and damping: mass, stiffness and damping matrices, natural
//! frequencies and mode shapes, the stability limit of the book's
//! semi-implicit Euler scheme, and the step policy every command applies
//! ([`check_time_step`]: refuse beyond the stability limit, warn beyond the
//! book's rule). Every eigenvalue solve has an iteration cap, so each
//! function here ends for any checked design.

pub mod modes;
pub mod receptance;

pub use modes::{
    mesh_stiffness_over_cycle, semi_implicit_euler_limit_s, LinearSystem, Mode, ModeAnalysis,
};

use crate::config::Design;
use crate::model::ContactModel;

/// Why a linear analysis could not be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LinearError {
    /// An eigenvalue solve did not converge within its iteration cap.
    #[error("the eigenvalue solve of {what} did not converge: the design's masses, stiffnesses and damping are too far apart in magnitude for a reliable analysis")]
    NotConverged {
        /// Which solve.
        what: &'static str,
    },
    /// A matrix had a non-finite entry.
    #[error("the matrices of {what} are not finite")]
    NotFinite {
        /// Which solve.
        what: &'static str,
    },
}

/// Largest stable time step (s) of the semi-implicit Euler scheme for the
/// design with every modelled slice in contact (the stiffest the mesh can
/// be, so a step below this is stable whatever the contact). With
/// backlash it still is: a slice's drive and back flanks cannot touch at
/// once (their interferences sum to `−b − 2·relief < 0`), so at most one
/// flank per slice carries load.
pub fn stable_step_limit_s(design: &Design) -> Result<f64, LinearError> {
    semi_implicit_euler_limit_s(&full_contact_system(design))
}

/// Whether time steps of `dt_s` (s) are stable with every modelled slice
/// in contact, that is below [`stable_step_limit_s`]: one eigenvalue
/// solve, where the limit itself takes a bisection.
pub fn step_is_stable(design: &Design, dt_s: f64) -> Result<bool, LinearError> {
    full_contact_system(design).step_is_stable(dt_s)
}

/// The book's step advice (s): a tenth of the shortest natural period in
/// full contact, taken as the stiffest mesh position of the cycle at the
/// static load (book case: about 1460 Hz, a 68 µs step; the book quotes
/// "of the order of 1600 Hz" and chose 50 µs).
pub fn book_rule_step_s(design: &Design) -> Result<f64, LinearError> {
    let contact = ContactModel::new(design.mesh());
    let k = full_contact_stiffness_n_per_m(design);
    let c = k / contact.tooth_stiffness_n_per_m2() * contact.tooth_damping_n_s_per_m2();
    let top = LinearSystem::new(design, k, c)
        .modes()?
        .last()
        .map(|m| m.angular_frequency_rad_per_s)
        .unwrap_or(0.0);
    Ok(0.1 * 2.0 * std::f64::consts::PI / top)
}

/// Mesh stiffness in full contact (N/m): the stiffest of 200 mesh positions
/// over one cycle at the static load.
pub fn full_contact_stiffness_n_per_m(design: &Design) -> f64 {
    mesh_stiffness_over_cycle(design, 200)
        .iter()
        .map(|p| p.0)
        .fold(0.0, f64::max)
}

/// The linear system with every modelled slice in contact.
pub fn full_contact_system(design: &Design) -> LinearSystem {
    let contact = ContactModel::new(design.mesh());
    let slices = (contact.slices() * contact.lines()) as f64;
    LinearSystem::new(
        design,
        contact.full_contact_stiffness_n_per_m(),
        contact.tooth_damping_n_s_per_m2() * contact.slice_width_m() * slices,
    )
}

/// Why a time step is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    /// Beyond the stability limit of the stepping scheme.
    #[error("run.time_step_s = {time_step_s:e} s is beyond the stability limit of the stepping scheme, {limit_s:.3e} s (every slice in contact); use a smaller step, or --allow-unstable-step to run anyway")]
    Unstable {
        /// The step asked for (s).
        time_step_s: f64,
        /// The stability limit (s).
        limit_s: f64,
    },
    /// The stability could not be assessed.
    #[error("the time step cannot be checked: {0}")]
    Linear(#[from] LinearError),
}

/// A time step accepted with a caveat.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("run.time_step_s = {time_step_s:e} s is longer than a tenth of the shortest natural period in full contact ({book_rule_s:.3e} s, the book's rule); check by halving it")]
pub struct StepWarning {
    /// The step (s).
    pub time_step_s: f64,
    /// The book's rule (s).
    pub book_rule_s: f64,
}

/// The step policy: refuses a time step beyond the stability limit of the
/// semi-implicit Euler scheme with every slice in contact (unless
/// `allow_unstable`), and returns a warning when it is longer than the
/// book's rule of a tenth of the shortest natural period.
pub fn check_time_step(
    design: &Design,
    allow_unstable: bool,
) -> Result<Option<StepWarning>, StepError> {
    let dt = design.run().time_step_s();
    if !allow_unstable && !step_is_stable(design, dt)? {
        return Err(StepError::Unstable {
            time_step_s: dt,
            limit_s: stable_step_limit_s(design)?,
        });
    }
    let advice = book_rule_step_s(design)?;
    Ok((dt > advice).then_some(StepWarning {
        time_step_s: dt,
        book_rule_s: advice,
    }))
}

/// The case of the Campbell lines in full contact, as `modes` names it.
pub const FULL_CONTACT_CASE: &str =
    "full contact: stiffest of 200 mesh positions at the static load";
/// The case of the Campbell lines with the teeth apart.
pub const SEPARATED_CASE: &str = "separated: teeth apart, no mesh stiffness or damping";
/// Natural frequencies below this (Hz) are the pair turning as a rigid
/// body, not lines worth drawing.
const RIGID_BODY_HZ: f64 = 1e-3;

/// A natural frequency of the pair drawn across a run-up's waterfall (a
/// Campbell line): constant in frequency whatever the speed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CampbellLine {
    /// The mesh stiffness it belongs to: [`FULL_CONTACT_CASE`] or
    /// [`SEPARATED_CASE`].
    pub case: String,
    /// The mode's number in its case (1 is the lowest, as `modes` counts).
    pub mode: usize,
    /// Undamped natural frequency (Hz).
    pub frequency_hz: f64,
}

/// The undamped natural frequencies of `design` in full contact (the
/// stiffest mesh position at the static load, with its contact damping)
/// and with the teeth apart (no mesh stiffness), the rigid-body turning
/// left out: the Campbell lines of a run-up.
pub fn campbell_lines(design: &Design) -> Result<Vec<CampbellLine>, LinearError> {
    let contact = ContactModel::new(design.mesh());
    let k = full_contact_stiffness_n_per_m(design);
    let c = k / contact.tooth_stiffness_n_per_m2() * contact.tooth_damping_n_s_per_m2();
    let mut out = Vec::new();
    for (case, system) in [
        (FULL_CONTACT_CASE, LinearSystem::new(design, k, c)),
        (SEPARATED_CASE, LinearSystem::new(design, 0.0, 0.0)),
    ] {
        for (i, m) in system.modes()?.iter().enumerate() {
            if m.natural_frequency_hz > RIGID_BODY_HZ {
                out.push(CampbellLine {
                    case: case.to_string(),
                    mode: i + 1,
                    frequency_hz: m.natural_frequency_hz,
                });
            }
        }
    }
    Ok(out)
}
