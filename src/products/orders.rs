//! The recording of a run-up read from a table (`gearbounce orders`): the
//! same Orders views a simulated run-up's recording has, from a measured
//! record or any trace CSV, so that a rig's run-up and a simulated one can
//! be looked at, and compared, the same way.
//!
//! - `.rrd`: the order map and waterfall of the first signal, the order
//!   tracks of each, the numbers as tensors; the properties say what it is
//!   (`kind` = `orders`) and carry the analysis's axes and tracks as JSON.
//! - `.mcap`: the arrays `/orders/<signal>/order_map|waterfall` and the
//!   same JSON on the summary topic.

use rerun::blueprint::Blueprint;
use rerun::AnyValues;

use super::Product;
use crate::format::cdr::Cdr;
use crate::format::mcap::{McapFile, Schema};
use crate::record::{RecordError, RrdStream};
use crate::schema::{key, PROPERTY_GEARBOUNCE, SUMMARY_TOPIC};
use crate::sim::orders::TableRunup;

/// A table's run-up and its analysis, ready to be written.
#[derive(Debug, Clone, Copy)]
pub struct OrdersProduct<'a> {
    /// The analysis.
    pub runup: &'a TableRunup,
    /// The name the recording goes by (the table's file name).
    pub variant: &'a str,
}

impl OrdersProduct<'_> {
    fn json(&self, path: &std::path::Path) -> Result<String, RecordError> {
        serde_json::to_string(self.runup).map_err(|x| RecordError::io(path, x.into()))
    }
}

impl Product for OrdersProduct<'_> {
    fn title(&self) -> String {
        format!("order analysis of {}", self.runup.source)
    }

    fn blueprint(&self) -> Blueprint {
        let signals: Vec<String> = self
            .runup
            .orders
            .signals
            .iter()
            .map(|s| s.name.clone())
            .collect();
        crate::format::rrd::collapsed_panels(Blueprint::new(crate::record::orders_view(&signals)))
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        let (rec, path) = (out.rec(), out.path());
        let r = self.runup;
        crate::record::log_orders(
            rec,
            path,
            &r.orders,
            &[],
            r.bounce_bands_hz.as_deref().unwrap_or(&[]),
            r.pinion_teeth,
        )?;
        let text = |s: &str| [rerun::components::Text::from(s)];
        rec.send_property(
            PROPERTY_GEARBOUNCE,
            &AnyValues::default()
                .with_component::<rerun::components::Text>(key::KIND, text("orders"))
                .with_component::<rerun::components::Text>(key::STATUS, text("complete"))
                .with_component::<rerun::components::Text>(key::VARIANT, text(self.variant))
                .with_component::<rerun::components::Text>(
                    key::GEARBOUNCE_VERSION,
                    text(crate::VERSION),
                )
                .with_component::<rerun::components::Text>(
                    key::ORDERS_JSON,
                    text(&self.json(path)?),
                ),
        )
        .map_err(|x| RecordError::rerun(path, x))
    }

    fn write_mcap(&self, w: &mut McapFile) -> Result<(), RecordError> {
        let f64_schema = w.add_schema(Schema::Float64MultiArray)?;
        let string_schema = w.add_schema(Schema::String)?;
        let mut c = Cdr::new();
        for (topic, dims, values) in crate::record::mcap::order_array_layout(&self.runup.orders) {
            let channel = w.add_channel(f64_schema, &topic, None)?;
            c.clear();
            c.layout(&dims);
            c.f64s(values);
            w.write(channel, 0, c.bytes())?;
        }
        w.write_design(self.variant, &[], "")?;
        let mut json = serde_json::Map::new();
        json.insert(key::KIND.into(), "orders".into());
        json.insert(key::STATUS.into(), "complete".into());
        json.insert(key::VARIANT.into(), self.variant.into());
        json.insert(key::GEARBOUNCE_VERSION.into(), crate::VERSION.into());
        json.insert(
            "orders".into(),
            serde_json::to_value(self.runup).map_err(|x| RecordError::io(w.path(), x.into()))?,
        );
        let summary = w.add_channel(string_schema, SUMMARY_TOPIC, None)?;
        c.clear();
        c.string(&serde_json::Value::Object(json).to_string());
        w.write(summary, 0, c.bytes())
    }
}
