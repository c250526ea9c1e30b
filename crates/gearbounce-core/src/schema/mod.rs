//! The recording contract, as far as it does not depend on a container:
//! every entity and topic name, unit, label and colour that the writers put
//! into `.rrd`, `.mcap` and CSV files and that the readers look for, with
//! the trace row, the event log wording, the CSV number format and the
//! property and metadata keys. Writers and readers (in the `gearbounce`
//! crate) both follow this module and never each other, so a name changes
//! in one place; how a value is laid out in a container is the `format`
//! layer's business.

pub mod csv;
pub mod events;
pub mod memory;
pub mod trace;

pub use memory::MemoryRecorder;
pub use trace::{ScalarTrace, TraceRow, SCALAR_TRACES};

/// Signed local interference of every slice, lines × slices per instant
/// (µm; negative is a gap): the `.rrd` entity and the MCAP topic.
pub const INTERFERENCE: &str = "/contact/interference_um";
/// Signed local interference of every back-flank slice, lines × slices per
/// instant (µm; negative: the back flanks are apart), present when the
/// design has a backlash.
pub const BACK_INTERFERENCE: &str = "/contact/back/interference_um";
/// The back-flank contact force of a design with backlash (N; the pair
/// carries the drive force minus this): `.rrd` entity and MCAP topic.
pub const BACK_FORCE: ScalarTrace = ScalarTrace {
    path: "/mesh/back_contact_force_n",
    label: "back-flank contact force (N)",
    rgb: [108, 52, 180],
    per_si: 1.0,
};
/// The event log: the `.rrd` text-log entity and the MCAP `Log` topic.
pub const EVENTS: &str = "/events/loss_of_contact";
/// Markers on the force plot: where contact is lost.
pub const MARKERS_LOSS: &str = "/events/markers/loss";
/// Markers on the force plot: each impact, at the peak force after it.
pub const MARKERS_IMPACT: &str = "/events/markers/impact";
/// Markers on the force plot: back-flank impacts, at their peak force.
pub const MARKERS_BACK_IMPACT: &str = "/events/markers/back_impact";
/// The slice loads of the contact pattern in 3-D (face width, path of
/// contact, load as height) (`.rrd`).
pub const LOAD_3D: &str = "/contact/load_3d";
/// The config that produced a recording, as TOML text (`.rrd`).
pub const CONFIG_ENTITY: &str = "/config";
/// Contact pattern on the plane of action (`.rrd`).
pub const PLANE: &str = "/contact/plane";
/// Contact state per line (`.rrd`: `/contact/line_state/line_N`, a state
/// timeline; `.mcap`: one topic with 1 or 0 per line).
pub const LINE_STATE: &str = "/contact/line_state";
/// The per-tooth views of a run whose teeth are numbered (`.rrd`):
/// `/teeth/pinion/<figure>`, `/teeth/wheel/<figure>`; the MCAP topics
/// `/teeth/pinion` and `/teeth/wheel` (a tooth × figure array).
pub const TEETH: &str = "/teeth";
/// The figures of each tooth, in the order of the MCAP array's columns.
pub const TOOTH_FIGURES: [&str; 7] = [
    "impacts",
    "peak_force_n",
    "time_apart_s",
    "peak_load_n",
    "back_impacts",
    "back_peak_force_n",
    "release_peak_force_n",
];
/// The shaft-order views and topics: `/shaft/spectrum/contact_force`,
/// `/shaft/spectrum/bearing_force`, `/shaft/sidebands`,
/// `/shaft/revolution/pinion`, `/shaft/revolution/wheel` (`.rrd`); the MCAP
/// topics `/shaft/spectrum` (frequency, contact force and bearing force
/// amplitudes per bin) and `/shaft/revolution/pinion|wheel` (angle and the
/// two forces per bin).
pub const SHAFT: &str = "/shaft";
/// A run-up's order analysis: in the `.rrd`, the pictures `/orders/map`
/// and `/orders/waterfall`, the plots `/orders/tracks/<signal>`, and the
/// numbers `/orders/data/<signal>/order_map|waterfall` (tensors, window ×
/// order and window × frequency); in the `.mcap`, the arrays
/// `/orders/<signal>/order_map|waterfall` at the end. The axes and the
/// tracks are in the summary.
pub const ORDERS: &str = "/orders";
/// Root of the contact pattern on the flank: `/flank/drive`, `/flank/back`
/// (the pictures), `/flank/data/<flank>/<quantity>` (the cells); in the
/// `.mcap` the topics `/flank/<flank>/<quantity>`.
pub const FLANK: &str = "/flank";
/// The cell quantities of the flank pattern, as named in its arrays and CSV.
pub const FLANK_QUANTITIES: [&str; 3] = ["mean_load_n", "peak_load_n", "contact_share"];
/// The columns of `run --pattern-csv` (led by `flank` in a design with
/// backlash).
pub const FLANK_CSV_COLUMNS: [&str; 6] = [
    "slice",
    "face_position_mm",
    "path_position_mm",
    "mean_load_n",
    "peak_load_n",
    "contact_share",
];
/// The two arrays of each signal's order analysis, by leaf name.
pub const ORDER_ARRAYS: [&str; 2] = ["order_map", "waterfall"];

