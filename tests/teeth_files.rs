//! The per-tooth table through the files: a run of the bouncing book case
//! with one proud pinion tooth, written to `.mcap` and `.rrd`, read back by
//! `inspect` from each; the `.mcap`'s tooth × figure arrays decoded with the
//! `mcap` crate and checked against the summary both files carry.

mod common;

use common::CdrReader;
use gearbounce::schema::TOOTH_FIGURES;

/// The pinion rows `inspect` prints: (tooth, impacts, peak force after
/// impact, peak force after the tooth's release, marks).
fn pinion_rows(out: &str) -> Vec<(u32, u32, f64, f64, String)> {
    out.lines()
        .skip_while(|l| !l.trim_start().starts_with("pinion tooth"))
        .skip(1)
        .take_while(|l| !l.trim_start().starts_with("wheel tooth"))
        .map(|l| {
            let (cols, marks) = l.split_once("<-").unwrap_or((l, ""));
            let v: Vec<&str> = cols.split_whitespace().collect();
            let num = |i: usize| v[i].parse::<f64>().expect("number");
            (
                num(0) as u32,
                num(1) as u32,
                num(3),
                num(5),
                marks.trim().to_string(),
            )
        })
        .collect()
}

#[test]
fn the_per_tooth_table_names_the_proud_tooth_by_its_release_in_both_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mcap_path = dir.path().join("proud.mcap");
    let rrd_path = dir.path().join("proud.rrd");
    let mut pitch = vec!["0"; 37];
    pitch[6] = "8e-6";
    let list = format!("errors.pinion_pitch_m=[{}]", pitch.join(","));
    common::run_cli_ok(&[
        "run",
        "configs/smith-helical.toml",
        "--set",
        "pinion.teeth=37",
        "--set",
        "wheel.teeth=59",
        "--set",
        "run.phase=exact",
        "--set",
        "run.settle_s=0.05",
        "--set",
        &list,
        "--hunting-periods",
        "1",
        "--mcap",
        mcap_path.to_str().expect("p"),
        "--rrd",
        rrd_path.to_str().expect("p"),
    ]);
    let table = |path: &std::path::Path| {
        let out = common::run_cli_ok(&["inspect", path.to_str().expect("p")]);
        String::from_utf8(out.stdout).expect("utf-8")
    };
    let (from_mcap, from_rrd) = (table(&mcap_path), table(&rrd_path));
    let rows = pinion_rows(&from_mcap);
    assert_eq!(rows.len(), 37, "{from_mcap}");
    assert_eq!(
        rows,
        pinion_rows(&from_rrd),
        "the same table from both files"
    );
    // Every tooth meets the mesh 59 times in a hunting period, and the
    // pair bounces at almost every mesh.
    assert!(rows.iter().all(|r| r.1 >= 55), "{rows:?}");
    let marked = |mark: &str| {
        rows.iter()
            .filter(|r| r.4.contains(mark))
            .map(|r| r.0)
            .collect::<Vec<_>>()
    };
    assert_eq!(
        marked("hardest impact after its release"),
        vec![7],
        "{from_mcap}"
    );
    // Tooth 8, a step behind the proud tooth 7, strikes hardest (the step
    // rule of the core's teeth tests).
    assert_eq!(marked("hardest striker"), vec![8], "{from_mcap}");
    // The proud tooth's own impacts are the softest.
    let proud = rows[6].2;
    assert!(rows.iter().all(|r| r.2 >= proud), "{rows:?}");

    // The .mcap's arrays: tooth × figure, the figures of the summary.
    let bytes = std::fs::read(&mcap_path).expect("mcap");
    let mut pinion = None;
    let mut summary_json = None;
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let mut r = CdrReader::new(&m.data).expect("CDR");
        match m.channel.topic.as_str() {
            "/teeth/pinion" => {
                let dims = r.layout().expect("layout");
                pinion = Some((dims, r.f64s().expect("data")));
            }
            "/gearbounce/summary" => summary_json = Some(r.string().expect("json")),
            _ => {}
        }
    }
    let (dims, values) = pinion.expect("/teeth/pinion");
    assert_eq!(
        dims,
        vec![
            ("tooth".to_string(), 37),
            ("figure".to_string(), TOOTH_FIGURES.len() as u32)
        ]
    );
    let json: serde_json::Value =
        serde_json::from_str(&summary_json.expect("summary")).expect("json");
    let stats = json["summary"]["teeth"]["per_tooth"]["pinion"]
        .as_array()
        .expect("pinion rows");
    for (tooth, row) in values.chunks(TOOTH_FIGURES.len()).enumerate() {
        for (figure, &value) in TOOTH_FIGURES.iter().zip(row) {
            let want = stats[tooth][figure].as_f64().expect("figure");
            assert_eq!(value, want, "tooth {} {figure}", tooth + 1);
        }
    }
    let release = TOOTH_FIGURES
        .iter()
        .position(|f| *f == "release_peak_force_n")
        .expect("figure");
    let (hardest, _) = values
        .chunks(TOOTH_FIGURES.len())
        .enumerate()
        .max_by(|a, b| a.1[release].total_cmp(&b.1[release]))
        .expect("rows");
    assert_eq!(hardest + 1, 7);
}
