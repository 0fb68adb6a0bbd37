//! `knee_sim evolve`: wear that reshapes the insert (issue 17; the update's equations are
//! [`knee_core::evolve`], the worn surface [`knee_core::geometry::BearingGrid::worn`]).
//!
//! The service life is cut into `updates` intervals. For k = 0, 1, …, updates the gait
//! runs to a steady cycle on the insert worn by the first k intervals (the depth map
//! `insert_depth_KK.csv`, loaded as `geometry.insert_wear_map` exactly as a user or the
//! node loads it); the steady cycle's wear and creep for the next interval are taken
//! off the insert. Row k of the report is the steady cycle after N_k service cycles;
//! the last row is the insert at the end of the service life.
//!
//! Beside it the report gives the paper's linear extrapolation: the first (as-made)
//! steady cycle's wear × N and creep δ(N), which is the same computation with one
//! update.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use knee_core::evolve::{EvolvePlan, InsertDamage};
use knee_core::geometry::DepthMap;
use knee_core::wear::{WearMethod, WearNode};
use knee_io::{Error, Params, Result};

use crate::case::{CaseOutput, CaseRequest, CaseRunner, CycleSpec};
use crate::plot::{self, Axis, Figure, Legend, LinePlot, MapFigure, Series};
use crate::report::Table;
use crate::wear_report::node_panel;

/// What `evolve` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct EvolveOptions {
    /// Service cycles, updates and the wear method removed.
    pub plan: EvolvePlan,
    /// How many gait cycles each steady cycle takes (the studies' steady-state test).
    pub cycles: CycleSpec,
    /// Gait file; `None` = the built-in level walking.
    pub gait: Option<PathBuf>,
}

/// The steady cycle on the insert after `cycles` service cycles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UpdateRow {
    /// Intervals taken off before this cycle (0 = as made).
    pub update: usize,
    /// Service cycles N_k the insert has seen.
    pub cycles: f64,
    /// Gait cycles run to reach the steady cycle.
    pub gait_cycles: usize,
    /// Whether the steady-state test was met (None for a fixed count).
    pub steady: Option<bool>,
    /// Volumetric wear rate of the steady cycle by each method [m³ per cycle].
    pub rate: [f64; WearMethod::COUNT],
    /// Cumulative worn volume by the plan's method [m³].
    pub volume: f64,
    /// Largest cumulative wear depth, medial and lateral [m].
    pub wear: [f64; 2],
    /// Largest cumulative creep depth [m].
    pub creep: f64,
    /// Largest depth removed (wear + creep) [m].
    pub depth: f64,
    /// Peak contact pressure over the cycle [Pa].
    pub peak_pressure: f64,
    /// Largest contact area over the cycle's probes, both condyles [m²].
    pub area: f64,
    /// Ranges over the cycle: AP (X) and ML (Z) translation [m], IE rotation and
    /// ab/adduction [rad].
    pub ranges: [f64; 4],
}

/// The whole evolution.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Evolution {
    /// One row per update, and the final insert.
    pub rows: Vec<UpdateRow>,
    /// The linear extrapolation from the first cycle to N_k, per row: (volume [m³],
    /// largest depth removed [m]).
    pub linear: Vec<(f64, f64)>,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
}

/// Phases at which the contact is probed for its area (fraction of the cycle).
const PROBES: usize = 50;

fn request(opts: &EvolveOptions) -> CaseRequest {
    CaseRequest {
        cycles: opts.cycles,
        gait: opts.gait.clone(),
        probe_phases: (0..PROBES).map(|i| i as f64 / PROBES as f64).collect(),
        trajectory_samples: 400,
        acceleration: false,
    }
}

