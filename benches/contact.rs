//! Contact evaluation benchmark (a bench binary that prints figures; not a timed test).
//!
//! `cargo bench --bench contact` (add `-- --quick` for fewer samples, `-- --gc6` for the
//! 6th Grand Challenge implant too: the bundled `geometry.implant: gc6_dm`, its "DM"
//! contact meshes from OpenSim-JAM's jam-resources, Phong-refined as every STL is). For
//! h = 0.6 / 0.4 / 0.2 mm on the built-in implant:
//! one contact evaluation (detect → pressures → friction → resultants) per state of a
//! gait-like sequence sampled every 1e-4 s (an RKF45 step), single thread, timed one by
//! one, three times from the same start keeping each evaluation's fastest time (the
//! machine is shared); prints the median and mean µs per evaluation (the mean split into
//! plain band evaluations, list rebuilds and full passes), nodes tested and in contact per
//! evaluation, how often the coherence lists were rebuilt, and the depth error of the
//! height maps against the exact parry distance over the contact nodes of sampled states.
//!
//! Then the faceted-sphere rows, h = 0.4 / 0.25 / 0.2 mm (`-- --sphere` for these alone):
//! a sphere (R = 30 mm) written as an STL with 1° facets on a ±15 mm slab STL, read as
//! any user's files (`geometry.femur_stl`, `insert_stl`; `common/faceted.rs`), over the
//! same gait-like sequence (the sphere rolls in place of the condyles).

use std::time::Instant;

#[path = "common/faceted.rs"]
mod faceted;

use knee_core::contact::{
    sequence, CondyleSummary, ContactModel, Detection, FemurState, NoFriction, NodeContact, Simd,
};
use knee_core::geometry::ImplantKind;
use knee_core::SimParams as Params;
use nalgebra::Vector3;

struct Row {
    label: String,
    /// total µs spent in plain band evaluations, rebuilds, full passes
    split: [f64; 3],
    median: f64,
    mean: f64,
    p90: f64,
    tested: f64,
    contact: f64,
    full: u64,
    rebuilds: u64,
    exact: f64,
    depth_err: f64,
}

fn coulomb(n: &NodeContact, _c: &CondyleSummary) -> Vector3<f64> {
    let u = n.slip_velocity;
    let l = u.norm();
    let mu = 0.065 * (l / 0.005).min(1.0);
    if l > 0.0 {
        -u * (mu * n.pressure / l)
    } else {
        Vector3::zeros()
    }
}

