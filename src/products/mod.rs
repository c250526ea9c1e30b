//! Derived products: recordings and tables made from results already
//! computed (a sweep's points, a study's designs, the linear analysis, an
//! overlay of archived runs), as opposed to the per-step writers of one run
//! in [`crate::record`]. Each product is one file here implementing
//! [`Product`]; [`save_rrd`] and [`save_mcap`] write any of them into the
//! files a command was handed by [`crate::output`].

pub mod linear;
pub mod orders;
pub mod overlay;
pub mod study;
pub mod sweep;
pub mod tour;

use std::fs::File;
use std::path::Path;

use rerun::blueprint::Blueprint;

use crate::format::mcap::McapFile;
use crate::format::rrd::RrdStream;
use crate::record::RecordError;

/// A recording made from computed results.
pub trait Product {
    /// The recording's name, as the viewer shows it.
    fn title(&self) -> String;
    /// The default viewer layout stored in its `.rrd`.
    fn blueprint(&self) -> Blueprint;
    /// Logs the product into an open `.rrd`.
    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError>;
    /// Writes the product's channels and messages into an open `.mcap`
    /// (default: nothing, for products with no MCAP form).
    fn write_mcap(&self, out: &mut McapFile) -> Result<(), RecordError> {
        let _ = out;
        Ok(())
    }
}

/// Opens `file` (final name `path`) as an `.rrd` with `product`'s title and
/// layout, for products that stream part of their data while it is being
/// computed (a sweep's point detail); finish with [`finish_rrd`].
pub(crate) fn open_rrd(
    product: &dyn Product,
    file: File,
    path: &Path,
) -> Result<RrdStream, RecordError> {
    RrdStream::open(file, path, product.title(), product.blueprint())
}

/// Logs `product` into a stream from [`open_rrd`] and closes it.
pub(crate) fn finish_rrd(product: &dyn Product, out: RrdStream) -> Result<(), RecordError> {
    product.write_rrd(&out)?;
    out.close()
}

/// Writes `product` as an `.rrd` into `file` (final name `path`).
pub fn save_rrd(product: &dyn Product, file: File, path: &Path) -> Result<(), RecordError> {
    finish_rrd(product, open_rrd(product, file, path)?)
}

/// Writes `product` as an `.mcap` into `file` (final name `path`).
pub fn save_mcap(product: &dyn Product, file: File, path: &Path) -> Result<(), RecordError> {
    let mut out = McapFile::open(file, path)?;
    product.write_mcap(&mut out)?;
    out.close()
}

/// Writes `text` into `file` (final name `path`): the products' CSV tables.
pub fn save_text(text: &str, file: File, path: &Path) -> Result<(), RecordError> {
    use std::io::Write as _;
    let mut out = std::io::BufWriter::new(file);
    out.write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .map_err(|e| RecordError::io(path, e))
}
