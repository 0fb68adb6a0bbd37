//! Mutation fuzzing of every parser that reads user input: params YAML, gait CSV,
//! OpenSim .sto, STL (binary and ASCII), CDR payloads of every message type the node
//! and the readers decode, MCAP files through `info`, the reader and recovery, and the
//! wear attachments' grid and cycle bodies (compressed and decompressed).
//!
//! Each target starts from a valid input and applies random mutations (bit flips, byte
//! overwrites with boundary values, insertions, deletions, duplicated ranges,
//! truncation, numeric tokens such as `NaN` and `1e400`). The property: the parser
//! returns — never panics, never hangs — and a failure is a user-input error (exit
//! status 2 class), not a failure of the run.
//!
//! Bounded here (a few thousand cases per target, well under the CI budget). A longer
//! run, with another seed:
//!
//! ```text
//! KNEE_SIM_FUZZ_ITERS=200000 KNEE_SIM_FUZZ_SEED=7 cargo test --release --test fuzz_parsers
//! ```
//!
//! A failing case prints its seed and iteration; every crash found gets a regression
//! test of its own next to the parser.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use knee_core::gait::opensim::{self, StoMapping};
use knee_core::gait::{Extension, Gait, GaitOptions};
use knee_io::msgs::geometry_msgs::WrenchStamped;
use knee_io::msgs::knee_sim_msgs::{ContactState, WearState};
use knee_io::msgs::sensor_msgs::PointCloud2;
use knee_io::msgs::std_msgs::Float64;
use knee_io::params::ros::{self, NODE_NAME};
use knee_io::qos::Qos;
use knee_io::record::{self, RecordOptions, Recorder};

/// xorshift64* (Vigna): small, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn iters(default: usize) -> usize {
    std::env::var("KNEE_SIM_FUZZ_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn seed(target: &str) -> u64 {
    let base: u64 = std::env::var("KNEE_SIM_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed);
    // A different stream per target, same for every run with the same seed.
    target.bytes().fold(base ^ 0x9e37_79b9_7f4a_7c15, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    }) | 1
}

const TOKENS: [&[u8]; 14] = [
    b"NaN",
    b"inf",
    b"-0",
    b"1e400",
    b"-1e308",
    b"99999999999999999999",
    b"\n",
    b",",
    b":",
    b"  ",
    b"\"",
    b"#",
    b"\xff\xfe",
    b"\x00",
];

/// One to four random mutations of `input`.
fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let len = v.len();
        match rng.below(8) {
            0 if len > 0 => {
                let i = rng.below(len);
                v[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                v[i] = [0x00, 0xff, 0x7f, 0x80, b'9', b'-', b'.', b'e'][rng.below(8)];
            }
            2 => {
                let i = rng.below(len + 1);
                let t = TOKENS[rng.below(TOKENS.len())];
                v.splice(i..i, t.iter().copied());
            }
            3 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                v.drain(i..i + n);
            }
            4 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(256));
                let piece: Vec<u8> = v[i..i + n].to_vec();
                let at = rng.below(len + 1);
                v.splice(at..at, piece);
            }
            5 => v.truncate(rng.below(len + 1)),
            6 if len >= 8 => {
                // A little-endian length or count field set to a boundary value.
                let i = rng.below(len - 7);
                let val: u64 = [0, 1, u32::MAX as u64, u64::MAX, 1 << 40][rng.below(5)];
                v[i..i + 8].copy_from_slice(&val.to_le_bytes());
            }
            _ => {
                let i = rng.below(len + 1);
                let b = rng.next().to_le_bytes();
                v.splice(i..i, b[..1 + rng.below(8)].iter().copied());
            }
        }
    }
    v
}

/// Run `check` on `n` mutations of `seed_input`; a panic fails with the case to replay.
fn fuzz(target: &str, seed_input: &[u8], n: usize, check: impl Fn(&[u8]) -> Result<(), String>) {
    let mut rng = Rng(seed(target));
    // The unmutated input must pass, so the mutations start from something valid.
    check(seed_input).unwrap_or_else(|e| panic!("{target}: the seed input fails: {e}"));
    let mut refused = 0usize;
    for i in 0..n {
        let case = mutate(&mut rng, seed_input);
        match catch_unwind(AssertUnwindSafe(|| check(&case))) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                refused += 1;
                assert!(
                    !e.is_empty(),
                    "{target}: case {i} (seed {:#x}) gave an empty error",
                    seed(target)
                );
            }
            Err(_) => {
                let dump = scratch(target).join(format!("crash_{i}.bin"));
                std::fs::write(&dump, &case).ok();
                panic!(
                    "{target}: case {i} panicked (seed {:#x}); input saved to {}",
                    seed(target),
                    dump.display()
                );
            }
        }
    }
    println!("{target}: {n} cases, {refused} refused with an error, none panicked");
}

