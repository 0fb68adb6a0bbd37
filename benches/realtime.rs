//! Real-time factor of the complete model (a bench binary that prints figures; not a
//! timed test): built-in gait on the built-in implant (and `--gc6`: the bundled GC6 one), friction B2, ligaments, wear accumulators, at
//! contact mesh sizes h = 0.6 / 0.4 / 0.2 mm, single thread, no recording.
//!
//!     cargo bench --bench realtime                # 3 repetitions of one gait cycle per h
//!     cargo bench --bench realtime -- --reps 5 --h 0.4
//!     cargo bench --bench realtime -- --gc6       # the bundled GC6 implant as well
//!     cargo bench --bench realtime -- --friction B2,lugre,dahl --h 0.4   # friction laws side by side
//!     cargo bench --bench realtime -- --threads 1,2 --h 0.4,0.2        # one and two threads
//!     cargo bench --bench realtime -- --sphere    # the faceted-sphere STL case as well
//!     cargo bench --bench realtime -- --sphere-only --facets 3 --h 0.2 --reps 1   # that alone
//!
//! For each h the model is built once, the femur settled on the insert and one cycle run
//! as warm-up (so the contact lists and caches are in their steady regime); then one
//! cycle (1.1 s of simulated time) is timed `--reps` times from the state the previous
//! repetition left. With `--threads 1,2` the repetitions alternate between the thread
//! counts on the same simulation (its results do not depend on them), and a last row
//! gives the ratio of the medians. Printed per h: the median and the range of the real-time factor
//! (simulated s / wall s), evaluations of the right-hand side per simulated second, and
//! µs per evaluation (median repetition). The machine is shared: the median is the
//! figure to quote, and the load average is printed with it. Pin to one core with
//! `taskset -c 0` in front of cargo for the strictly single-core figure.
//!
//! `--sphere` adds a row per h for a user's STL that is not a knee: a sphere (R = 30 mm)
//! written with 1° facets (`--facets DEG`) on a ±6 mm slab STL (`common/faceted.rs`), read through
//! `geometry.femur_stl`/`insert_stl`, settling under a constant 600 N for 0.3 s from
//! first touch (no gait: a sphere has nothing to hold it under the gait's moments; the
//! case `peer_opensim` also runs in OpenSim). Each repetition builds its model anew.

use std::time::Instant;

#[path = "common/faceted.rs"]
mod faceted;

use knee_core::gait::Gait;
use knee_core::geometry::ImplantKind;
use knee_core::sim::Simulation;
use knee_core::SimParams as Params;

