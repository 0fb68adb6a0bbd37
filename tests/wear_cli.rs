//! `knee_sim wear` end to end on synthetic recordings whose accumulators are written by
//! hand: a pin-on-flat node (straight sliding, CS = 0) and a circular-sliding node
//! (CS = 1/2). The expected numbers are the paper's formulas (eq. 36–42, docs/conventions.md §6)
//! evaluated here, independently of the library's wear code.

mod support;

use std::path::Path;
use std::process::Output;
use support::{knee_sim, scratch};

use knee_core::anatomy::Condyle;
use knee_core::wear::{NodeAccumulator, WearNode};
use knee_io::record::{read_wear_cycles, RecordOptions, Recorder, WearEncoding, WearWriter};
use nalgebra::Vector3;

const AREA: f64 = 1.6e-7; // (0.4 mm)²
const THICK: f64 = 0.008;

fn nodes() -> Vec<WearNode> {
    let n = |x: f64, z: f64, c| WearNode {
        position: Vector3::new(x, 0.01, z),
        area: AREA,
        thickness: THICK,
        condyle: c,
    };
    vec![
        n(0.004, -0.02, Condyle::Medial),   // pin on flat
        n(-0.002, 0.021, Condyle::Lateral), // circular
        n(0.0, -0.0204, Condyle::Medial),   // never in contact
    ]
}

/// Pin on flat: 3 MPa, 0.5 m along X, friction 1 N, 0.6 s in contact.
/// Circle: 5 MPa, 0.2 m at constant speed round a circle (Σ w·cos 2φ = Σ w·sin 2φ = 0),
/// friction 2 N, 0.5 s in contact. `scale` multiplies the sliding (a second cycle).
fn accumulators(scale: f64) -> Vec<NodeAccumulator> {
    let pin = NodeAccumulator {
        sliding: 0.5 * scale,
        pressure_sliding: 3e6 * 0.5 * scale,
        work: 0.5 * scale,
        work_cos2: 0.5 * scale, // φ = 0: cos 2φ = 1
        work_sin2: 0.0,
        contact_time: 0.6,
        pressure_time: 3e6 * 0.6,
    };
    let circle = NodeAccumulator {
        sliding: 0.2 * scale,
        pressure_sliding: 5e6 * 0.2 * scale,
        work: 0.4 * scale,
        work_cos2: 0.0,
        work_sin2: 0.0,
        contact_time: 0.5,
        pressure_time: 5e6 * 0.5,
    };
    vec![pin, circle, NodeAccumulator::default()]
}

fn write_run_as(path: &Path, cycles: &[f64], encoding: WearEncoding) {
    let rec = Recorder::create(path, RecordOptions::default()).unwrap();
    let mut wear = WearWriter::new(encoding);
    for (k, &scale) in cycles.iter().enumerate() {
        let t0 = 1.1 * k as f64;
        wear.record(&rec, k, t0, t0 + 1.1, &nodes(), &accumulators(scale))
            .unwrap();
    }
    rec.close().unwrap();
}

fn write_run(path: &Path, cycles: &[f64]) {
    write_run_as(path, cycles, WearEncoding::Exact);
}

thread_local! {
    /// Relative tolerance of [`close`]: 1e-9 for exact attachments; for quantized ones
    /// each accumulator is within 2⁻²¹ of its column's largest value (here at most
    /// 0.5/0.2 × 2⁻²¹ ≈ 1.2e-6 of itself), and the wear outputs are products and
    /// quotients of a few of them.
    static TOL: std::cell::Cell<f64> = const { std::cell::Cell::new(1e-9) };
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= TOL.get() * b.abs().max(1e-300),
        "{what}: {a} vs {b}"
    );
}

/// The paper's formulas, by hand. Returns per method [medial, lateral] wear per cycle
/// [m] of the two contact nodes (pin medial, circle lateral).
fn by_hand(scale: f64) -> [[f64; 2]; 3] {
    let (ps_pin, ps_circ) = (1.5e6 * scale, 1e6 * scale);
    // i: Archard k·σ·s, k = 2.2e-16 m³/(N·m)
    let i = [2.2e-16 * ps_pin, 2.2e-16 * ps_circ];
    // ii: Kang, k in mm³/(N·m) → ×1e-9 m³/(N·m); CS = 0 floored at 1e-3
    let kang = |cs: f64, sigma_mpa: f64| (-13.1 + 0.19 * cs.ln() - 0.29 * sigma_mpa).exp() * 1e-9;
    let ii = [kang(1e-3, 3.0) * ps_pin, kang(0.5, 5.0) * ps_circ];
    // iii: Abdelgaied, depth = S·(a + b·CS)^(−1/c), c = −6.7454
    let c = |cs: f64| (8.5173e-65 + 9.3652e-60 * cs).powf(1.0 / 6.7454);
    let iii = [0.5 * scale * c(1e-3), 0.2 * scale * c(0.5)];
    [i, ii, iii]
}

