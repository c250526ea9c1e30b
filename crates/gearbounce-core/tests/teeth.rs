//! Numbered teeth and their errors against calculations separate from the
//! time march: nothing changes without errors (every parity fixture, bit
//! for bit); runout on a pair in contact gives the force of the book's
//! section 5.1 receptance model, in proportion; pitch errors make the
//! settled response repeat every pinion turn, and with both gears' errors
//! every hunting period; below the book case's bounce band a proud tooth,
//! which the static balance has carry the mesh alone the longest, makes the
//! pair bounce once a turn and is the hardest striker; on a mesh that
//! bounces every cycle the tooth that stands furthest back from the tooth
//! before it strikes hardest (a proud tooth's follower, or a tooth set
//! back), and the table names a proud tooth by its release; and the static
//! transmission error steps as a hand calculation of the stiffnesses says.

mod common;

use common::{design, design_from, fixture, octave_trace};
use gearbounce_core::config::Design;
use gearbounce_core::linear::receptance::{
    force_per_te, mean_stiffness_and_te_harmonic, static_transmission_error,
    static_transmission_error_of_teeth, StaticPoint,
};
use gearbounce_core::model::{ContactModel, ToothMesh};
use gearbounce_core::schema::{MemoryRecorder, TraceRow};
use gearbounce_core::sim::shaft::Gear;
use gearbounce_core::sim::Simulation;

/// `--set` values for `z` teeth with every pitch deviation zero.
fn zero_list(z: usize) -> String {
    format!("[{}]", vec!["0.0"; z].join(", "))
}

/// The scalar bits of every row (the columns a run without teeth has).
fn bits(rows: &[TraceRow]) -> Vec<[u64; 12]> {
    rows.iter()
        .map(|r| {
            let mut out = [0u64; 12];
            for (o, v) in out.iter_mut().zip(r.scalars_si()) {
                *o = v.to_bits();
            }
            out[8] = r.mesh_shift_m.to_bits();
            out[9] = u64::from(r.slices_in_contact);
            out[10] = r.back_contact_force_n.to_bits();
            out[11] = u64::from(r.back_slices_in_contact);
            out
        })
        .collect()
}

fn run_plain(d: &Design) -> MemoryRecorder {
    let mut rec = MemoryRecorder::default();
    Simulation::new(d).run(&mut rec, None).expect("runs");
    rec
}

fn run(d: &Design) -> MemoryRecorder {
    let mut rec = MemoryRecorder::with_interference();
    Simulation::new(d).run(&mut rec, None).expect("runs");
    rec
}

/// The parity cases' overrides (tests/parity.rs), each with its fixture.
fn parity_cases() -> Vec<(Vec<&'static str>, &'static str)> {
    vec![
        (vec![], "book_3000N_800Hz_trace.csv"),
        (
            vec!["run.mean_load_n=1500", "run.mesh_frequency_hz=1234"],
            "case_1500N_1234Hz_trace.csv",
        ),
        (
            vec![
                "run.mean_load_n=10000",
                "run.mesh_frequency_hz=450",
                "mesh.face_width_m=0.08",
                "mesh.base_pitch_m=0.01476",
                "mesh.misalignment_m=15e-6",
                "mesh.tip_relief_m=40e-6",
                "mesh.relief_start_fraction=0.25",
                "mesh.tan_base_helix=0.25",
                "mesh.tooth_stiffness_n_per_m2=1.2e10",
                "mesh.tooth_damping_n_s_per_m2=8e4",
                "mesh.slices=15",
                "mesh.contact_lines=3",
            ],
            "geom15x3_10000N_450Hz_trace.csv",
        ),
        (
            vec![
                "run.mean_load_n=5000",
                "run.mesh_frequency_hz=600",
                "run.time_step_s=2.5e-5",
                "run.meshes=30",
                "pinion.lateral_stiffness_n_per_m=3e7",
                "wheel.lateral_stiffness_n_per_m=5e7",
                "pinion.lateral_mass_kg=25",
                "wheel.lateral_mass_kg=60",
                "pinion.torsional_stiffness_n_per_m=6e6",
                "wheel.torsional_stiffness_n_per_m=1.2e7",
                "pinion.torsional_mass_kg=15",
                "wheel.torsional_mass_kg=80",
                "mesh.tan_base_helix=0",
                "mesh.slices=20",
                "mesh.contact_lines=2",
            ],
            "spur20x2_5000N_600Hz_trace.csv",
        ),
    ]
}

