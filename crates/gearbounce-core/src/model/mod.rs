//! The physical model: the four-degree-of-freedom pair and the sliced tooth
//! contact. No time stepping and no files here.

pub mod contact;
pub(crate) mod isa;
pub mod pair;
pub mod teeth;

pub use contact::{ContactForce, ContactModel};
pub use pair::{Pair, State};
pub use teeth::{ToothMesh, ToothPair};
