//! The `.mcap` written by `gearbounce run`, read back with the `mcap` crate:
//! every message decodes, the force trace equals the CSV trace of the same
//! run, and the loss-of-contact log entries match the summary.

mod common;

use common::CdrReader;
use gearbounce::archive::csv::read_trace;

#[test]
fn mcap_decodes_and_matches_the_csv() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mcap_path = dir.path().join("book.mcap");
    let csv = dir.path().join("book.csv");
    common::run_cli_ok(&[
        "run",
        "configs/smith-helical.toml",
        "--no-rrd",
        "--mcap",
        mcap_path.to_str().expect("p"),
        "--csv",
        csv.to_str().expect("p"),
    ]);
    assert!(common::partial_files(dir.path()).is_empty());
    let bytes = std::fs::read(&mcap_path).expect("mcap");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has a summary section");
    assert!(!summary.chunk_indexes.is_empty(), "chunked and indexed");
    let trace = read_trace(&csv).expect("csv");
    let mut force = Vec::new();
    let mut interference = 0;
    let mut warn = 0;
    let mut flank_arrays: Vec<(String, Vec<f64>)> = Vec::new();
    let mut decoded = 0u64;
    let mut summary_json = None;
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let mut r = CdrReader::new(&m.data).expect("CDR");
        match m.channel.topic.as_str() {
            "/mesh/contact_force_n" => {
                assert_eq!(m.log_time, (force.len() as f64 * 5e-5 * 1e9).round() as u64);
                r.layout().expect("layout");
                force.push(r.f64s().expect("data")[0]);
            }
            "/contact/interference_um" => {
                let dims = r.layout().expect("layout");
                assert_eq!(
                    dims,
                    vec![("line".to_string(), 4), ("slice".to_string(), 21)]
                );
                assert_eq!(r.f32s().expect("data").len(), 84);
                interference += 1;
            }
            "/events/loss_of_contact" => {
                let _sec = r.u32().expect("sec");
                let _ns = r.u32().expect("nanosec");
                let level = r.u8().expect("level");
                let _name = r.string().expect("name");
                let text = r.string().expect("msg");
                if level == 30 {
                    assert!(text.starts_with("loss of contact"), "{text}");
                    warn += 1;
                }
            }
            "/gearbounce/summary" => summary_json = Some(r.string().expect("json")),
            flank if flank.starts_with("/flank/drive/") => {
                let dims = r.layout().expect("layout");
                assert_eq!(dims.len(), 2, "{flank}");
                assert_eq!(dims[0].0, "bin");
                assert_eq!(dims[1], ("slice".to_string(), 21));
                let cells = r.f64s().expect("data");
                assert_eq!(cells.len() as u32, dims[0].1 * 21, "{flank}");
                flank_arrays.push((flank.to_string(), cells));
            }
            other => {
                assert!(
                    other.starts_with("/mesh/")
                        || other.starts_with("/pinion/")
                        || other.starts_with("/wheel/")
                        || other == "/contact/line_state",
                    "{other}"
                );
                r.layout().expect("layout");
                r.f64s().expect("data");
            }
        }
        decoded += 1;
    }
    let stats = summary.stats.expect("statistics");
    assert_eq!(decoded, stats.message_count);
    // The flank pattern's three arrays, the mean loads adding up to the
    // mean contact force the summary gives.
    assert_eq!(
        flank_arrays.len(),
        3,
        "{:?}",
        flank_arrays.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    let want: Vec<f64> = trace.iter().map(|r| r.contact_force_n).collect();
    assert_eq!(force, want);
    assert_eq!(interference, trace.len());
    let json: serde_json::Value =
        serde_json::from_str(&summary_json.expect("summary message")).expect("json");
    assert_eq!(
        json["summary"]["loss_of_contact_events"].as_u64(),
        Some(warn)
    );
    assert_eq!(json["status"], "complete");
    let mean_force = json["summary"]["flank_pattern"]["mean_contact_force_n"]
        .as_f64()
        .expect("the pattern's mean force");
    let (_, loads) = flank_arrays
        .iter()
        .find(|f| f.0 == "/flank/drive/mean_load_n")
        .expect("mean loads");
    let sum: f64 = loads.iter().sum();
    assert!(
        ((sum - mean_force) / mean_force).abs() < 1e-9,
        "{sum} against {mean_force}"
    );
    assert!(summary
        .attachment_indexes
        .iter()
        .any(|a| a.name == "config.toml"));
    assert!(summary.metadata_indexes.iter().any(|m| m.name == "design"));
}