fn main() {
    let mut reps = 3usize;
    let mut sizes = vec![0.6, 0.4, 0.2];
    let mut implants = vec![ImplantKind::Builtin];
    let mut frictions = vec!["B2".to_string()];
    let mut threads = vec![1usize];
    let mut sphere = false;
    let mut facets = faceted::STEP_DEG;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--reps" => reps = args.next().and_then(|v| v.parse().ok()).unwrap_or(reps),
            "--h" => {
                sizes = args
                    .next()
                    .map(|v| v.split(',').filter_map(|s| s.parse().ok()).collect())
                    .unwrap_or(sizes)
            }
            "--gc6" => implants.push(ImplantKind::Gc6Dm),
            "--sphere" => sphere = true,
            "--sphere-only" => {
                sphere = true;
                implants.clear();
            }
            "--facets" => facets = args.next().and_then(|v| v.parse().ok()).unwrap_or(facets),
            "--friction" => {
                frictions = args
                    .next()
                    .map(|v| v.split(',').map(str::to_string).collect())
                    .unwrap_or(frictions)
            }
            "--threads" => {
                threads = args
                    .next()
                    .map(|v| v.split(',').filter_map(|s| s.parse().ok()).collect())
                    .unwrap_or(threads)
            }
            _ => {} // cargo bench passes --bench
        }
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "realtime: complete model, built-in gait, ligaments on; \
         {reps} repetitions of one 1.1 s cycle after a warm-up cycle; load average {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!("| implant | friction | h | threads | real-time factor (median, range) | evaluations per simulated s | µs per evaluation | nodes |");
    println!("|---|---|---|---|---|---|---|---|");
    let cases: Vec<(ImplantKind, f64, String)> = implants
        .iter()
        .flat_map(|i| sizes.iter().map(move |h| (*i, *h)))
        .flat_map(|(i, h)| frictions.iter().map(move |f| (i, h, f.clone())))
        .collect();
    for (implant, h, friction) in cases {
        let mut p = Params::default();
        p.geometry.implant = implant;
        p.contact.mesh_size = h * 1e-3;
        p.friction.model = match knee_core::friction::ModelName::ALL
            .into_iter()
            .find(|m| m.as_str() == friction)
        {
            Some(m) => m,
            None => {
                eprintln!("realtime: --friction {friction}: not a friction model");
                std::process::exit(2);
            }
        };
        let gait = Gait::builtin(&p.gait).expect("built-in gait");
        let cycle = p.gait.cycle_duration;
        let mut sim = Simulation::from_params(&p).expect("default model");
        sim.rest_on_insert(&gait).expect("rest");
        let t0 = sim.state.t;
        sim.advance_to(&gait, t0 + cycle).expect("warm-up cycle");
        // (rtf, wall, evaluations) per thread count
        let mut runs: Vec<Vec<(f64, f64, u64)>> = vec![Vec::new(); threads.len()];
        for _ in 0..reps {
            for (k, &n) in threads.iter().enumerate() {
                if let Err(e) = sim.set_threads(n) {
                    eprintln!("realtime: --threads {n}: {e}");
                    std::process::exit(2);
                }
                let e0 = sim.stats().evaluations;
                let t = sim.state.t;
                let w = Instant::now();
                sim.advance_to(&gait, t + cycle).expect("cycle");
                let wall = w.elapsed().as_secs_f64();
                runs[k].push((cycle / wall, wall, sim.stats().evaluations - e0));
            }
        }
        let name = match implant {
            ImplantKind::Builtin => "built-in",
            ImplantKind::Gc6Dm => "gc6_dm",
        };
        let mut medians = Vec::new();
        for (runs, n) in runs.iter_mut().zip(&threads) {
            runs.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (rtf, wall, evals) = runs[runs.len() / 2];
            medians.push(rtf);
            println!(
                "| {name} | {friction} | {h} mm | {n} | {rtf:.2} ({:.2}–{:.2}) | {:.0} | {:.1} | {} |",
                runs[0].0,
                runs[runs.len() - 1].0,
                evals as f64 / cycle,
                wall / evals as f64 * 1e6,
                sim.wear_nodes.len()
            );
        }
        if threads.len() > 1 {
            let ratios: Vec<String> = medians[1..]
                .iter()
                .zip(&threads[1..])
                .map(|(m, n)| format!("{n} threads: {:.2}×", m / medians[0]))
                .collect();
            println!(
                "| {name} | {friction} | {h} mm | ratio of medians to {} thread(s) | {} | | | |",
                threads[0],
                ratios.join(", ")
            );
        }
    }
    if !sphere {
        return;
    }
    let dir = faceted::temp_dir("realtime");
    let stl = faceted::write_case_with(&dir, faceted::HALF, facets);
    for h in &sizes {
        let mut runs: Vec<faceted::Settled> = (0..reps)
            .map(|_| faceted::settle(h * 1e-3, Some(&stl)))
            .collect();
        runs.sort_by(|a, b| b.wall_per_sim.total_cmp(&a.wall_per_sim));
        let m = &runs[runs.len() / 2];
        println!(
            "| {facets}°-faceted sphere STL on a slab, 600 N static | none | {h} mm | 1 | {:.2} ({:.2}–{:.2}) | {:.0} | {:.1} | |",
            1.0 / m.wall_per_sim,
            1.0 / runs[0].wall_per_sim,
            1.0 / runs[runs.len() - 1].wall_per_sim,
            m.evaluations as f64 / faceted::T_END,
            m.wall_per_sim * faceted::T_END / m.evaluations as f64 * 1e6,
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