#[test]
fn teeth_and_zero_errors_change_nothing_in_any_parity_case() {
    let (z1, z2) = (37, 59);
    let teeth = [format!("pinion.teeth={z1}"), format!("wheel.teeth={z2}")];
    let zeros = [
        format!("errors.pinion_pitch_m={}", zero_list(z1)),
        format!("errors.wheel_pitch_m={}", zero_list(z2)),
        "errors.pinion_runout_m=0".to_string(),
        "errors.wheel_runout_m=0".to_string(),
        "errors.pinion_runout_phase_rad=1.3".to_string(),
    ];
    // The back flanks too, on the book case.
    let mut cases = parity_cases();
    cases.push((vec!["mesh.backlash_m=60e-6", "run.mean_load_n=800"], ""));
    for (overrides, trace) in cases {
        let plain = design(&overrides);
        let mut with_teeth: Vec<&str> = overrides.clone();
        with_teeth.extend(teeth.iter().map(String::as_str));
        let numbered = design(&with_teeth);
        let mut with_zeros = with_teeth.clone();
        with_zeros.extend(zeros.iter().map(String::as_str));
        let zeroed = design(&with_zeros);
        assert!(
            zeroed.errors().is_some(),
            "the [errors] section is made by --set"
        );
        let (a, b, c) = (run(&plain), run(&numbered), run(&zeroed));
        assert_eq!(bits(&a.rows), bits(&b.rows), "{trace}: teeth alone");
        assert_eq!(bits(&a.rows), bits(&c.rows), "{trace}: zero errors");
        let to_bits = |m: &MemoryRecorder| -> Vec<Vec<u64>> {
            m.interference_m
                .iter()
                .map(|v| v.iter().map(|x| x.to_bits()).collect())
                .collect()
        };
        assert_eq!(to_bits(&a), to_bits(&c), "{trace}: every slice");
        // And so against the book's program, as tests/parity.rs checks.
        if !trace.is_empty() {
            let reference = octave_trace(&fixture(trace));
            let exact = reference
                .iter()
                .enumerate()
                .filter(|(i, &(f, x))| {
                    c.rows[*i].contact_force_n == f && c.rows[i + 1].pinion_lateral_m * 1e6 == x
                })
                .count();
            let peak = reference.iter().map(|r| r.0.abs()).fold(0.0, f64::max);
            for (i, &(f, _)) in reference.iter().enumerate() {
                assert!(
                    (c.rows[i].contact_force_n - f).abs() <= 1e-9 * peak,
                    "{trace} step {i}"
                );
            }
            if trace.starts_with("book") {
                assert_eq!(exact, 500, "the book's trace to the last bit");
            }
        }
        // The pair on the pitch line is named at every instant.
        assert!(c
            .rows
            .iter()
            .all(|r| r.pinion_tooth >= 1 && r.wheel_tooth >= 1));
        assert!(a.rows.iter().all(|r| r.pinion_tooth == 0));
    }
}

/// The heavily loaded pair (stays in contact), exact phase, with `z1`
/// pinion teeth at pinion shaft frequency `shaft_hz` and a pinion runout of
/// `runout_m`, run for `seconds`.
fn runout_case(shaft_hz: f64, runout_m: f64, z1: u32) -> Design {
    design_from(
        "configs/heavy-load.toml",
        &[
            &format!("run.mesh_frequency_hz={}", shaft_hz * f64::from(z1)),
            "run.phase=exact",
            "run.time_step_s=1e-5",
            &format!("run.meshes={}", (2.0 * shaft_hz * f64::from(z1)).round()),
            &format!("pinion.teeth={z1}"),
            "wheel.teeth=31",
            &format!("errors.pinion_runout_m={runout_m}"),
        ],
    )
}

