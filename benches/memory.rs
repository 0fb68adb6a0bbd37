//! Memory over a long run (a bench binary that prints figures; not a timed test): the
//! resident set size (VmRSS) of this process at the end of every gait cycle of the
//! offline driver — the path `knee_sim simulate` takes, wear accumulators on, no
//! recording — on the built-in implant and gait.
//!
//!     cargo bench --bench memory                      # 200 cycles at h = 0.6 mm
//!     cargo bench --bench memory -- --cycles 50 --h 0.4
//!
//! Printed: RSS after cycles 1, 20, 50, 100, … and the last, and the growth from
//! cycle 20 to the last, against a budget of 5 MB (the figure a long study or node run
//! needs to stay flat). Linux only (reads /proc/self/status).

use knee_core::gait::Gait;
use knee_core::sim::{cycle_period, run_cycles, Driver, Sample, SampleRates, Simulation};
use knee_core::SimParams as Params;

/// VmRSS of this process [kB].
fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn main() {
    let mut cycles = 200usize;
    let mut h = 0.6;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--cycles" => cycles = args.next().and_then(|v| v.parse().ok()).unwrap_or(cycles),
            "--h" => h = args.next().and_then(|v| v.parse().ok()).unwrap_or(h),
            _ => {} // cargo bench passes --bench
        }
    }
    let mut p = Params::default();
    p.contact.mesh_size = h * 1e-3;
    let gait = Gait::builtin(&p.gait).expect("built-in gait");
    let cycle = cycle_period(Some(&gait), &p.gait);
    let mut sim = Simulation::from_params(&p).expect("default model");
    sim.rest_on_insert(&gait).expect("rest");
    let mut driver = Driver::new(sim, cycle);
    let rates = SampleRates {
        pose: 200.0,
        pressure: 50.0,
    };
    let start = rss_kb();
    let mut at_cycle: Vec<u64> = Vec::with_capacity(cycles);
    println!(
        "memory: {cycles} cycles of the built-in gait at h = {h} mm, friction {}, wear on, \
         no recording; RSS before the first cycle {:.1} MB",
        p.friction.model.as_str(),
        start as f64 / 1024.0
    );
    let r: Result<(), knee_core::Error> =
        run_cycles(&mut driver, &gait, cycles, rates, &mut |_, kind| {
            if kind == Sample::CycleEnd {
                at_cycle.push(rss_kb());
            }
            Ok(())
        });
    if let Err(e) = r {
        println!("stopped after {} cycles: {e}", at_cycle.len());
    }
    println!("| cycle | RSS [MB] |");
    println!("|---|---|");
    let n = at_cycle.len();
    for (i, kb) in at_cycle.iter().enumerate() {
        let c = i + 1;
        if c == 1 || c % 50 == 0 || c == 20 || c == n {
            println!("| {c} | {:.1} |", *kb as f64 / 1024.0);
        }
    }
    if n > 20 {
        let growth = (at_cycle[n - 1] as f64 - at_cycle[19] as f64) / 1024.0;
        let peak = at_cycle[19..].iter().max().copied().unwrap_or(0) as f64 / 1024.0;
        println!(
            "growth from cycle 20 to {n}: {growth:+.2} MB (peak {peak:.1} MB); budget 5 MB: {}",
            if growth < 5.0 { "within" } else { "EXCEEDED" }
        );
    }
}
