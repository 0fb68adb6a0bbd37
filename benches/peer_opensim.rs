//! knee_sim against a peer simulator, OpenSim 4.6 (Simbody's elastic foundation), on the
//! same contact cases, in one invocation (a bench binary that prints figures; not a timed
//! test):
//!
//!     launch_scripts/setup_opensim_venv.sh       # once: .venv-opensim with the opensim wheel
//!     cargo bench --bench peer_opensim            # sphere at 0.25 and 0.2 mm, GC6 at 0.4 and 0.2 mm
//!     cargo bench --bench peer_opensim -- --reps 5 --cells 0.0004,0.00025,0.0002 --gc6-cells 0.0004,0.0002
//!     cargo bench --bench peer_opensim -- --no-gc6     # the sphere only (OpenSim's GC6 run takes ~1 min)
//!
//! **Sphere on a slab** (benches/opensim_peer.py has it in OpenSim's terms): a rigid
//! sphere, R = 30 mm, carrying the paper's femur mass and inertia, starts at rest just
//! touching a flat elastic foundation (±6 mm square, 8 mm thick: K = Λ/Ξ ≈ 2.7e11 Pa/m)
//! under a constant 600 N without gravity or friction, and settles for 0.3 s. knee_sim runs
//! it twice: with the analytic sphere's exact distance on a flat node grid at spacing h =
//! the cell size, and with the sphere as a user would bring it, an STL with 1° facets on a
//! slab STL, read through `geometry.femur_stl`/`insert_stl` (import, Phong refinement,
//! height maps with their crease checks, exact-distance fallbacks; `common/faceted.rs`).
//! OpenSim's foundation is a closed slab mesh whose top face has square cells of that size
//! (two triangles each, springs at their centroids) under an analytic sphere, with
//! Simbody's dissipation set to agree with knee_sim's Kelvin–Voigt τ = 1e-4 s at the
//! static depth, and Runge–Kutta–Merson at accuracy 1e-6. All integrate the same 0.3 s
//! from the same start. Printed per cell size: wall s per simulated s of each (the median
//! of `--reps` repetitions, with the range), the ratios (OpenSim / knee_sim: above 1,
//! knee_sim is ahead), and the settled depths against the closed form √(F/(π·K·R)), so
//! that the sides are seen to compute the same thing.
//!
//! **GC6 under a constant load**: the 6th Grand Challenge "DM" femoral component on its
//! insert, 2,000 N downward through the femur origin, flexion held at 0, the other five
//! coordinates free, no friction, ligaments or gravity, 0.1 s from rest at the seat.
//! **GC6 under the walking load**: the same, but the built-in gait's flexion (prescribed)
//! and its loads (fx, fy, mx, my about the femur origin) from t = 0.12 s, so that the
//! first load peak (0.165 s) falls in the 0.1 s run; the femur starts at the seat at the
//! height where knee_sim's contact carries that instant's load, and OpenSim starts there
//! too. knee_sim uses its bundled `gc6_dm` implant (the open articular surfaces,
//! Phong-refined) at cell size h (`--gc6-cells`, default 0.4 and 0.2 mm); OpenSim the
//! closed "decimated" parts (`benches/data/gc6_dm`, Simbody takes closed meshes only),
//! springs at the insert's faces only, RK-Merson at 1e-5, run once per case (one to
//! three minutes). Simbody's foundation has one stiffness per mesh, so OpenSim's Ξ is
//! knee_sim's insert thickness under the contact, weighted by each node's force (about
//! 6 mm; knee_sim's K = Λ/Ξ varies node by node). Printed for each side: wall s per
//! simulated s, the ratio, and at the end the contact force, peak pressure, contact area,
//! nodes (knee_sim) or faces (OpenSim) in contact, the flexion, IE rotation and
//! abduction, the femur origin and Ξ. Without friction the femur does not settle within
//! 0.1 s (it rocks slowly in internal–external rotation), so the figures are a snapshot
//! of the two trajectories at the same time.
//!
//! The machine is shared: quote the ratio of medians from one run. The interpreter is
//! `$KNEE_SIM_OPENSIM_PYTHON`, default `.venv-opensim/bin/python`.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use knee_core::friction::ModelName;
use knee_core::gait::Gait;
use knee_core::geometry::ImplantKind;
use knee_core::sim::{Input, Simulation};
use knee_core::SimParams as Params;
use nalgebra::Vector3;

#[path = "common/faceted.rs"]
mod faceted;

use faceted::{Constant, HALF, LOAD as F, R, T_END};