/// Lee–Pienkowski creep [m] by hand: time in minutes, pressure in MPa, log10.
fn creep(contact_s: f64, mean_mpa: f64, n: f64) -> f64 {
    let minutes = n * contact_s / 60.0;
    (3.491e-3 + 7.996e-4 * (minutes.log10() - 4.0)) * mean_mpa * THICK
}

#[test]
fn wear_json_csv_and_maps_match_hand_calculations() {
    hand_check(WearEncoding::Exact, 1e-9);
}

#[test]
fn quantized_attachments_give_the_hand_values_within_their_bound() {
    hand_check(WearEncoding::Quantized, 1e-5);
}

fn hand_check(encoding: WearEncoding, tol: f64) {
    TOL.set(tol);
    let dir = scratch("wear_cli", &format!("hand_{encoding:?}"));
    let run = dir.join("run.mcap");
    // cycle 0 at half the sliding, cycle 1 the steady one
    write_run_as(&run, &[0.5, 1.0], encoding);
    let out = dir.join("out");
    let o = knee_sim(&[
        "wear",
        run.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json(&out.join("wear.json"));
    assert_eq!(j["cycle"], 1, "the last cycle by default");
    assert_eq!(j["cycles_recorded"], 2);
    assert_eq!(j["nodes"], 3);
    assert_eq!(j["nodes_in_contact"], 2);
    close(j["t_start_s"].as_f64().unwrap(), 1.1, "t_start");
    let n = 5e6;
    let h = by_hand(1.0);
    let creep_m = creep(0.6, 3.0, n);
    let creep_l = creep(0.5, 5.0, n);
    close(
        j["creep"]["medial_max_mm"].as_f64().unwrap(),
        creep_m * 1e3,
        "creep medial",
    );
    close(
        j["creep"]["lateral_max_mm"].as_f64().unwrap(),
        creep_l * 1e3,
        "creep lateral",
    );
    // the hand numbers of method i: 3.3e-10 m and 2.2e-10 m per cycle = 0.33 / 0.22 mm/Mc
    close(h[0][0] * 1e9, 0.33, "pin-on-flat k·σ·s");
    for (k, name) in ["i", "ii", "iii"].iter().enumerate() {
        let m = &j["wear"][name];
        close(
            m["medial_linear_mm_per_mc"].as_f64().unwrap(),
            h[k][0] * 1e9,
            name,
        );
        close(
            m["lateral_linear_mm_per_mc"].as_f64().unwrap(),
            h[k][1] * 1e9,
            name,
        );
        close(
            m["volumetric_mm3_per_mc"].as_f64().unwrap(),
            (h[k][0] + h[k][1]) * AREA * 1e9 * 1e6,
            name,
        );
        close(
            m["medial_damage_mm"].as_f64().unwrap(),
            (h[k][0] * n + creep_m) * 1e3,
            name,
        );
        close(
            m["lateral_damage_mm"].as_f64().unwrap(),
            (h[k][1] * n + creep_l) * 1e3,
            name,
        );
        close(
            m["medial_max_creep_mm"].as_f64().unwrap(),
            creep_m * 1e3,
            name,
        );
    }
    let cs = j["max_cross_shear"].as_array().unwrap();
    assert!(cs[0].as_f64().unwrap().abs() < 1e-12, "pin on flat: CS = 0");
    close(cs[1].as_f64().unwrap(), 0.5, "circle: CS = 1/2");

    // node CSV: header, 3 rows, CS and wear columns
    let csv = std::fs::read_to_string(out.join("nodes.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4, "{csv}");
    let head: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name} in {head:?}"))
    };
    let cell = |row: usize, name: &str| -> f64 {
        lines[row]
            .split(',')
            .nth(col(name))
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!(lines[1].split(',').nth(col("compartment")), Some("medial"));
    assert_eq!(lines[2].split(',').nth(col("compartment")), Some("lateral"));
    assert!(cell(1, "cs").abs() < 1e-12);
    close(cell(2, "cs"), 0.5, "csv cs");
    close(cell(1, "pmo_rad") + 1.0, 1.0, "PMO of sliding along X is 0");
    close(cell(1, "wear_i_m_per_cycle"), h[0][0], "csv wear i");
    close(cell(2, "wear_iii_m_per_cycle"), h[2][1], "csv wear iii");
    close(cell(1, "creep_m"), creep_m, "csv creep");
    close(
        cell(2, "damage_ii_m"),
        h[1][1] * n + creep_l,
        "csv damage ii",
    );
    close(cell(1, "x_m"), 0.004, "x");
    close(cell(2, "z_m"), 0.021, "z");
    assert_eq!(cell(3, "wear_i_m_per_cycle"), 0.0);
    close(cell(1, "mean_pressure_pa"), 3e6, "mean pressure");
    for png in ["wear_map.png", "damage_map.png"] {
        let b = std::fs::read(out.join(png)).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{png}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cycle_method_and_service_cycles_options() {
    let dir = scratch("wear_cli", "opts");
    let run = dir.join("run.mcap");
    write_run(&run, &[0.5, 1.0]);
    let out = dir.join("o");
    let o = knee_sim(&[
        "wear",
        run.to_str().unwrap(),
        "--cycle",
        "0",
        "--method",
        "iii",
        "--cycles",
        "1e6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json(&out.join("wear.json"));
    assert_eq!(j["cycle"], 0);
    assert_eq!(j["service_cycles"].as_f64(), Some(1e6));
    assert!(j["wear"].get("i").is_none() && j["wear"].get("ii").is_none());
    let h = by_hand(0.5);
    let m = &j["wear"]["iii"];
    close(
        m["medial_linear_mm_per_mc"].as_f64().unwrap(),
        h[2][0] * 1e9,
        "iii medial",
    );
    close(
        m["medial_damage_mm"].as_f64().unwrap(),
        (h[2][0] * 1e6 + creep(0.6, 3.0, 1e6)) * 1e3,
        "damage after 1e6 cycles",
    );
    let csv = std::fs::read_to_string(out.join("nodes.csv")).unwrap();
    assert!(
        !csv.lines().next().unwrap().contains("wear_i_"),
        "only method iii columns"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn truncated_recording_keeps_its_complete_cycles() {
    let dir = scratch("wear_cli", "trunc");
    let run = dir.join("run.mcap");
    write_run(&run, &[1.0, 1.0, 1.0]);
    let bytes = std::fs::read(&run).unwrap();
    // cut the summary and footer off (a killed run): the attachments stay
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() - 40]).unwrap();
    let rec = read_wear_cycles(&cut).unwrap();
    assert_eq!(rec.cycles.len(), 3);
    assert!(rec.warning.is_some());
    assert_eq!(
        rec.cycles[2].accumulators,
        accumulators(1.0),
        "exact round trip"
    );
    assert_eq!(*rec.cycles[1].nodes, nodes());
    let o = knee_sim(&[
        "wear",
        cut.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning"));
    std::fs::remove_dir_all(&dir).ok();
}

fn assert_usage_error(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{needle:?} in {err}");
}

#[test]
fn bad_inputs_exit_2_with_one_line() {
    let dir = scratch("wear_cli", "bad");
    let text = dir.join("notes.mcap");
    std::fs::write(&text, "these are not MCAP bytes\n").unwrap();
    assert_usage_error(
        &knee_sim(&["wear", text.to_str().unwrap()]),
        "not an MCAP file",
    );
    let missing = dir.join("missing.mcap");
    assert_usage_error(
        &knee_sim(&["wear", missing.to_str().unwrap()]),
        "no such file",
    );
    // an MCAP without wear cycles
    let empty = dir.join("empty.mcap");
    Recorder::create(&empty, RecordOptions::default())
        .unwrap()
        .close()
        .unwrap();
    assert_usage_error(
        &knee_sim(&["wear", empty.to_str().unwrap()]),
        "no wear cycles",
    );
    // a cycle that is not there
    let run = dir.join("run.mcap");
    write_run(&run, &[1.0]);
    assert_usage_error(
        &knee_sim(&[
            "wear",
            run.to_str().unwrap(),
            "--cycle",
            "7",
            "--out",
            dir.join("o").to_str().unwrap(),
        ]),
        "recorded cycles: 0",
    );
    // out-of-range service cycles name the parameter
    assert_usage_error(
        &knee_sim(&[
            "wear",
            run.to_str().unwrap(),
            "--cycles",
            "0",
            "--out",
            dir.join("o").to_str().unwrap(),
        ]),
        "wear.cycles",
    );
    // a damaged wear attachment: the JSON body is cut
    let bad = dir.join("bad.mcap");
    let rec = Recorder::create(&bad, RecordOptions::default()).unwrap();
    rec.attach(
        0,
        "knee_sim/wear/cycle_000000.json",
        "application/json",
        b"{\"format\":".to_vec(),
    )
    .unwrap();
    rec.close().unwrap();
    assert_usage_error(
        &knee_sim(&["wear", bad.to_str().unwrap()]),
        "not a wear cycle",
    );
    // a wrong method is clap's usage error (exit 2)
    let o = knee_sim(&["wear", run.to_str().unwrap(), "--method", "iv"]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}