/// The MCAP topic of one of a signal's order arrays ([`ORDER_ARRAYS`]):
/// `/orders/contact_force_n/order_map`.
pub fn order_array_topic(signal: &str, array: &str) -> String {
    format!("{ORDERS}/{signal}/{array}")
}

/// The `.rrd` entity of one of a signal's order arrays ([`ORDER_ARRAYS`]):
/// `/orders/data/contact_force_n/order_map`.
pub fn order_array_entity(signal: &str, array: &str) -> String {
    format!("{ORDERS}/data/{signal}/{array}")
}

/// The final summary (and a sweep's points) as JSON (`.mcap`).
pub const SUMMARY_TOPIC: &str = "/gearbounce/summary";

/// Property holding what a `.rrd` is (keys in [`key`]).
pub const PROPERTY_GEARBOUNCE: &str = "gearbounce";
/// Property holding the numeric design parameters of a `.rrd`.
pub const PROPERTY_DESIGN: &str = "design";
/// Property holding the summary figures of a run `.rrd`.
pub const PROPERTY_SUMMARY: &str = "summary";
/// Where rerun stores property `name` (the entity a reader looks for).
pub fn property_entity(name: &str) -> String {
    format!("/__properties/{name}")
}

/// The MCAP metadata record holding the design parameters.
pub const MCAP_DESIGN_METADATA: &str = "design";
/// The MCAP attachment holding the config.
pub const MCAP_CONFIG_ATTACHMENT: &str = "config.toml";

/// Keys of the [`PROPERTY_GEARBOUNCE`] property and of the MCAP summary
/// message.
pub mod key {
    /// `run`, `sweep`, `study` or `orders`.
    pub const KIND: &str = "kind";
    /// `complete`, `interrupted` or `diverged`.
    pub const STATUS: &str = "status";
    /// Design variant name.
    pub const VARIANT: &str = "variant";
    /// gearbounce version that wrote the file.
    pub const GEARBOUNCE_VERSION: &str = "gearbounce_version";
    /// rerun SDK version that wrote the file.
    pub const RERUN_VERSION: &str = "rerun_version";
    /// A run's summary figures and events, as JSON.
    pub const SUMMARY_JSON: &str = "summary_json";
    /// A sweep's points, as JSON.
    pub const POINTS_JSON: &str = "points_json";
    /// Whether a sweep holds every point's instants.
    pub const DETAIL: &str = "detail";
    /// A study's designs, metrics and ranks, as JSON.
    pub const STUDY_JSON: &str = "study_json";
    /// A table's run-up and its order analysis (axes and tracks), as JSON.
    pub const ORDERS_JSON: &str = "orders_json";
    /// A tour's chapter titles as a JSON list (`.rrd` properties).
    pub const CHAPTERS_JSON: &str = "chapters_json";
}

/// Colours given to loads (sweep curves), to variants (compare overlays)
/// and to designs (study curves), in order, as RGB.
pub const PALETTE: [[u8; 3]; 6] = [
    [220, 50, 47],
    [38, 139, 210],
    [133, 153, 0],
    [203, 75, 22],
    [108, 113, 196],
    [42, 161, 152],
];

use crate::config::trim_number;

/// The MCAP topic of a sweep curve: `/sweep/3000N/up`.
pub fn sweep_topic(load_n: f64, direction: &str) -> String {
    format!("/sweep/{}N/{direction}", trim_number(load_n))
}

/// The `.rrd` entity of one quantity of a sweep curve:
/// `/sweep/dynamic_factor/3000N/up`.
pub fn sweep_curve_entity(quantity: &str, load_n: f64, direction: &str) -> String {
    format!("/sweep/{quantity}/{}N/{direction}", trim_number(load_n))
}

/// Where a sweep point's instants go in a sweep `.rrd` written with
/// `--detail`: `/detail/3000N/up/800Hz`.
pub fn detail_prefix(load_n: f64, direction: &str, frequency_hz: f64) -> String {
    format!(
        "/detail/{}N/{direction}/{}Hz",
        trim_number(load_n),
        trim_number(frequency_hz)
    )
}

/// Which recordings this build reads: those written by gearbounce of the
/// same major.minor version, and those of the versions listed here, whose
/// schema is a subset of today's (0.1: no back flank, no study kind; 0.2:
/// no tooth numbers, no flank pattern, no run-ups).
pub const READABLE_OLDER_VERSIONS: [&str; 2] = ["0.1", "0.2"];

/// Whether a recording written by gearbounce `found` can be read.
pub fn is_readable_version(found: &str) -> bool {
    let minor = |v: &str| v.split('.').take(2).collect::<Vec<_>>().join(".");
    !found.is_empty()
        && (minor(found) == minor(crate::VERSION)
            || READABLE_OLDER_VERSIONS.contains(&minor(found).as_str()))
}