/// The contact force's amplitude at `hz` over the run's last second (N):
/// a direct Fourier sum over a whole number of periods.
fn amplitude_at(rows: &[TraceRow], dt: f64, hz: f64) -> f64 {
    let n = (1.0 / dt).round() as usize;
    let cycles = (hz * n as f64 * dt).floor();
    let n = (cycles / (hz * dt)).round() as usize;
    let rows = &rows[rows.len() - n..];
    let (mut re, mut im) = (0.0, 0.0);
    for r in rows {
        let a = std::f64::consts::TAU * hz * r.time_s;
        re += r.contact_force_n * a.cos();
        im += r.contact_force_n * a.sin();
    }
    2.0 * (re * re + im * im).sqrt() / n as f64
}

#[test]
fn pinion_runout_drives_the_force_the_receptance_model_predicts() {
    let z1 = 13;
    for shaft_hz in [40.0, 100.0, 200.0, 300.0] {
        let runout_m = 10e-6;
        let d = runout_case(shaft_hz, runout_m, z1);
        let rec = run(&d);
        let summary = rec.summary.as_ref().expect("summary");
        assert_eq!(summary.loss_of_contact_events, 0, "stays in contact");
        let simulated = amplitude_at(&rec.rows, d.run().time_step_s(), shaft_hz);
        // Section 5.1: the mesh force per metre of displacement excitation,
        // with the mean mesh stiffness under the static load.
        let points = static_transmission_error(&d, 400);
        let (k, _) = mean_stiffness_and_te_harmonic(&points);
        let c = k / d.mesh().tooth_stiffness_n_per_m2() * d.mesh().tooth_damping_n_s_per_m2();
        let predicted = force_per_te(&d, shaft_hz, k, c).norm() * runout_m;
        let ratio = simulated / predicted;
        eprintln!("{shaft_hz} Hz: simulated {simulated:.4} N, receptance model {predicted:.4} N");
        assert!(
            (ratio - 1.0).abs() < 0.02,
            "{shaft_hz} Hz: simulated {simulated} N, receptance model {predicted} N"
        );
    }
}

#[test]
fn twice_the_runout_gives_twice_the_response() {
    let (z1, shaft_hz) = (13, 100.0);
    let one = run(&runout_case(shaft_hz, 5e-6, z1));
    let two = run(&runout_case(shaft_hz, 10e-6, z1));
    let dt = 1e-5;
    let (a, b) = (
        amplitude_at(&one.rows, dt, shaft_hz),
        amplitude_at(&two.rows, dt, shaft_hz),
    );
    assert!((b / a - 2.0).abs() < 1e-3, "{a} N and {b} N");
}

/// The heavy-load pair with `z1`/`z2` teeth and the given errors, steady
/// enough to be settled by its end.
fn settled(errors: &[String]) -> (Design, MemoryRecorder) {
    let mut o = vec![
        "run.mesh_frequency_hz=1000".to_string(),
        "run.phase=exact".to_string(),
        "run.meshes=4000".to_string(),
        "pinion.teeth=7".to_string(),
        "wheel.teeth=9".to_string(),
    ];
    o.extend(errors.iter().cloned());
    let o: Vec<&str> = o.iter().map(String::as_str).collect();
    let d = design_from("configs/heavy-load.toml", &o);
    let mut rec = MemoryRecorder::default();
    Simulation::new(&d).run(&mut rec, None).expect("runs");
    (d, rec)
}

/// The largest change of the contact force between instants `lag` apart
/// over the last `span` instants, relative to the force's range there.
fn mismatch(rows: &[TraceRow], lag: usize, span: usize) -> f64 {
    let n = rows.len();
    let tail = &rows[n - span - lag..n];
    let (lo, hi) = tail.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| {
        (lo.min(r.contact_force_n), hi.max(r.contact_force_n))
    });
    (0..span)
        .map(|i| (tail[i + lag].contact_force_n - tail[i].contact_force_n).abs())
        .fold(0.0, f64::max)
        / (hi - lo)
}

