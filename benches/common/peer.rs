//! knee_sim and OpenSim 4.6 on the GC6 cases, shared by `cargo bench --bench
//! peer_opensim` and `tests/peer_opensim.rs` (`#[path]`-included): knee_sim's side in
//! process, OpenSim's through `benches/opensim_peer.py` (its JSON line parsed here).
#![allow(dead_code)]

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use knee_core::friction::ModelName;
use knee_core::gait::Gait;
use knee_core::geometry::ImplantKind;
use knee_core::sim::{Input, Simulation};
use knee_core::SimParams as Params;
use nalgebra::Vector3;

use super::faceted::Constant;

/// The interpreter with OpenSim: `$KNEE_SIM_OPENSIM_PYTHON`, else the repository's
/// `.venv-opensim` (made by `launch_scripts/setup_opensim_venv.sh`).
pub fn python() -> std::path::PathBuf {
    std::env::var_os("KNEE_SIM_OPENSIM_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv-opensim/bin/python"))
}

/// The OpenSim side's script.
pub fn script() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/opensim_peer.py")
}

/// The built-in gait's samples as a knee_sim gait CSV at `path` (for OpenSim's
/// prescribed flexion and loads).
pub fn write_builtin_gait(path: &Path) {
    Gait::builtin(&Params::default().gait)
        .expect("built-in gait")
        .write_csv_file(path)
        .expect("gait CSV");
}

/// The GC6 static case's compressive load [N].
pub const GC6_LOAD: f64 = 2000.0;
/// The simulated time of the bench's GC6 cases [s].
pub const GC6_T: f64 = 0.1;

/// Run `opensim_peer.py` with `args` and parse the JSON line it prints.
pub fn opensim_json(
    python: &Path,
    script: &Path,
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
pub fn num(v: &serde_json::Value, path: &str) -> Result<f64, String> {
    path.split('/')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .ok_or(format!("no {path} in the peer's output: {v}"))
}

/// What the GC6 cases report on each side at their end.
pub struct Gc6 {
    pub wall_per_sim: f64,
    pub force_y: f64,
    pub peak_pressure: f64,
    pub area: f64,
    pub in_contact: f64,
    pub flexion_deg: f64,
    pub rotation_deg: f64,
    pub abduction_deg: f64,
    pub position: Vector3<f64>,
    /// Where the femur origin started [m].
    pub start: Vector3<f64>,
    /// knee_sim: the insert's thickness Ξ under the contact at the start, weighted by
    /// each node's force [m] (OpenSim's foundation is given this one Ξ).
    pub thickness: f64,
}

/// The built-in gait's window of the gait case: its start [s] (the first load peak, at
/// 0.165 s, lies inside the bench's `GC6_T` that follows).
pub const GAIT_T0: f64 = 0.12;

/// knee_sim on a GC6 case: the bundled `gc6_dm` implant at cell size `h` (its open
/// articular surfaces, Phong-refined), no ligaments, gravity or friction, for `duration`
/// [s].
/// Without `gait`: flexion held at 0, a constant `GC6_LOAD` downward through the femur
/// origin, from the implant's rest pose (the seat: where the lowered femur first touches)
/// at rest. With `gait`: the built-in gait's flexion and loads from `GAIT_T0`, the femur
/// placed at the seat at the height where the contact carries that instant's load.
pub fn knee_sim_gc6(h: f64, gait: bool, duration: f64) -> Gc6 {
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
        (GAIT_T0, GAIT_T0 + duration)
    } else {
        (0.0, duration)
    };
    if gait {
        sim.state.t = t_start;
        sim.rest_on_insert(input.as_ref())
            .expect("rest on the insert");
    }
    let start = sim.state.x();
    sim.evaluate(input.as_ref()).expect("evaluates");
    // the seat carries no load before the static run: its contact after the run then
    let at_start = weighted_thickness(&sim);
    let t0 = Instant::now();
    sim.advance_to(input.as_ref(), t_end).expect("integrates");
    let wall = t0.elapsed().as_secs_f64();
    sim.evaluate(input.as_ref()).expect("evaluates");
    let c = &sim.data.condyles;
    let q = sim.state.q();
    let thickness = at_start
        .or_else(|| weighted_thickness(&sim))
        .expect("the femur carries the load");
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

/// The insert's thickness Ξ under the last evaluation's contact, weighted by each node's
/// force [m] (None without contact).
fn weighted_thickness(sim: &Simulation) -> Option<f64> {
    let contacts = sim.contact.as_ref()?.contacts();
    let f: f64 = contacts.iter().map(|c| c.pressure * c.area).sum();
    let fxi: f64 = contacts
        .iter()
        .map(|c| c.pressure * c.area * sim.wear_nodes[c.index as usize].thickness)
        .sum();
    (f > 0.0).then(|| fxi / f)
}

/// OpenSim on a GC6 case for `duration` [s] (its closed "decimated" parts, springs at
/// the insert's faces, the foundation `thickness` [m]); with `gait` the gait case from
/// knee_sim's `start` (the gait's samples as a knee_sim CSV).
pub fn opensim_gc6(
    python: &Path,
    script: &Path,
    duration: f64,
    thickness: f64,
    gait: Option<(&std::path::Path, Vector3<f64>)>,
) -> Result<Gc6, String> {
    let t = duration.to_string();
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
