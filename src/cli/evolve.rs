//! `knee_sim evolve --out DIR`: wear that reshapes the insert, update by update, beside
//! the paper's linear extrapolation.

use std::path::PathBuf;

use clap::Args;
use knee_core::evolve::EvolvePlan;
use knee_core::wear::WearMethod;
use knee_study::evolve::{run_evolve, EvolveOptions};
use knee_study::sim_case::SimCaseRunner;
use knee_study::CycleSpec;

use super::{ParamArgs, UsageError};

const AFTER_HELP: &str = "\
simulate, wear, study and the node take one steady gait cycle's wear and multiply it by
the service cycles: the paper's linear assumption. evolve cuts the service life into
--updates intervals instead. For each it runs the gait to a steady cycle on the insert
as it is, removes that interval's wear (--method) and creep (Lee-Pienkowski, time
hardening) from the bearing surface node by node (heights, normals, areas and the
foundation thickness follow), and goes on with the worn insert.

DIR gets:
  report.md              the end state beside the linear extrapolation, a row per update
                         (wear rates i/ii/iii, worn volume, wear and creep depth, peak
                         pressure, contact area, AP/ML/IE/ab-ad ranges), figures embedded
  updates.csv            the rows, SI units
  volume_vs_cycles.png   worn volume and largest depth vs cycles, against linear
  maps/depth_KK.png      wear and creep maps after update KK
  insert_depth_KK.csv    the depth removed after update KK (x_m,z_m,depth_m); simulate and
                         the node load it with -p geometry.insert_wear_map:=FILE

Each steady cycle: until the femur trajectory changes less than --steady (m RMS) from
one cycle to the next, after at least 3 and at most --max-cycles cycles. With
--updates 1 the result is the linear extrapolation itself.

Examples:
  knee_sim evolve --out out/evolve
  knee_sim evolve --service-cycles 5e6 --updates 10 --method ii --out out/evolve_ii
  knee_sim evolve --updates 4 --out out/e -p friction.model:=B1 -p contact.mesh_size:=0.0006";

/// Arguments of `knee_sim evolve`.
#[derive(Debug, Clone, Args)]
#[command(after_help = AFTER_HELP)]
pub struct EvolveArgs {
    /// Output folder (created; files of the same names are replaced).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Service cycles in all.
    #[arg(long, value_name = "N", default_value_t = 5e6)]
    pub service_cycles: f64,
    /// Geometry updates over the service life (each after N / updates cycles).
    #[arg(long, value_name = "K", default_value_t = 10)]
    pub updates: usize,
    /// The wear method whose depth is removed: i (Archard), ii (Kang), iii (Abdelgaied).
    #[arg(long, value_name = "M", default_value = "i", value_parser = ["i", "ii", "iii"])]
    pub method: String,
    /// Steady-state threshold: RMS change of the femur trajectory between cycles [m].
    #[arg(long, value_name = "METRES", default_value_t = 5e-5)]
    pub steady: f64,
    /// Most gait cycles per update (a cycle still changing then is marked not steady).
    #[arg(long, value_name = "N", default_value_t = 6)]
    pub max_cycles: usize,
    /// Gait file (bag, CSV, OpenSim .sto/.mot). Default: the built-in level walking.
    #[arg(long, value_name = "FILE")]
    pub gait: Option<PathBuf>,
    /// No per-update lines on stderr.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub params: ParamArgs,
}

impl EvolveArgs {
    pub fn run(self) -> anyhow::Result<()> {
        if !(self.steady.is_finite() && self.steady > 0.0) {
            return Err(UsageError(format!(
                "--steady: {} must be a positive length in metres (e.g. 5e-5)",
                self.steady
            ))
            .into());
        }
        if self.max_cycles < 2 {
            return Err(UsageError(
                "--max-cycles: at least 2 (the steady test compares two cycles)".into(),
            )
            .into());
        }
        if let Some(g) = &self.gait {
            if !g.exists() {
                return Err(UsageError(format!("--gait {}: no such file", g.display())).into());
            }
        }
        let params = self.params.load()?;
        let method = WearMethod::parse(&self.method).expect("clap checked the value");
        let opts = EvolveOptions {
            plan: EvolvePlan {
                service_cycles: self.service_cycles,
                updates: self.updates,
                method,
            },
            cycles: CycleSpec::Steady {
                threshold_m: self.steady,
                min_cycles: 3.min(self.max_cycles),
                max_cycles: self.max_cycles,
            },
            gait: self.gait.clone(),
        };
        let quiet = self.quiet;
        let mut log = |line: &str| {
            if !quiet {
                eprintln!("{line}");
            }
        };
        let ev = run_evolve(&params, &opts, &SimCaseRunner::new(), &self.out, &mut log)?;
        let (last, lin) = (ev.rows.last().unwrap(), ev.linear.last().unwrap());
        println!(
            "after {} cycles: worn {:.2} mm³ (linear {:.2}), largest depth {:.4} mm (linear {:.4}), peak pressure {:.1} MPa (as made {:.1})",
            knee_study::plot::tick_label(self.service_cycles),
            last.volume * 1e9,
            lin.0 * 1e9,
            last.depth * 1e3,
            lin.1 * 1e3,
            last.peak_pressure * 1e-6,
            ev.rows[0].peak_pressure * 1e-6
        );
        println!("report: {}", self.out.join("report.md").display());
        Ok(())
    }
}