#[test]
fn pitch_errors_repeat_every_pinion_turn_and_both_every_hunting_period() {
    let p = 20; // steps per mesh at 1 kHz and 50 µs
    let pinion = "errors.pinion_pitch_m=[0, 3e-6, -2e-6, 5e-6, 1e-6, -4e-6, 0]".to_string();
    let (_, rec) = settled(std::slice::from_ref(&pinion));
    let rows = &rec.rows;
    assert!(
        mismatch(rows, 7 * p, 63 * p) < 1e-6,
        "repeats every 7 meshes"
    );
    assert!(
        mismatch(rows, p, 63 * p) > 1e-2,
        "does not repeat every mesh"
    );
    let wheel = "errors.wheel_pitch_m=[2e-6, 0, 0, -3e-6, 0, 4e-6, 0, -1e-6, 0]".to_string();
    let (d, rec) = settled(&[pinion, wheel]);
    let hunting = d.teeth().expect("teeth").hunting_meshes() as usize;
    assert_eq!(hunting, 63);
    let rows = &rec.rows;
    assert!(
        mismatch(rows, hunting * p, 63 * p) < 1e-6,
        "repeats every 63 meshes"
    );
    assert!(
        mismatch(rows, 7 * p, 63 * p) > 1e-2,
        "not every pinion turn"
    );
    assert!(mismatch(rows, 9 * p, 63 * p) > 1e-2, "nor every wheel turn");
}

/// The book's pair with 37 and 59 teeth and pinion tooth 7 standing
/// `proud_m` proud, run in exact phase over a hunting period after a 50 ms
/// settling time, with `more` overrides.
fn proud_tooth(config: &str, proud_m: f64, more: &[&str]) -> Design {
    let mut pitch = vec!["0.0".to_string(); 37];
    pitch[6] = format!("{proud_m}");
    let list = format!("errors.pinion_pitch_m=[{}]", pitch.join(", "));
    let mut o = vec![
        "run.phase=exact",
        "run.settle_s=0.05",
        "pinion.teeth=37",
        "wheel.teeth=59",
        list.as_str(),
    ];
    o.extend(more);
    design_from(config, &o)
}

#[test]
fn each_tooth_carries_the_load_the_static_balance_gives_it() {
    // Heavily loaded and slow (50 Hz mesh): the dynamic load each tooth
    // carries is its static one, which the force balance of every line at
    // each mesh position gives apart from the time march; the proud tooth 7
    // and an ordinary tooth 20 alike.
    let proud_m = 5e-6;
    let d = proud_tooth(
        "configs/heavy-load.toml",
        proud_m,
        &[
            "run.mesh_frequency_hz=50",
            "run.meshes=2223",
            "run.settle_s=1",
        ],
    );
    let rec = run_plain(&d);
    let summary = rec.summary.as_ref().expect("summary");
    assert_eq!(summary.loss_of_contact_events, 0, "stays in contact");
    let per_tooth = &summary.teeth.as_ref().expect("teeth").per_tooth;
    let (teeth, slices) = (tooth_mesh(&d), d.mesh().slices());
    let points = static_transmission_error_of_teeth(&d, 40, 37);
    for tooth in [7u32, 20] {
        let mut static_peak: f64 = 0.0;
        for p in &points {
            for (t, load) in line_teeth_and_loads(&teeth, slices, p) {
                if t == tooth {
                    static_peak = static_peak.max(load);
                }
            }
        }
        let dynamic = per_tooth.pinion[tooth as usize - 1].peak_load_n;
        eprintln!(
            "tooth {tooth}: peak load {dynamic:.1} N in the march, {static_peak:.1} N static"
        );
        assert!(
            (dynamic / static_peak - 1.0).abs() < 0.03,
            "tooth {tooth}: {dynamic} N against {static_peak} N"
        );
    }
}