/// Time every evaluation of `seq` `reps` times from the same start (the work is
/// deterministic) and keep each evaluation's fastest time: a filter for the noise of a
/// shared machine.
fn run(label: &str, m: &ContactModel, seq: &[FemurState], friction: bool, err_every: usize) -> Row {
    let reps = 3;
    let mut best = vec![f64::INFINITY; seq.len()];
    let mut kinds = vec![0usize; seq.len()];
    let (mut tested, mut contact) = (0usize, 0usize);
    let mut stats = Default::default();
    let mut fr = coulomb;
    for rep in 0..reps {
        let mut s = m.scratch();
        for st in seq.iter().take(200) {
            m.evaluate(st, &mut s, &mut NoFriction);
        }
        s.reset();
        let before = s.stats();
        for (k, st) in seq.iter().enumerate() {
            let k0 = s.stats();
            let t0 = Instant::now();
            let r = if friction {
                m.evaluate(st, &mut s, &mut fr)
            } else {
                m.evaluate(st, &mut s, &mut NoFriction)
            };
            let dt = t0.elapsed().as_secs_f64() * 1e6;
            best[k] = best[k].min(dt);
            let k1 = s.stats();
            kinds[k] = if k1.full_passes > k0.full_passes {
                2
            } else if k1.band_rebuilds > k0.band_rebuilds {
                1
            } else {
                0
            };
            if rep == 0 {
                tested += r.nodes_tested;
                contact += r.nodes_in_contact;
            }
            std::hint::black_box(r);
        }
        if rep == 0 {
            let a = s.stats();
            stats = knee_core::contact::DetectionStats {
                evaluations: a.evaluations - before.evaluations,
                full_passes: a.full_passes - before.full_passes,
                band_rebuilds: a.band_rebuilds - before.band_rebuilds,
                exact_queries: a.exact_queries - before.exact_queries,
                nodes_tested: a.nodes_tested - before.nodes_tested,
                nodes_rebuilt: a.nodes_rebuilt - before.nodes_rebuilt,
            };
        }
    }
    let n = seq.len() as f64;
    let mut split = [0.0; 3];
    for (t, k) in best.iter().zip(&kinds) {
        split[*k] += t / n;
    }
    let mean = best.iter().sum::<f64>() / n;
    let mut times = best.clone();
    times.sort_by(|a, b| a.total_cmp(b));
    // depth error of the detection against the exact distance on the contact nodes
    let mut depth_err: f64 = 0.0;
    if err_every > 0 {
        let mut s2 = m.scratch();
        for st in seq.iter().step_by(err_every) {
            m.evaluate(st, &mut s2, &mut NoFriction);
            for c in s2.contacts() {
                if let Some((de, _)) = m.exact_depth(c.index as usize, st, 1e-3) {
                    depth_err = depth_err.max((c.depth - de).abs());
                }
            }
        }
    }
    Row {
        label: label.to_string(),
        split,
        median: times[times.len() / 2],
        mean,
        p90: times[times.len() * 9 / 10],
        tested: tested as f64 / n,
        contact: contact as f64 / n,
        full: stats.full_passes,
        rebuilds: stats.band_rebuilds,
        exact: stats.exact_queries as f64 / n,
        depth_err,
    }
}

