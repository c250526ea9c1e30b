//! MCAP recording of a sweep, for Foxglove: one topic per load and
//! direction (`/sweep/3000N/up`) carrying a `gearbounce_msgs/msg/SweepPoint`
//! per point, logged at a time in seconds equal to its mesh frequency in Hz
//! so that a plot against time reads as a plot against frequency; for
//! several loads the load × frequency maps as `Float32MultiArray`s; the
//! design as metadata, the config as an attachment, and every point as JSON
//! on `/gearbounce/summary` (which `inspect` and `compare` read back).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use super::mcap::{
    add_schema, close_writer, open_writer, write_design, write_message, Cdr, Schema, SUMMARY_TOPIC,
};
use super::{PartialFile, RecordError};
use crate::sweep::{load_frequency_map, Direction, SweepPoint};

/// The per-point message definition.
const POINT_SCHEMA: &str = "float64 mesh_frequency_hz\nfloat64 mean_load_n\nstring direction\nfloat64 max_contact_force_n\nfloat64 dynamic_factor\nfloat64 pinion_bearing_force_pp_n\nfloat64 loss_of_contact_fraction\nuint32 loss_of_contact_events\nbool settled\nuint32 meshes_run\n";

/// Name of the per-point message type.
pub const POINT_TYPE: &str = "gearbounce_msgs/msg/SweepPoint";

/// The CDR encoding of one point.
fn encode(p: &SweepPoint) -> Cdr {
    let mut c = Cdr::new();
    c.f64(p.mesh_frequency_hz);
    c.f64(p.mean_load_n);
    c.string(p.direction.as_str());
    c.f64(p.max_contact_force_n);
    c.f64(p.dynamic_factor);
    c.f64(p.pinion_bearing_force_pp_n);
    c.f64(p.loss_of_contact_fraction);
    c.u32(p.loss_of_contact_events as u32);
    c.u8(u8::from(p.settled));
    c.u32(p.meshes_run as u32);
    c
}

/// Writes the sweep's `.mcap`; returns where it went.
pub fn write_sweep_mcap(
    path: &Path,
    variant: &str,
    config_toml: &str,
    design_values: &[(String, f64)],
    points: &[SweepPoint],
    loads_n: &[f64],
    frequencies_hz: &[f64],
) -> Result<PathBuf, RecordError> {
    let file = PartialFile::new(path)?;
    let e = |x: mcap::McapError| RecordError::mcap(path, x);
    let mut w = open_writer(file.temp_path(), path)?;
    let point_schema = w
        .add_schema(POINT_TYPE, "ros2msg", POINT_SCHEMA.as_bytes())
        .map_err(e)?;
    let string_schema = add_schema(&mut w, path, Schema::String)?;
    let none = BTreeMap::new();
    let mut sequence = 0u32;
    let mut put =
        |w: &mut mcap::Writer<BufWriter<File>>, channel: u16, time_ns: u64, data: &[u8]| {
            write_message(w, path, &mut sequence, channel, time_ns, data)
        };
    for &load in loads_n {
        for dir in [Direction::Up, Direction::Down] {
            let curve: Vec<&SweepPoint> = points
                .iter()
                .filter(|p| p.mean_load_n == load && p.direction == dir)
                .collect();
            if curve.is_empty() {
                continue;
            }
            let topic = format!(
                "/sweep/{}N/{}",
                crate::config::trim_number(load),
                dir.as_str()
            );
            let channel = w
                .add_channel(point_schema, &topic, "cdr", &none)
                .map_err(e)?;
            for p in curve {
                let time_ns = (p.mesh_frequency_hz * 1e9).round() as u64;
                put(&mut w, channel, time_ns, encode(p).bytes())?;
            }
        }
    }
    if loads_n.len() > 1 {
        let f32_schema = add_schema(&mut w, path, Schema::Float32MultiArray)?;
        for (name, pick) in [
            (
                "dynamic_factor",
                (|p: &SweepPoint| p.dynamic_factor) as fn(&SweepPoint) -> f64,
            ),
            ("loss_of_contact_fraction", |p: &SweepPoint| {
                p.loss_of_contact_fraction
            }),
        ] {
            let grid = load_frequency_map(points, loads_n, frequencies_hz, pick);
            let channel = w
                .add_channel(f32_schema, &format!("/map/{name}"), "cdr", &none)
                .map_err(e)?;
            let mut c = Cdr::new();
            c.layout(&[
                ("load", loads_n.len() as u32),
                ("frequency", frequencies_hz.len() as u32),
            ]);
            c.f32s(&grid);
            put(&mut w, channel, 0, c.bytes())?;
        }
    }
    write_design(&mut w, path, variant, design_values, config_toml)?;
    let json = serde_json::json!({
        "kind": "sweep",
        "status": "complete",
        "variant": variant,
        "gearbounce_version": crate::VERSION,
        "points": points,
    });
    let summary = w
        .add_channel(string_schema, SUMMARY_TOPIC, "cdr", &none)
        .map_err(e)?;
    let mut c = Cdr::new();
    c.string(&json.to_string());
    put(&mut w, summary, 0, c.bytes())?;
    close_writer(w, path)?;
    file.commit()
}