#[test]
fn a_proud_pinion_tooth_in_the_bouncing_book_case_is_named_by_the_teeth_it_makes_strike() {
    // At 800 Hz the pair bounces every mesh. The proud tooth holds the
    // mesh apart while it is in mesh, and the teeth that follow it close
    // the deeper gap it leaves: they strike hardest, the proud tooth and
    // the teeth far from it not. (A regression pin of the march's
    // behaviour, from the per-tooth table.)
    let d = proud_tooth("configs/smith-helical.toml", 8e-6, &["run.meshes=2223"]);
    let rec = run_plain(&d);
    let summary = rec.summary.as_ref().expect("summary");
    assert!(summary.loss_of_contact_events > 2000, "it bounces");
    let per_tooth = &summary.teeth.as_ref().expect("teeth").per_tooth;
    let hardest = per_tooth.hardest(Gear::Pinion).expect("impacts");
    eprintln!(
        "hardest striker: pinion tooth {} ({} impacts, peak force after them {:.0} N)",
        hardest.tooth, hardest.impacts, hardest.peak_force_n
    );
    assert_eq!(
        hardest.tooth,
        deepest_step(d.errors().expect("errors").pinion_pitch_m()),
        "{:?}",
        per_tooth.pinion
    );
    assert_eq!(hardest.tooth, 8);
    // The impact the proud tooth leads to is its release's: the hardest
    // impact of the run follows tooth 7 leaving, and its own impacts, the
    // early returns onto it, are the softest.
    let release = per_tooth.hardest_release(Gear::Pinion).expect("releases");
    assert_eq!(release.tooth, 7, "{:?}", per_tooth.pinion);
    assert_eq!(release.release_peak_force_n, hardest.peak_force_n);
    let proud = &per_tooth.pinion[6];
    assert!(proud.impacts > 0);
    assert!(
        per_tooth
            .pinion
            .iter()
            .filter(|s| s.impacts > 0)
            .all(|s| s.peak_force_n >= proud.peak_force_n),
        "{:?}",
        per_tooth.pinion
    );
    // Every impact and gap names a pair.
    assert!(summary
        .events
        .iter()
        .all(|e| e.lost_pair.is_some() && (e.impact_index.is_none() || e.impact_pair.is_some())));
}

/// The pinion tooth that carries the whole static load alone for the most
/// mesh positions of one pinion turn, numbered from 1, with that count and
/// the count of an ordinary tooth (the median); none when no tooth stands
/// out. From the static force balance of every line at `positions`
/// positions a cycle, apart from the time march. Where one tooth carries
/// the mesh alone the mesh is at its softest; a proud tooth that stands
/// out by more than the teeth deflect under the load takes the load early
/// and keeps it late.
fn tooth_carrying_the_load_alone_longest(d: &Design, positions: usize) -> Option<(u32, u32, u32)> {
    let z1 = d.teeth().expect("numbered teeth").pinion();
    let (teeth, slices) = (tooth_mesh(d), d.mesh().slices());
    let mut alone = vec![0u32; z1 as usize];
    for p in static_transmission_error_of_teeth(d, positions, u64::from(z1)) {
        let mut loaded = line_teeth_and_loads(&teeth, slices, &p).filter(|&(_, load)| load > 0.0);
        if let (Some((tooth, _)), None) = (loaded.next(), loaded.next()) {
            alone[tooth as usize - 1] += 1;
        }
    }
    let mut sorted = alone.clone();
    sorted.sort_unstable();
    let (longest, median) = (sorted[sorted.len() - 1], sorted[sorted.len() / 2]);
    let mut at_longest = (1..=z1).filter(|&t| alone[t as usize - 1] == longest);
    match (at_longest.next(), at_longest.next()) {
        (Some(t), None) => Some((t, longest, median)),
        _ => None,
    }
}

