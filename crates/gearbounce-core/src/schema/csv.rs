//! The number format of every CSV gearbounce writes: shortest round-trip
//! form, so that reading a value back gives the same bits.

/// A number in its shortest form that reads back to the same bits: plain
/// for ordinary magnitudes, scientific for very small or large ones.
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || (1e-3..1e9).contains(&a) || !a.is_finite() {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}