fn model(p: &Params) -> ContactModel {
    let t = Instant::now();
    let m = ContactModel::new(&p.contact, &p.geometry, p.body.side).expect("model");
    eprintln!(
        "  built {:?} in {:.2} s ({} nodes, kernel {:?})",
        m,
        t.elapsed().as_secs_f64(),
        m.grid().nodes.len(),
        m.kernel()
    );
    m
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let with_gc6 = args.iter().any(|a| a == "--gc6");
    let only_sphere = args.iter().any(|a| a == "--sphere");
    let n = if quick { 2000 } else { 11000 };
    let mut rows = Vec::new();
    if args.iter().any(|a| a == "--profile") {
        // evaluations only, for a profiler: the 0.4 mm case over and over
        let p = Params::default();
        let m = model(&p);
        let seq = sequence::gait_like(&m, n, 1.1);
        let mut s = m.scratch();
        let t0 = Instant::now();
        for _ in 0..20 {
            for st in &seq {
                std::hint::black_box(m.evaluate(st, &mut s, &mut NoFriction));
            }
        }
        println!(
            "{:.2} µs mean",
            t0.elapsed().as_secs_f64() / (20 * seq.len()) as f64 * 1e6
        );
        return;
    }
    if let Some(pos) = args.iter().position(|a| a == "--bands") {
        // tuning aid: the 0.4 mm case with the given coherence widths (comma separated)
        let w: Vec<f64> = args[pos + 1]
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        let mut p = Params::default();
        p.contact.coherence_bands = [w[0], w[1], w[2]];
        let m = model(&p);
        let seq = sequence::gait_like(&m, n, 1.1);
        let r = run("bands", &m, &seq, false, 0);
        println!(
            "bands {w:?}: median {:.2} µs, mean {:.2} µs ({:.1} + {:.1} + {:.1}), tested {:.0}, rebuilds {}, full {}",
            r.median, r.mean, r.split[0], r.split[1], r.split[2], r.tested, r.rebuilds, r.full
        );
        return;
    }
    if args.iter().any(|a| a == "--kernel") {
        let p = Params::default();
        let m = model(&p);
        let seq = sequence::gait_like(&m, 50, 1.1);
        for k in [m.kernel(), knee_core::contact::simd::Kernel::Scalar] {
            let (mut nan, mut t) = (0usize, 0.0);
            for st in &seq {
                let _ = m.kernel_depths(k, st);
                let t0 = Instant::now();
                let d = m.kernel_depths(k, st);
                t += t0.elapsed().as_secs_f64();
                nan += d.iter().filter(|x| x.is_nan()).count();
            }
            println!(
                "{k:?} kernel over all {} nodes: {:.1} µs per pass ({:.2} ns/node), {:.0} NaN per pass",
                m.grid().nodes.len(),
                t / seq.len() as f64 * 1e6,
                t / seq.len() as f64 / m.grid().nodes.len() as f64 * 1e9,
                nan as f64 / seq.len() as f64
            );
        }
        return;
    }
    for h in [0.0006, 0.0004, 0.0002] {
        if only_sphere {
            break;
        }
        let mut p = Params::default();
        p.contact.mesh_size = h;
        let m = model(&p);
        let seq = sequence::gait_like(&m, n, 1.1);
        let tag = format!("built-in h={:.1}mm", h * 1e3);
        rows.push(run(&format!("{tag} AVX2/auto"), &m, &seq, false, n / 20));
        if h == 0.0004 {
            rows.push(run(
                &format!("{tag} auto + Coulomb friction"),
                &m,
                &seq,
                true,
                0,
            ));
            let mut q = p.clone();
            q.contact.simd = Simd::Scalar;
            rows.push(run(
                &format!("{tag} scalar kernel"),
                &model(&q),
                &seq,
                false,
                0,
            ));
            let mut q = p.clone();
            q.contact.coherence = false;
            rows.push(run(
                &format!("{tag} no coherence"),
                &model(&q),
                &seq[..n / 20],
                false,
                0,
            ));
            let mut q = p.clone();
            q.contact.detection = Detection::Exact;
            rows.push(run(
                &format!("{tag} exact (parry) + coherence"),
                &model(&q),
                &seq[..n / 10],
                false,
                0,
            ));
            let mut q = p.clone();
            q.contact.block_cull = true;
            q.contact.coherence = false;
            rows.push(run(
                &format!("{tag} block cull, no coherence"),
                &model(&q),
                &seq[..n / 20],
                false,
                0,
            ));
        }
    }
    if with_gc6 {
        for h in [0.0006, 0.0004, 0.0002] {
            let mut p = Params::default();
            p.geometry.implant = ImplantKind::Gc6Dm;
            p.contact.mesh_size = h;
            let m = model(&p);
            let seq = sequence::gait_like(&m, n, 1.1);
            rows.push(run(
                &format!("GC6 h={:.1}mm AVX2/auto", h * 1e3),
                &m,
                &seq,
                false,
                n / 20,
            ));
        }
    }
    // a sphere STL with 1° facets on a flat slab, read as any user STL
    let dir = faceted::temp_dir("contact");
    let geometry = faceted::write_case(&dir, 0.015);
    for h in [0.0004, 0.00025, 0.0002] {
        let mut p = Params {
            geometry: geometry.clone(),
            ..Params::default()
        };
        p.contact.mesh_size = h;
        let m = model(&p);
        let seq = sequence::gait_like(&m, n, 1.1);
        rows.push(run(
            &format!("faceted sphere h={:.2}mm AVX2/auto", h * 1e3),
            &m,
            &seq,
            false,
            n / 20,
        ));
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!();
    println!(
        "| case | median µs | mean µs (band + rebuilds + full passes) | p90 µs | nodes tested | in contact | full passes | band rebuilds | exact queries/eval | max |ΔD| µm |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {:.2} | {:.2} ({:.1} + {:.1} + {:.1}) | {:.2} | {:.0} | {:.0} | {} | {} | {:.1} | {} |",
            r.label,
            r.median,
            r.mean,
            r.split[0],
            r.split[1],
            r.split[2],
            r.p90,
            r.tested,
            r.contact,
            r.full,
            r.rebuilds,
            r.exact,
            if r.depth_err > 0.0 {
                format!("{:.3}", r.depth_err * 1e6)
            } else {
                "-".into()
            }
        );
    }
}
