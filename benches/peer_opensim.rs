//! knee_sim against a peer simulator, OpenSim 4.6 (Simbody's elastic foundation), on the
//! same contact cases, in one invocation (a bench binary that prints figures; not a timed
//! test):
//!
//!     launch_scripts/setup_opensim_venv.sh       # .venv-opensim with the opensim wheel (the bench runs it if missing)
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

use std::path::Path;

#[path = "common/faceted.rs"]
mod faceted;
#[path = "common/peer.rs"]
mod peer;

use faceted::{HALF, LOAD as F, R, T_END};
use peer::{num, opensim_json, Gc6, GAIT_T0, GC6_LOAD, GC6_T};

/// OpenSim on the sphere case: (wall s per simulated s, settled depth [m]).
fn opensim(python: &Path, script: &Path, h: f64) -> Result<(f64, f64), String> {
    let v = opensim_json(
        python,
        script,
        &["sphere", &h.to_string(), "--time", &T_END.to_string()],
    )?;
    Ok((num(&v, "wall_per_sim")?, num(&v, "depth_m")?))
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
    let python = peer::python();
    let script = peer::script();
    if !python.exists() && std::env::var_os("KNEE_SIM_OPENSIM_PYTHON").is_none() {
        // the bench's own set-up: the pinned OpenSim wheel into .venv-opensim
        eprintln!(
            "peer_opensim: no .venv-opensim yet; running launch_scripts/setup_opensim_venv.sh"
        );
        let setup = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("launch_scripts/setup_opensim_venv.sh");
        let ok = std::process::Command::new("bash")
            .arg(&setup)
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("peer_opensim: {} failed", setup.display());
            std::process::exit(1);
        }
    }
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
    peer::write_builtin_gait(&gait_csv);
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
            .map(|&h| {
                (0..reps)
                    .map(|_| peer::knee_sim_gc6(h, gait, GC6_T))
                    .collect()
            })
            .collect();
        let first = &runs[0][0];
        let os = match peer::opensim_gc6(
            &python,
            &script,
            GC6_T,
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