/// Each contact line's pinion tooth (numbered from 1) and static load (N)
/// at a point of [`static_transmission_error_of_teeth`] (cycles counted
/// from 0) of a design with `slices` slices and numbered `teeth`: the
/// line's pair as the numbering convention gives it
/// ([`ToothMesh::pair_on_line`]).
fn line_teeth_and_loads<'a>(
    teeth: &'a ToothMesh,
    slices: usize,
    p: &'a StaticPoint,
) -> impl Iterator<Item = (u32, f64)> + 'a {
    let cycle = (p.mesh_fraction - 1e-9).floor() as u64;
    p.slice_load_n
        .chunks(slices)
        .enumerate()
        .map(move |(line, loads)| (teeth.pair_on_line(cycle, line).pinion, loads.iter().sum()))
}

/// The numbered teeth of `d`, which numbers them.
fn tooth_mesh(d: &Design) -> ToothMesh {
    ToothMesh::new(d, &ContactModel::new(d.mesh())).expect("numbered teeth")
}

#[test]
fn a_proud_pinion_tooth_makes_the_book_case_bounce_below_its_band_and_strikes_itself() {
    // At 500 to 540 Hz, just below the speeds where the book case's ideal
    // teeth start to bounce (550 Hz), its mesh stays in contact. A pinion
    // tooth 7 standing 20 µm proud (within the 25 µm tip relief; about the
    // ISO 1328 grade 8 single-pitch tolerance of this pinion) stands out by
    // more than the teeth deflect under the load, so it takes the load
    // early and keeps it late: the static balance has it carry the mesh
    // alone longer than any other tooth. Once or twice a pinion turn the
    // pair comes apart at tooth 7 and strikes again on tooth 7, the hardest
    // striker at every speed (at 540 Hz its follower, tooth 8, also strikes
    // as tooth 7 leaves, softly). A tooth set back as far, which the load
    // never reaches, makes no bounce.
    let ideal = proud_tooth("configs/smith-helical.toml", 0.0, &["run.meshes=2223"]);
    assert_eq!(
        tooth_carrying_the_load_alone_longest(&ideal, 40),
        None,
        "ideal teeth are all alike"
    );
    let proud_m = 20e-6;
    let d = proud_tooth("configs/smith-helical.toml", proud_m, &["run.meshes=2223"]);
    let (alone, positions, ordinary) =
        tooth_carrying_the_load_alone_longest(&d, 40).expect("one tooth stands out");
    eprintln!(
        "static balance: tooth {alone} carries the load alone at {positions} positions of a \
         turn, an ordinary tooth at {ordinary} (40 a mesh cycle)"
    );
    for mesh_frequency_hz in [500, 520, 540] {
        let f = format!("run.mesh_frequency_hz={mesh_frequency_hz}");
        let more = ["run.meshes=2223", f.as_str()];
        for error_m in [0.0, -proud_m] {
            let d = proud_tooth("configs/smith-helical.toml", error_m, &more);
            let rec = run_plain(&d);
            let summary = rec.summary.as_ref().expect("summary");
            assert_eq!(
                summary.loss_of_contact_events, 0,
                "{mesh_frequency_hz} Hz, tooth 7 at {error_m} m: in contact"
            );
        }
        let d = proud_tooth("configs/smith-helical.toml", proud_m, &more);
        let rec = run_plain(&d);
        let summary = rec.summary.as_ref().expect("summary");
        let per_tooth = &summary.teeth.as_ref().expect("teeth").per_tooth;
        let hardest = per_tooth.hardest(Gear::Pinion).expect("it bounces");
        let impacts: u32 = per_tooth.pinion.iter().map(|s| s.impacts).sum();
        // Whole pinion turns after settling.
        let settled_meshes = (d.total_steps() - d.settle_steps()) as f64 / d.steps_per_mesh();
        let z1 = d.teeth().expect("numbered teeth").pinion();
        let turns = (settled_meshes / f64::from(z1)).floor() as u32;
        eprintln!(
            "{mesh_frequency_hz} Hz: {} loss-of-contact events; pinion tooth {} struck {} of \
             {impacts} times after settling ({turns} turns), peak force after them {:.0} N",
            summary.loss_of_contact_events, hardest.tooth, hardest.impacts, hardest.peak_force_n
        );
        assert_eq!(hardest.tooth, alone, "{:?}", per_tooth.pinion);
        assert!(hardest.impacts >= turns, "at least once a turn");
        assert!(2 * hardest.impacts > impacts, "most of the impacts");
    }
}

