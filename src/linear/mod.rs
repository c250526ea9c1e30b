//! Linear analysis of the pair with the mesh replaced by a constant
//! stiffness and damping: mass, stiffness and damping matrices, natural
//! frequencies and mode shapes, and the stability limit of the book's
//! semi-implicit Euler scheme.

pub mod modes;
pub mod receptance;

pub use modes::{
    mesh_stiffness_over_cycle, semi_implicit_euler_limit_s, LinearSystem, Mode, ModeAnalysis,
};

use crate::config::Design;
use crate::model::ContactModel;

/// Largest stable time step (s) of the semi-implicit Euler scheme for the
/// design with every modelled slice in contact (the stiffest the mesh can
/// be, so a step below this is stable whatever the contact).
pub fn stable_step_limit_s(design: &Design) -> f64 {
    semi_implicit_euler_limit_s(&full_contact_system(design))
}

/// Whether time steps of `dt_s` (s) are stable with every modelled slice
/// in contact, that is below [`stable_step_limit_s`]: one eigenvalue
/// solve, where the limit itself takes a bisection.
pub fn step_is_stable(design: &Design, dt_s: f64) -> bool {
    full_contact_system(design).step_is_stable(dt_s)
}

/// The book's step advice (s): a tenth of the shortest natural period in
/// full contact, taken as the stiffest mesh position of the cycle at the
/// static load (book case: about 1460 Hz, a 68 µs step; the book quotes
/// "of the order of 1600 Hz" and chose 50 µs).
pub fn book_rule_step_s(design: &Design) -> f64 {
    let contact = ContactModel::new(&design.mesh);
    let k = full_contact_stiffness_n_per_m(design);
    let c = k / contact.tooth_stiffness_n_per_m2 * contact.tooth_damping_n_s_per_m2;
    let top = LinearSystem::new(design, k, c)
        .modes()
        .last()
        .map(|m| m.angular_frequency_rad_per_s)
        .unwrap_or(0.0);
    0.1 * 2.0 * std::f64::consts::PI / top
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
    let contact = ContactModel::new(&design.mesh);
    let slices = (contact.slices * contact.lines) as f64;
    LinearSystem::new(
        design,
        contact.full_contact_stiffness_n_per_m(),
        contact.tooth_damping_n_s_per_m2 * contact.slice_width_m * slices,
    )
}