/// The GC6 case's compressive load [N] and simulated time [s].
const GC6_LOAD: f64 = 2000.0;
const GC6_T: f64 = 0.1;

/// Run `opensim_peer.py` with `args` and parse the JSON line it prints.
fn opensim_json(
    python: &PathBuf,
    script: &PathBuf,
    args: &[&str],
) -> Result<serde_json::Value, String> {
    let out = Command::new(python)
        .arg(script)
        .args(args)
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    if !out.status.success() {
        return Err(format!(
            "opensim_peer.py {} failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let line = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(line.trim())
        .map_err(|e| format!("opensim_peer.py printed no JSON ({e}): {line}"))
}

/// A number at `path` (keys separated by '/') of the peer's JSON.
fn num(v: &serde_json::Value, path: &str) -> Result<f64, String> {
    path.split('/')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .ok_or(format!("no {path} in the peer's output: {v}"))
}

/// OpenSim on the sphere case: (wall s per simulated s, settled depth [m]).
fn opensim(python: &PathBuf, script: &PathBuf, h: f64) -> Result<(f64, f64), String> {
    let v = opensim_json(
        python,
        script,
        &["sphere", &h.to_string(), "--time", &T_END.to_string()],
    )?;
    Ok((num(&v, "wall_per_sim")?, num(&v, "depth_m")?))
}

/// What the GC6 cases report on each side at their end.
struct Gc6 {
    wall_per_sim: f64,
    force_y: f64,
    peak_pressure: f64,
    area: f64,
    in_contact: f64,
    flexion_deg: f64,
    rotation_deg: f64,
    abduction_deg: f64,
    position: Vector3<f64>,
    /// Where the femur origin started [m].
    start: Vector3<f64>,
    /// knee_sim: the insert's thickness Ξ under the contact at the start, weighted by
    /// each node's force [m] (OpenSim's foundation is given this one Ξ).
    thickness: f64,
}

/// The built-in gait's window of the gait case: its start [s] (the first load peak, at
/// 0.165 s, lies inside the `GC6_T` that follows).
const GAIT_T0: f64 = 0.12;

/// knee_sim on a GC6 case: the bundled `gc6_dm` implant at cell size `h` (its open
/// articular surfaces, Phong-refined), no ligaments, gravity or friction, for `GC6_T` s.
/// Without `gait`: flexion held at 0, a constant `GC6_LOAD` downward through the femur
/// origin, from the implant's rest pose (the seat: where the lowered femur first touches)
/// at rest. With `gait`: the built-in gait's flexion and loads from `GAIT_T0`, the femur
/// placed at the seat at the height where the contact carries that instant's load.
fn knee_sim_gc6(h: f64, gait: bool) -> Gc6 {
    let mut p = Params::default();
    p.ligaments.enabled = false;
    p.friction.model = ModelName::None;
    p.geometry.implant = ImplantKind::Gc6Dm;
    p.contact.mesh_size = h;
    let mut sim = Simulation::from_params(&p).expect("GC6 model");
    let input: Box<dyn Input> = if gait {
        Box::new(Gait::builtin(&p.gait).expect("built-in gait"))
    } else {
        Box::new(Constant(GC6_LOAD))
    };
    let (t_start, t_end) = if gait {
        (GAIT_T0, GAIT_T0 + GC6_T)
    } else {
        (0.0, GC6_T)
    };
    if gait {
        sim.state.t = t_start;
        sim.rest_on_insert(input.as_ref())
            .expect("rest on the insert");
    }
    let start = sim.state.x();
    sim.evaluate(input.as_ref()).expect("evaluates");
    let contacts = sim.contact.as_ref().expect("contact").contacts();
    let (mut fw, mut w) = (0.0, 0.0);
    for c in contacts {
        let f = c.pressure * c.area;
        fw += f * sim.wear_nodes[c.index as usize].thickness;
        w += f;
    }
    // the seat carries no load before the run: use the pressed contact's nodes then
    let thickness = if w > 0.0 { fw / w } else { f64::NAN };
    let t0 = Instant::now();
    sim.advance_to(input.as_ref(), t_end).expect("integrates");
    let wall = t0.elapsed().as_secs_f64();
    sim.evaluate(input.as_ref()).expect("evaluates");
    let c = &sim.data.condyles;
    let q = sim.state.q();
    let thickness = if thickness.is_nan() {
        let contacts = sim.contact.as_ref().expect("contact").contacts();
        let f: f64 = contacts.iter().map(|c| c.pressure * c.area).sum();
        contacts
            .iter()
            .map(|c| c.pressure * c.area * sim.wear_nodes[c.index as usize].thickness)
            .sum::<f64>()
            / f
    } else {
        thickness
    };
    Gc6 {
        wall_per_sim: wall / (t_end - t_start),
        force_y: c[0].force.y + c[1].force.y,
        peak_pressure: c[0].max_pressure.max(c[1].max_pressure),
        area: c[0].area + c[1].area,
        in_contact: (c[0].node_count + c[1].node_count) as f64,
        flexion_deg: q[0].to_degrees(),
        rotation_deg: q[2].to_degrees(),
        abduction_deg: q[1].to_degrees(),
        position: sim.state.x(),
        start,
        thickness,
    }
}

/// OpenSim on a GC6 case (its closed "decimated" parts, springs at the insert's faces,
/// the foundation `thickness` [m]); with `gait` the gait case from knee_sim's `start`.
fn opensim_gc6(
    python: &PathBuf,
    script: &PathBuf,
    thickness: f64,
    gait: Option<(&std::path::Path, Vector3<f64>)>,
) -> Result<Gc6, String> {
    let t = GC6_T.to_string();
    let xi = thickness.to_string();
    let v = match gait {
        None => opensim_json(
            python,
            script,
            &["gc6", "decimated", "--time", &t, "--thickness", &xi],
        )?,
        Some((csv, s)) => opensim_json(
            python,
            script,
            &[
                "gc6-gait",
                &csv.display().to_string(),
                "--t-start",
                &GAIT_T0.to_string(),
                "--time",
                &t,
                "--start",
                &format!("{},{},{}", s.x, s.y, s.z),
                "--thickness",
                &xi,
            ],
        )?,
    };
    Ok(Gc6 {
        wall_per_sim: num(&v, "wall_per_sim")?,
        force_y: num(&v, "contact_force_n/Y")?,
        peak_pressure: num(&v, "peak_pressure_pa")?,
        area: num(&v, "contact_area_m2")?,
        in_contact: num(&v, "faces_in_contact")?,
        flexion_deg: num(&v, "rotation_deg/flexion")?,
        rotation_deg: num(&v, "rotation_deg/rotation")?,
        abduction_deg: num(&v, "rotation_deg/abduction")?,
        position: Vector3::new(
            num(&v, "translation_m/X")?,
            num(&v, "translation_m/Y")?,
            num(&v, "translation_m/Z")?,
        ),
        start: Vector3::new(
            num(&v, "start_m/X")?,
            num(&v, "start_m/Y")?,
            num(&v, "start_m/Z")?,
        ),
        thickness,
    })
}

/// Median, smallest and largest of `v`.
fn spread(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn main() {
    let mut reps = 3usize;
    let mut cells = vec![0.00025, 0.0002];
    let mut gc6_cells = vec![0.0004, 0.0002];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--reps" => reps = args.next().and_then(|v| v.parse().ok()).unwrap_or(reps),
            "--cells" => {
                cells = args
                    .next()
                    .map(|v| v.split(',').filter_map(|s| s.parse().ok()).collect())
                    .unwrap_or(cells)
            }
            "--gc6-cells" => {
                gc6_cells = args
                    .next()
                    .map(|v| v.split(',').filter_map(|s| s.parse().ok()).collect())
                    .unwrap_or(gc6_cells)
            }
            "--no-gc6" => gc6_cells.clear(),
            _ => {} // cargo bench passes --bench
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let python = std::env::var_os("KNEE_SIM_OPENSIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join(".venv-opensim/bin/python"));
    let script = root.join("benches/opensim_peer.py");
    if !python.exists() {
        eprintln!(
            "peer_opensim: no OpenSim interpreter at {} — run launch_scripts/setup_opensim_venv.sh (or set KNEE_SIM_OPENSIM_PYTHON)",
            python.display()
        );
        std::process::exit(1);
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "sphere R = 30 mm on a ±6 mm elastic slab, 600 N, {T_END} s from first touch; {reps} repetitions each (load average {})",
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    let dir = faceted::temp_dir("peer");
    if cells.is_empty() {
        println!("(no sphere cells)");
    }
    let stl_case = faceted::write_case(&dir, HALF);
    println!(
        "| cell h | knee_sim wall/sim s: analytic sphere | knee_sim: 1°-faceted sphere STL | OpenSim 4.6 wall/sim s (analytic sphere) | OpenSim / knee_sim: analytic, faceted | depth knee_sim analytic / faceted / OpenSim / closed form [µm] |"
    );
    println!("|---|---|---|---|---|---|");
    for &h in &cells {
        let (mut ks, mut kf, mut os) = (Vec::new(), Vec::new(), Vec::new());
        let (mut dk, mut df, mut dop, mut k) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..reps {
            let a = faceted::settle(h, None);
            ks.push(a.wall_per_sim);
            (dk, k) = (a.depth, a.stiffness);
            let f = faceted::settle(h, Some(&stl_case));
            kf.push(f.wall_per_sim);
            df = f.depth;
            match opensim(&python, &script, h) {
                Ok((w, d)) => {
                    os.push(w);
                    dop = d;
                }
                Err(e) => {
                    eprintln!("peer_opensim: {e}");
                    std::process::exit(1);
                }
            }
        }
        let closed = (F / (std::f64::consts::PI * k * R)).sqrt();
        let (mk, lo_k, hi_k) = spread(&mut ks);
        let (mf, lo_f, hi_f) = spread(&mut kf);
        let (mo, lo_o, hi_o) = spread(&mut os);
        println!(
            "| {:.2} mm | {mk:.3} ({lo_k:.3}–{hi_k:.3}) | {mf:.3} ({lo_f:.3}–{hi_f:.3}) | {mo:.2} ({lo_o:.2}–{hi_o:.2}) | {:.1}×, {:.1}× | {:.2} / {:.2} / {:.2} / {:.2} |",
            h * 1e3,
            mo / mk,
            mo / mf,
            dk * 1e6,
            df * 1e6,
            dop * 1e6,
            closed * 1e6
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    if gc6_cells.is_empty() {
        return;
    }
    // the built-in gait's samples, for OpenSim's prescribed flexion and loads
    let gait_csv = faceted::temp_dir("peer_gait").with_extension("csv");
    Gait::builtin(&Params::default().gait)
        .expect("built-in gait")
        .write_csv_file(&gait_csv)
        .expect("gait CSV");
    for gait in [false, true] {
        println!();
        if gait {
            println!(
                "GC6 \"DM\" under the built-in walking gait from {GAIT_T0} s (the first load peak at 0.165 s inside), flexion and loads prescribed, no friction or ligaments, {GC6_T} s from rest at the seat under that instant's load"
            );
        } else {
            println!(
                "GC6 \"DM\" femoral component on its insert, {GC6_LOAD} N, flexion held at 0, no friction or ligaments, {GC6_T} s from rest at the seat"
            );
        }
        println!(
            "(knee_sim {reps} repetitions; OpenSim one, its closed parts at accuracy 1e-5, its foundation Ξ = knee_sim's force-weighted Ξ under the contact)"
        );
        println!(
            "| side | wall s / sim s | OpenSim / knee_sim | contact force Y [N] | peak pressure [MPa] | area [mm²] | nodes or faces in contact | flexion / IE rotation / abduction at the end [°] | femur origin X, Y, Z [mm] | Ξ [mm] |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|");
        let runs: Vec<Vec<Gc6>> = gc6_cells
            .iter()
            .map(|&h| (0..reps).map(|_| knee_sim_gc6(h, gait)).collect())
            .collect();
        let first = &runs[0][0];
        let os = match opensim_gc6(
            &python,
            &script,
            first.thickness,
            gait.then_some((gait_csv.as_path(), first.start)),
        ) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("peer_opensim: {e}");
                std::process::exit(1);
            }
        };
        let row = |label: &str, g: &Gc6, wall: String, ratio: String| {
            println!(
                "| {label} | {wall} | {ratio} | {:.0} | {:.1} | {:.0} | {:.0} | {:.2} / {:.2} / {:.2} | {:.2}, {:.2}, {:.2} | {:.2} |",
                g.force_y,
                g.peak_pressure * 1e-6,
                g.area * 1e6,
                g.in_contact,
                g.flexion_deg,
                g.rotation_deg,
                g.abduction_deg,
                g.position.x * 1e3,
                g.position.y * 1e3,
                g.position.z * 1e3,
                g.thickness * 1e3
            );
        };
        for (h, runs) in gc6_cells.iter().zip(&runs) {
            let mut w: Vec<f64> = runs.iter().map(|g| g.wall_per_sim).collect();
            let (m, lo, hi) = spread(&mut w);
            row(
                &format!("knee_sim, h = {:.1} mm", h * 1e3),
                &runs[0],
                format!("{m:.3} ({lo:.3}–{hi:.3})"),
                format!("{:.0}×", os.wall_per_sim / m),
            );
        }
        row(
            "OpenSim 4.6",
            &os,
            format!("{:.0}", os.wall_per_sim),
            "–".into(),
        );
    }
    let _ = std::fs::remove_file(&gait_csv);
}