/// The tooth that stands furthest back from the tooth before it, numbered
/// from 1: the largest e_(k−1) − e_k of the cumulative deviations `pitch_m`
/// (tooth 1 follows the last). At the handover from one pair to the next the
/// new pair must close that step as well as the gap, so on a mesh that
/// bounces every cycle it comes in fastest: the quasi-static rule for which
/// tooth strikes hardest, apart from the time march.
fn deepest_step(pitch_m: &[f64]) -> u32 {
    let n = pitch_m.len();
    let step = |k: usize| pitch_m[(k + n - 1) % n] - pitch_m[k];
    let k = (0..n)
        .max_by(|&a, &b| step(a).total_cmp(&step(b)))
        .expect("teeth");
    k as u32 + 1
}

#[test]
fn the_tooth_that_stands_back_from_the_one_before_strikes_hardest() {
    // Pinion tooth 7 proud by 8 µm or set back by 8 µm on the bouncing book
    // case, over the top of its bounce band: the step rule names tooth 8
    // (proud 7 leaves it a step behind) and tooth 7 (set back from tooth 6),
    // and the per-tooth table names the same teeth, at every speed.
    for mesh_frequency_hz in [800, 850, 900] {
        for proud_m in [8e-6, -8e-6] {
            let f = format!("run.mesh_frequency_hz={mesh_frequency_hz}");
            let d = proud_tooth(
                "configs/smith-helical.toml",
                proud_m,
                &["run.meshes=2223", f.as_str()],
            );
            let rec = run_plain(&d);
            let summary = rec.summary.as_ref().expect("summary");
            assert!(summary.loss_of_contact_events > 2000, "it bounces");
            let per_tooth = &summary.teeth.as_ref().expect("teeth").per_tooth;
            let hardest = per_tooth.hardest(Gear::Pinion).expect("impacts");
            let rule = deepest_step(d.errors().expect("errors").pinion_pitch_m());
            eprintln!(
                "{mesh_frequency_hz} Hz, tooth 7 at {:+.0} um: the rule names tooth {rule}, \
                 the table tooth {} ({:.0} N)",
                proud_m * 1e6,
                hardest.tooth,
                hardest.peak_force_n
            );
            assert_eq!(hardest.tooth, rule, "{:?}", per_tooth.pinion);
        }
    }
}

#[test]
fn one_tooth_pitch_error_steps_the_static_transmission_error_as_a_hand_calculation_says() {
    // A spur pair with no relief and no misalignment: every slice of a line
    // in contact touches, so the static balance is W = k·w·S·Σ_j (TE + e_j)
    // over the lines in contact. A small error leaves both lines touching:
    // TE = (W/(k·w·S) − e)/2; a large one lifts the other line off, and the
    // proud pair carries the load alone: TE = W/(k·w·S) − e.
    let z1 = 11;
    for e in [1e-6, 6e-6] {
        let mut pitch = vec!["0.0".to_string(); z1];
        pitch[2] = format!("{e}"); // tooth 3
        let d = design(&[
            "mesh.tan_base_helix=0",
            "mesh.tip_relief_m=0",
            "mesh.misalignment_m=0",
            "mesh.contact_lines=2",
            "mesh.slices=5",
            &format!("pinion.teeth={z1}"),
            "wheel.teeth=23",
            &format!("errors.pinion_pitch_m=[{}]", pitch.join(", ")),
        ]);
        let m = d.mesh();
        let s = m.slices() as f64;
        let per_slice = m.tooth_stiffness_n_per_m2() * m.face_width_m() / s;
        let one_line = d.run().mean_load_n() / (per_slice * s);
        let base = one_line / 2.0;
        let stepped = if base - e / 2.0 > 0.0 {
            base - e / 2.0
        } else {
            one_line - e
        };
        let points = static_transmission_error_of_teeth(&d, 10, z1 as u64);
        // Pair q = m − o_j; tooth 3 is q ≡ 2: on line o = 0 in cycle 2 and
        // on line o = −1 in cycle 1.
        for p in &points {
            let cycle = (p.mesh_fraction - 1e-9).floor() as u64;
            let want = if cycle == 1 || cycle == 2 {
                stepped
            } else {
                base
            };
            assert!(
                (p.transmission_error_m - want).abs() <= 1e-12 * one_line,
                "{e} m, cycle {cycle}: {} against {want}",
                p.transmission_error_m
            );
        }
    }
}