fn range(v: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

fn row(k: usize, n: f64, out: &CaseOutput, damage: &InsertDamage, cycles: CycleSpec) -> UpdateRow {
    let t = &out.trajectory;
    let mut wear = [0.0f64; 2];
    for (nd, w) in out.wear_nodes.iter().zip(&damage.wear) {
        let c = nd.condyle.index();
        wear[c] = wear[c].max(*w);
    }
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    UpdateRow {
        update: k,
        cycles: n,
        gait_cycles: out.cycles.len(),
        steady: cycles.reached_steady(&out.cycles),
        rate: std::array::from_fn(|m| out.damage.methods[m].volume_per_cycle),
        volume: damage.volume,
        wear,
        creep: max(&damage.creep),
        depth: max(&damage.depth()),
        peak_pressure: out.cycles.last().map_or(0.0, |c| c.peak_max_pressure_pa),
        area: out
            .probes
            .iter()
            .map(|p| p.condyles[0].area + p.condyles[1].area)
            .fold(0.0, f64::max),
        ranges: [
            range(t.iter().map(|s| s.x[0])),
            range(t.iter().map(|s| s.x[2])),
            range(t.iter().map(|s| s.q[2])),
            range(t.iter().map(|s| s.q[1])),
        ],
    }
}

fn depth_figure(
    path: &Path,
    nodes: &[WearNode],
    damage: &InsertDamage,
    method: WearMethod,
) -> Result<()> {
    let n = plot::tick_label(damage.cycles);
    let mm = |v: &f64| if *v > 0.0 { v * 1e3 } else { f64::NAN };
    let panels = vec![
        node_panel(
            &format!("wear, method {}", method.name()),
            nodes,
            damage.wear.iter().map(mm),
            format!("linear wear after {n} cycles [mm]"),
        ),
        node_panel(
            "creep",
            nodes,
            damage.creep.iter().map(mm),
            format!("creep after {n} cycles [mm]"),
        ),
    ];
    MapFigure::new(format!("Insert after {n} cycles"), panels).write_png(path)
}

/// Run the evolution with `runner` on `params`, writing into `dir` (created): the
/// depth maps `insert_depth_KK.csv`, `maps/depth_KK.png`, `updates.csv`,
/// `volume_vs_cycles.png` and `report.md`. `log` receives one line per update.
pub fn run_evolve(
    params: &Params,
    opts: &EvolveOptions,
    runner: &dyn CaseRunner,
    dir: &Path,
    log: &mut dyn FnMut(&str),
) -> Result<Evolution> {
    opts.plan.validate()?;
    if !params.sim.geometry.insert_wear_map.is_empty() {
        return Err(Error::param(
            "geometry.insert_wear_map",
            format!(
                "is set ({}); evolve starts from the insert as made and writes its own depth maps",
                params.sim.geometry.insert_wear_map
            ),
        ));
    }
    if !params.sim.wear.enabled {
        return Err(Error::param(
            "wear.enabled",
            "is false; evolve needs the wear accumulators",
        ));
    }
    let maps = dir.join("maps");
    std::fs::create_dir_all(&maps).map_err(|e| Error::io(&maps, e))?;
    let plan = opts.plan;
    let req = request(opts);
    let mut ev = Evolution::default();
    let mut damage = InsertDamage::default();
    let mut first: Option<CaseOutput> = None;
    for k in 0..=plan.updates {
        let mut p = params.clone();
        let n_k = plan.cycles_after(k);
        if k > 0 {
            let f = dir.join(format!("insert_depth_{k:02}.csv"));
            p.sim.geometry.insert_wear_map = f.display().to_string();
        }
        let out = runner.run(&p, &req, &|_| {})?;
        if k == 0 {
            damage = InsertDamage::new(out.wear_nodes.len());
        }
        let r = row(k, n_k, &out, &damage, opts.cycles);
        log(&format!(
            "update {k}/{}: N = {}, {} gait cycles{}, wear rate {:.3} mm³/Mc (method {}), worn {:.3} mm³, max depth {:.4} mm, peak pressure {:.1} MPa",
            plan.updates,
            plot::tick_label(n_k),
            r.gait_cycles,
            if r.steady == Some(false) { " (not steady)" } else { "" },
            r.rate[plan.method.index()] * 1e15,
            plan.method.name(),
            r.volume * 1e9,
            r.depth * 1e3,
            r.peak_pressure * 1e-6
        ));
        ev.rows.push(r);
        if k < plan.updates {
            damage.advance(
                &out.accumulators,
                &out.wear_nodes,
                &p.sim.wear,
                plan.method,
                plan.interval(),
            )?;
            let name = format!("insert_depth_{:02}.csv", k + 1);
            let columns = out.wear_nodes.iter().map(|n| [n.position.x, n.position.z]);
            DepthMap::from_columns(columns, &damage.depth()).write(
                &dir.join(&name),
                &[
                    format!(
                        "knee_sim evolve: depth removed (wear, method {}, + creep) after {} service cycles",
                        plan.method.name(),
                        damage.cycles
                    ),
                    "load with -p geometry.insert_wear_map:=THIS_FILE (same contact.mesh_size)".into(),
                ],
            )?;
            ev.files.push(name);
            let png = format!("maps/depth_{:02}.png", k + 1);
            depth_figure(&dir.join(&png), &out.wear_nodes, &damage, plan.method)?;
            ev.files.push(png);
        }
        if k == 0 {
            first = Some(out);
        }
    }
    // the linear extrapolation: the first cycle with one interval to N_k
    let first = first.expect("update 0 ran");
    for r in &ev.rows {
        let mut lin = InsertDamage::new(first.wear_nodes.len());
        if r.cycles > 0.0 {
            lin.advance(
                &first.accumulators,
                &first.wear_nodes,
                &params.sim.wear,
                plan.method,
                r.cycles,
            )?;
        }
        let depth = lin.depth().into_iter().fold(0.0, f64::max);
        ev.linear.push((lin.volume, depth));
    }
    write_outputs(params, opts, dir, &mut ev)?;
    Ok(ev)
}

fn table(ev: &Evolution, method: WearMethod) -> Table {
    let mut t = Table {
        id: "updates".into(),
        title: "The steady cycle after each update".into(),
        md_header: [
            "update",
            "N",
            "gait cycles",
            "rate i/ii/iii (mm³/Mc)",
            "worn (mm³)",
            "linear (mm³)",
            "wear med/lat (mm)",
            "creep (mm)",
            "depth (mm)",
            "linear depth (mm)",
            "peak p (MPa)",
            "area (mm²)",
            "AP / ML (mm)",
            "IE / ab (°)",
        ]
        .map(String::from)
        .to_vec(),
        csv_header: [
            "update",
            "service_cycles",
            "gait_cycles",
            "steady",
            "rate_i_m3_per_cycle",
            "rate_ii_m3_per_cycle",
            "rate_iii_m3_per_cycle",
            "worn_volume_m3",
            "linear_volume_m3",
            "wear_medial_m",
            "wear_lateral_m",
            "creep_max_m",
            "depth_max_m",
            "linear_depth_max_m",
            "peak_pressure_pa",
            "contact_area_m2",
            "ap_range_m",
            "ml_range_m",
            "ie_range_rad",
            "abduction_range_rad",
        ]
        .map(String::from)
        .to_vec(),
        ..Default::default()
    };
    for (r, lin) in ev.rows.iter().zip(&ev.linear) {
        let mark = if r.steady == Some(false) { " †" } else { "" };
        t.md_rows.push(vec![
            r.update.to_string(),
            plot::tick_label(r.cycles),
            format!("{}{mark}", r.gait_cycles),
            format!(
                "{:.2} / {:.2} / {:.2}",
                r.rate[0] * 1e15,
                r.rate[1] * 1e15,
                r.rate[2] * 1e15
            ),
            format!("{:.2}", r.volume * 1e9),
            format!("{:.2}", lin.0 * 1e9),
            format!("{:.4} / {:.4}", r.wear[0] * 1e3, r.wear[1] * 1e3),
            format!("{:.4}", r.creep * 1e3),
            format!("{:.4}", r.depth * 1e3),
            format!("{:.4}", lin.1 * 1e3),
            format!("{:.1}", r.peak_pressure * 1e-6),
            format!("{:.0}", r.area * 1e6),
            format!("{:.2} / {:.2}", r.ranges[0] * 1e3, r.ranges[1] * 1e3),
            format!(
                "{:.2} / {:.2}",
                r.ranges[2].to_degrees(),
                r.ranges[3].to_degrees()
            ),
        ]);
        let mut c = vec![
            r.update.to_string(),
            r.cycles.to_string(),
            r.gait_cycles.to_string(),
            r.steady.map_or("".into(), |s| s.to_string()),
        ];
        c.extend(r.rate.iter().map(|v| v.to_string()));
        c.extend(
            [
                r.volume,
                lin.0,
                r.wear[0],
                r.wear[1],
                r.creep,
                r.depth,
                lin.1,
                r.peak_pressure,
                r.area,
            ]
            .iter()
            .chain(&r.ranges)
            .map(|v| v.to_string()),
        );
        t.csv_rows.push(c);
    }
    t.notes.push(format!(
        "Method {} shapes the insert; the rates of all three are those of each row's steady cycle on the insert as it is then. \"linear\": the first (as-made) cycle's wear × N and creep δ(N), the paper's extrapolation. Depth = wear + creep, the largest at any node. Peak p over the cycle; area the largest over {PROBES} instants. † not steady after the cycle cap.",
        method.name()
    ));
    t
}

fn write_outputs(
    params: &Params,
    opts: &EvolveOptions,
    dir: &Path,
    ev: &mut Evolution,
) -> Result<()> {
    let plan = opts.plan;
    let write = |name: &str, text: &str| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))
    };
    let t = table(ev, plan.method);
    write("updates.csv", &t.csv())?;
    let mc = |n: f64| n * 1e-6;
    // one quantity against its linear extrapolation, vs service cycles
    let against_linear = |title: &str,
                          y: String,
                          evolved: &dyn Fn(&UpdateRow) -> f64,
                          linear: &dyn Fn(&(f64, f64)) -> f64| {
        let pts = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
            (0..ev.rows.len())
                .map(|k| (mc(ev.rows[k].cycles), f(k)))
                .collect()
        };
        LinePlot::new(title, Axis::linear("service cycles [Mc]"), Axis::linear(y))
            .with_series(Series::new(
                "geometry updated",
                pts(&|k| evolved(&ev.rows[k])),
            ))
            .with_series(Series::new(
                "linear extrapolation",
                pts(&|k| linear(&ev.linear[k])),
            ))
            .with_legend(Legend::UpperLeft)
    };
    let vol = against_linear(
        "Worn volume",
        format!("volume, method {} [mm³]", plan.method.name()),
        &|r| r.volume * 1e9,
        &|l| l.0 * 1e9,
    );
    let depth = against_linear(
        "Largest depth removed (wear + creep)",
        "depth [mm]".into(),
        &|r| r.depth * 1e3,
        &|l| l.1 * 1e3,
    );
    let pressure = LinePlot::new(
        "Peak contact pressure over the cycle",
        Axis::linear("service cycles [Mc]"),
        Axis::linear("pressure [MPa]"),
    )
    .with_series(Series::new(
        "",
        ev.rows
            .iter()
            .map(|r| (mc(r.cycles), r.peak_pressure * 1e-6))
            .collect(),
    ))
    .with_legend(Legend::Hidden);
    let area = LinePlot::new(
        "Largest contact area over the cycle",
        Axis::linear("service cycles [Mc]"),
        Axis::linear("area, both condyles [mm²]"),
    )
    .with_series(Series::new(
        "",
        ev.rows
            .iter()
            .map(|r| (mc(r.cycles), r.area * 1e6))
            .collect(),
    ))
    .with_legend(Legend::Hidden);
    let mut fig = Figure::new(
        "Wear-driven geometry update against the linear extrapolation",
        vec![vol, depth, pressure, area],
    );
    fig.columns = 2;
    fig.write_png(&dir.join("volume_vs_cycles.png"))?;
    ev.files.insert(0, "volume_vs_cycles.png".into());
    ev.files.insert(0, "updates.csv".into());

    let last = ev.rows.last().expect("rows");
    let lin = ev.linear.last().expect("rows");
    let first = &ev.rows[0];
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    let mut md = String::new();
    let _ = writeln!(md, "# Wear-driven geometry update\n");
    let _ = writeln!(
        md,
        "{} service cycles in {} updates of {} cycles; method {} removes the wear, Lee–Pienkowski creep (time hardening) the creep. Each row is the steady gait cycle on the insert worn so far (the depth map of the row, loaded as `geometry.insert_wear_map`). Friction `{}`, mesh {} mm, gait {}.\n",
        plot::tick_label(plan.service_cycles),
        plan.updates,
        plot::tick_label(plan.interval()),
        plan.method.name(),
        params.sim.friction.model.as_str(),
        params.sim.contact.mesh_size * 1e3,
        opts.gait
            .as_ref()
            .map_or("built-in level walking".to_string(), |g| g.display().to_string())
    );
    let _ = writeln!(
        md,
        "## At {} cycles\n",
        plot::tick_label(plan.service_cycles)
    );
    let _ = writeln!(
        md,
        "| | geometry updated | linear extrapolation | ratio |\n|---|---|---|---|"
    );
    let _ = writeln!(
        md,
        "| worn volume (mm³) | {:.2} | {:.2} | {:.3} |",
        last.volume * 1e9,
        lin.0 * 1e9,
        ratio(last.volume, lin.0)
    );
    let _ = writeln!(
        md,
        "| largest depth, wear + creep (mm) | {:.4} | {:.4} | {:.3} |",
        last.depth * 1e3,
        lin.1 * 1e3,
        ratio(last.depth, lin.1)
    );
    let _ = writeln!(
        md,
        "| wear rate, method {} (mm³/Mc) | {:.3} at the end | {:.3} as made | {:.3} |",
        plan.method.name(),
        last.rate[plan.method.index()] * 1e15,
        first.rate[plan.method.index()] * 1e15,
        ratio(
            last.rate[plan.method.index()],
            first.rate[plan.method.index()]
        )
    );
    let _ = writeln!(
        md,
        "| peak pressure (MPa) | {:.1} at the end | {:.1} as made | {:.3} |",
        last.peak_pressure * 1e-6,
        first.peak_pressure * 1e-6,
        ratio(last.peak_pressure, first.peak_pressure)
    );
    let _ = writeln!(
        md,
        "| largest contact area (mm²) | {:.0} at the end | {:.0} as made | {:.3} |\n",
        last.area * 1e6,
        first.area * 1e6,
        ratio(last.area, first.area)
    );
    let _ = writeln!(md, "![volume and depth vs cycles](volume_vs_cycles.png)\n");
    let _ = writeln!(md, "## Updates\n\n{}", t.markdown());
    let _ = writeln!(md, "Per-row values: `updates.csv` (SI units).\n");
    let _ = writeln!(md, "## Maps\n");
    for f in ev
        .files
        .iter()
        .filter(|f| f.ends_with(".png") && f.starts_with("maps/"))
    {
        let _ = writeln!(md, "![{f}]({f})\n");
    }
    let _ = writeln!(
        md,
        "Depth maps (CSV `x_m,z_m,depth_m`): {}. The last is the insert at the end; `knee_sim simulate` and the node load it with `-p geometry.insert_wear_map:=FILE`.",
        ev.files
            .iter()
            .filter(|f| f.ends_with(".csv") && f.starts_with("insert_depth"))
            .map(|f| format!("`{f}`"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    write("report.md", &md)?;
    ev.files.push("report.md".into());
    Ok(())
}