fn scratch(name: &str) -> PathBuf {
    let base = option_env!("CARGO_TARGET_TMPDIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    let d = base.join(format!("fuzz_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A user error or not: the class the binary maps to exit status 2.
fn user(e: knee_io::Error) -> Result<(), String> {
    if e.is_user_error() {
        Err(e.to_string())
    } else {
        Err(format!("NOT A USER ERROR: {e}"))
    }
}

fn core_user(e: knee_core::Error) -> Result<(), String> {
    user(e.into())
}

/// Errors must be of the user class; an error that is not fails the fuzz run.
fn strict(r: Result<(), String>) -> Result<(), String> {
    match r {
        Err(e) if e.starts_with("NOT A USER ERROR") => panic!("{e}"),
        other => other,
    }
}

#[test]
fn params_yaml() {
    let seed_input = std::fs::read(repo("params/default.yaml")).unwrap();
    let origin = Path::new("fuzz.yaml");
    fuzz("params_yaml", &seed_input, iters(1500), |b| {
        let text = String::from_utf8_lossy(b);
        strict(
            ros::entries_from_yaml(&text, origin, NODE_NAME)
                .and_then(|e| ros::apply(&knee_io::Params::default(), e))
                .map(|_| ())
                .or_else(user),
        )
    });
}

#[test]
fn gait_csv_and_sto() {
    let csv = std::fs::read(repo("params/gait/level_walking.csv")).unwrap();
    // Smoothed, as `gait.smoothing_cutoff` does for files by default.
    let opts = GaitOptions {
        smoothing_cutoff: Some(12.0),
        ..GaitOptions::exact(Extension::Cyclic)
    };
    fuzz("gait_csv", &csv, iters(1500), |b| {
        let text = String::from_utf8_lossy(b);
        strict(
            Gait::parse_csv(&text, "fuzz.csv", &opts)
                .map(|_| ())
                .or_else(core_user),
        )
    });
    let mut sto = String::from("walk\nversion=1\nnRows=40\nnColumns=3\ninDegrees=yes\nendheader\n");
    sto.push_str("time\tknee_angle_r\tfy\n");
    for i in 0..40 {
        let t = i as f64 * 0.025;
        let phi = 5.0 + 30.0 * (std::f64::consts::PI * t).sin().powi(2);
        sto.push_str(&format!("{t}\t{phi}\t{}\n", -700.0 - 300.0 * t));
    }
    let mut m = StoMapping::default();
    m.load[1] = Some("fy".into());
    let hold = GaitOptions::exact(Extension::Hold);
    fuzz("gait_sto", sto.as_bytes(), iters(1500), |b| {
        let text = String::from_utf8_lossy(b);
        strict(
            opensim::parse(&text, "fuzz.sto", &m, &hold)
                .map(|_| ())
                .or_else(core_user),
        )
    });
}

#[test]
fn stl_binary_and_ascii() {
    // A small closed mesh (tetrahedron), binary and ASCII.
    let v = [
        [0.0f32, 0.0, 0.0],
        [0.01, 0.0, 0.0],
        [0.0, 0.01, 0.0],
        [0.0, 0.0, 0.01],
    ];
    let faces = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
    let mut bin = vec![0u8; 80];
    bin.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    let mut ascii = String::from("solid t\n");
    for f in faces {
        bin.extend_from_slice(&[0u8; 12]);
        ascii.push_str(" facet normal 0 0 0\n  outer loop\n");
        for k in f {
            for c in v[k] {
                bin.extend_from_slice(&c.to_le_bytes());
            }
            ascii.push_str(&format!("   vertex {} {} {}\n", v[k][0], v[k][1], v[k][2]));
        }
        bin.extend_from_slice(&[0u8; 2]);
        ascii.push_str("  endloop\n endfacet\n");
    }
    ascii.push_str("endsolid t\n");
    for (name, input) in [("stl_binary", bin), ("stl_ascii", ascii.into_bytes())] {
        fuzz(name, &input, iters(1500), |b| {
            strict(
                knee_core::geometry::stl::parse(b, "fuzz.stl")
                    .map(|_| ())
                    .or_else(core_user),
            )
        });
    }
}

#[test]
fn cdr_payloads() {
    use knee_io::msgs::{from_cdr, to_cdr};
    let load = to_cdr(&WrenchStamped::default()).unwrap();
    let flex = to_cdr(&Float64 { data: 0.3 }).unwrap();
    let contact = to_cdr(&ContactState::default()).unwrap();
    let wear = to_cdr(&WearState::default()).unwrap();
    let cloud = to_cdr(&PointCloud2::default()).unwrap();
    for (name, input) in [
        ("cdr_wrench", load),
        ("cdr_float64", flex),
        ("cdr_contact", contact),
        ("cdr_wear", wear),
        ("cdr_cloud", cloud),
    ] {
        fuzz(name, &input, iters(2000), |b| {
            // Decoded as every type (a payload of one type read as another is a case too);
            // the result that counts is the one of its own type.
            let r = [
                from_cdr::<WrenchStamped>(b).map(|_| ()),
                from_cdr::<Float64>(b).map(|_| ()),
                from_cdr::<ContactState>(b).map(|_| ()),
                from_cdr::<WearState>(b).map(|_| ()),
                from_cdr::<PointCloud2>(b).map(|_| ()),
            ];
            let own = [
                "cdr_wrench",
                "cdr_float64",
                "cdr_contact",
                "cdr_wear",
                "cdr_cloud",
            ]
            .iter()
            .position(|n| *n == name)
            .unwrap();
            r[own].as_ref().map(|_| ()).map_err(|e| e.to_string())
        });
    }
}

#[test]
fn wear_attachments() {
    use knee_core::anatomy::Condyle;
    use knee_core::wear::{NodeAccumulator, WearNode};
    use knee_io::record::{decode_wear_cycle, decode_wear_grid, encode_wear_cycle};
    use knee_io::record::{encode_wear_grid, WearEncoding};
    // a small lattice with contact on part of it
    let mut nodes = Vec::new();
    let mut acc = Vec::new();
    for i in 0..12 {
        for j in 0..15 {
            let (x, z) = (i as f64 * 4e-4, j as f64 * 4e-4 - 0.02);
            nodes.push(WearNode {
                position: nalgebra::Vector3::new(x, 0.01, z),
                area: 1.6e-7,
                thickness: 0.008,
                condyle: if j < 7 {
                    Condyle::Medial
                } else {
                    Condyle::Lateral
                },
            });
            let on = (i + j) % 3 != 0;
            acc.push(if on {
                NodeAccumulator {
                    sliding: 0.01 * i as f64,
                    pressure_sliding: 1e5 * (i * j) as f64,
                    work: 0.1,
                    work_cos2: -0.05 * j as f64,
                    work_sin2: 0.0,
                    contact_time: 0.3,
                    pressure_time: 2e6 + j as f64,
                }
            } else {
                NodeAccumulator::default()
            });
        }
    }
    let (grid_body, grid) = encode_wear_grid(&nodes).unwrap();
    let n = iters(1500);
    fuzz("wear_grid", &grid_body, n, |b| {
        decode_wear_grid(b, "grid").map(|_| ())
    });
    let grid_raw = zstd::decode_all(&grid_body[..]).unwrap();
    fuzz("wear_grid_raw", &grid_raw, n, |b| {
        let body = zstd::encode_all(b, 1).unwrap();
        decode_wear_grid(&body, "grid").map(|_| ())
    });
    for enc in [WearEncoding::Quantized, WearEncoding::Exact] {
        let body = encode_wear_cycle(3, 3.3, 4.4, &grid, &acc, enc).unwrap();
        let raw = zstd::decode_all(&body[..]).unwrap();
        fuzz(&format!("wear_cycle_{enc:?}"), &raw, n, |b| {
            let body = zstd::encode_all(b, 1).unwrap();
            decode_wear_cycle(&body, &grid, "cycle").map(|_| ())
        });
    }
}

#[test]
fn mcap_info_reader_and_recovery() {
    let dir = scratch("mcap");
    let good = dir.join("good.mcap");
    let rec = Recorder::create(&good, RecordOptions::default()).unwrap();
    let ch = rec
        .channel::<Float64>("/knee/flexion_angle", Qos::ros_default())
        .unwrap();
    for i in 0..300u64 {
        rec.write(&ch, i * 10_000_000, &Float64 { data: i as f64 })
            .unwrap();
        if i == 150 {
            rec.attach(
                i * 10_000_000,
                "a.bin",
                "application/octet-stream",
                vec![7; 300],
            )
            .unwrap();
        }
    }
    rec.close().unwrap();
    let input = std::fs::read(&good).unwrap();
    let case = dir.join("case.mcap");
    let out = dir.join("case.out.mcap");
    // Fewer cases: each writes files and recovery rewrites them.
    fuzz("mcap", &input, iters(400), |b| {
        std::fs::write(&case, b).unwrap();
        let info = record::info(&case).map(|_| ()).or_else(user);
        let read: Result<(), String> = match record::Reader::open(&case) {
            Ok(r) => r
                .map(|m| m.map(|_| ()))
                .find_map(|m| m.err())
                .map_or(Ok(()), user),
            Err(e) => user(e),
        };
        // Recovery must succeed on anything that starts with the magic.
        if b.starts_with(&record::MAGIC) {
            let rep = record::recover(&case, &out).map_err(|e| e.to_string());
            let rep = rep.unwrap_or_else(|e| panic!("recovery failed: {e}"));
            // What it wrote is a valid recording.
            let again = record::info(&out).unwrap_or_else(|e| panic!("recovered file: {e}"));
            assert_eq!(again.message_count, rep.messages_kept);
        }
        strict(info)?;
        strict(read)
    });
}