#[test]
fn tooth_counts_and_errors_are_checked_like_every_key() {
    let path = common::root().join("configs/smith-helical.toml");
    let refused = |overrides: &[&str], needles: &[&str]| {
        let o: Vec<gearbounce_core::config::Override> = overrides
            .iter()
            .map(|s| s.parse().expect("override"))
            .collect();
        let e = gearbounce_core::config::load(&path, &o).expect_err("refused");
        let text = e.to_string();
        for n in needles {
            assert!(text.contains(n), "{overrides:?}: missing {n:?} in {text}");
        }
    };
    refused(
        &["pinion.teeth=25"],
        &["pinion.teeth", "needs wheel.teeth too"],
    );
    refused(
        &["pinion.teeth=2", "wheel.teeth=40"],
        &["--set pinion.teeth=2", "from 3 to 1000"],
    );
    refused(
        &["errors.pinion_runout_m=10e-6"],
        &["[errors]", "give [pinion] teeth and [wheel] teeth"],
    );
    refused(
        &[
            "pinion.teeth=3",
            "wheel.teeth=5",
            "errors.pinion_pitch_m=[0, 1e-6]",
        ],
        &[
            "errors.pinion_pitch_m",
            "a list of 2",
            "one value per tooth: 3 values",
        ],
    );
    refused(
        &[
            "pinion.teeth=3",
            "wheel.teeth=5",
            "errors.pinion_pitch_m=[0, 1e-6, 0.01]",
        ],
        &["errors.pinion_pitch_m[3]", "0.01"],
    );
    refused(
        &[
            "pinion.teeth=3",
            "wheel.teeth=5",
            "errors.wheel_runout_m=-1e-6",
        ],
        &["errors.wheel_runout_m", "from 0"],
    );
    refused(
        &[
            "pinion.teeth=3",
            "wheel.teeth=5",
            "errors.pinion_pitch_std_m=1e-3",
        ],
        &["errors.pinion_pitch_std_m", "a quarter of"],
    );
    refused(
        &["pinion.teeth=3", "wheel.teeth=5", "errors.seed=-1"],
        &["errors.seed", "from 0"],
    );
    refused(
        &[
            "pinion.teeth=3",
            "wheel.teeth=5",
            "errors.pinion_runout_phase_rad=nan",
        ],
        &["errors.pinion_runout_phase_rad"],
    );
    refused(
        &["pinion.teeth=3", "wheel.teeth=5", "errors.nonsense=1"],
        &["nonsense"],
    );
    // The drawn scatter: reproducible from the seed, closed round the gear
    // and centred, with the asked spread.
    let draw = |seed: &str| {
        let d = design(&[
            "pinion.teeth=400",
            "wheel.teeth=401",
            "errors.pinion_pitch_std_m=3e-6",
            &format!("errors.seed={seed}"),
        ]);
        d.errors().expect("errors").pinion_pitch_m().to_vec()
    };
    let (a, b, c) = (draw("5"), draw("5"), draw("6"));
    assert_eq!(a, b, "the same seed draws the same deviations");
    assert_ne!(a, c);
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    assert!(mean.abs() < 1e-18, "centred: {mean}");
    let single: Vec<f64> = (0..a.len())
        .map(|k| a[k] - a[(k + a.len() - 1) % a.len()])
        .collect();
    let sd = (single.iter().map(|x| x * x).sum::<f64>() / single.len() as f64).sqrt();
    assert!((sd / 3e-6 - 1.0).abs() < 0.15, "single-pitch spread {sd}");
}
