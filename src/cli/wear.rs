//! `knee_sim wear RUN.mcap`: wear (methods i, ii, iii), cross-shear, PMO and creep of a
//! recorded cycle, extrapolated to `--cycles` service cycles: JSON, per-node CSV, PNG
//! wear and damage maps.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use knee_core::wear::cycle_damage;
use knee_core::wear::WearMethod as Method;
use knee_io::record::read_wear_cycles;
use knee_study::plot::{self, MapFigure};
use knee_study::spec::{MapQuantity, MapUnit};
use knee_study::wear_report::{map_panel, write_node_csv, WearJson};

use super::{ParamArgs, UsageError};

const AFTER_HELP: &str = "\
The run stores the tibial grid nodes once and, per completed gait cycle, their wear
accumulators (MCAP attachments `knee_sim/wear/grid.bin`, `knee_sim/wear/cycle_NNNNNN.bin`;
record.wear_encoding: quantized within 4.8e-7 of each column's largest value, or exact;
older recordings' `.json` cycles are read too). This command takes one cycle (default: the last one, the steady state), computes per node the cross-shear ratio,
the principal molecular orientation, the linear wear per cycle of methods i (Archard,
wear.archard_factor), ii (Kang) and iii (Abdelgaied) and the creep after N cycles
(Lee–Pienkowski), and writes into --out:
  wear.json        per method: max linear wear medial/lateral (mm/Mc), volumetric wear
                   (mm³/Mc), damage depth (wear × N + creep) medial/lateral (mm), max creep
  nodes.csv        one row per node (SI units named in the header)
  wear_map.png     linear wear on the tibial plateau (--map-unit), one panel per method
  damage_map.png   damage depth after N cycles (mm), one panel per method
Wear for N cycles is the cycle's wear × N (the paper's linear assumption).

Examples:
  knee_sim wear run.mcap
  knee_sim wear run.mcap --method iii --cycles 1e6 --out wear_iii/
  knee_sim wear run.mcap --cycle 2 --map-unit um_per_mc -p wear.cs_floor:=0.01";

/// Arguments of `knee_sim wear`.
#[derive(Debug, Clone, Args)]
#[command(after_help = AFTER_HELP)]
pub struct WearArgs {
    /// The recorded run: an .mcap file or a rosbag2 folder.
    #[arg(value_name = "RUN.mcap")]
    pub run: PathBuf,
    /// Wear method: i (Archard), ii (Kang), iii (Abdelgaied) or all.
    #[arg(long, value_name = "M", default_value = "all", value_parser = ["i", "ii", "iii", "all"])]
    pub method: String,
    /// Service cycles N for the extrapolated wear, damage and creep (default
    /// wear.cycles = 5e6).
    #[arg(long, value_name = "N")]
    pub cycles: Option<f64>,
    /// The recorded cycle to use (index from 0). Default: the last one.
    #[arg(long, value_name = "K")]
    pub cycle: Option<usize>,
    /// Output folder. Default: RUN's name with `_wear`, next to it.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Unit of the wear map.
    #[arg(long, value_name = "U", default_value = "mm_per_mc",
          value_parser = ["mm_per_mc", "um_per_mc", "mm", "um", "m"])]
    pub map_unit: String,
    #[command(flatten)]
    pub params: ParamArgs,
}

fn default_out(run: &Path) -> PathBuf {
    let stem = run
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    run.with_file_name(format!("{stem}_wear"))
}

impl WearArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let mut params = self.params.load()?;
        if let Some(n) = self.cycles {
            params = params.with("wear.cycles", serde_yaml_ng::Value::from(n))?;
        }
        if !self.run.exists() {
            return Err(
                UsageError(format!("{}: no such file or folder", self.run.display())).into(),
            );
        }
        let methods: Vec<Method> = match self.method.as_str() {
            "all" => Method::ALL.to_vec(),
            m => vec![Method::parse(m).expect("clap checked the value")],
        };
        let unit = MapUnit::parse(&self.map_unit).expect("clap checked the value");
        let rec = read_wear_cycles(&self.run)?;
        if let Some(w) = &rec.warning {
            eprintln!("warning: {w}");
        }
        if rec.cycles.is_empty() {
            return Err(UsageError(format!(
                "{}: no wear cycles recorded (runs store one per completed gait cycle; was \
                 the run shorter than a cycle, or wear.enabled false?)",
                self.run.display()
            ))
            .into());
        }
        let cycle = match self.cycle {
            None => rec.cycles.last().expect("not empty"),
            Some(k) => rec.cycles.iter().find(|c| c.cycle == k).ok_or_else(|| {
                let have: Vec<String> = rec.cycles.iter().map(|c| c.cycle.to_string()).collect();
                UsageError(format!(
                    "--cycle {k}: not recorded in {}; recorded cycles: {}",
                    self.run.display(),
                    have.join(", ")
                ))
            })?,
        };
        let damage = cycle_damage(&cycle.accumulators, &cycle.nodes, &params.sim.wear);
        let out = self.out.clone().unwrap_or_else(|| default_out(&self.run));
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        let json = WearJson::new(
            &self.run.display().to_string(),
            (cycle.cycle, rec.cycles.len(), cycle.t_start, cycle.t_end),
            &cycle.accumulators,
            &cycle.nodes,
            &damage,
            &methods,
        );
        let jpath = out.join("wear.json");
        std::fs::write(&jpath, serde_json::to_string_pretty(&json)? + "\n")
            .with_context(|| format!("writing {}", jpath.display()))?;
        write_node_csv(
            &out.join("nodes.csv"),
            &cycle.nodes,
            Some(&cycle.accumulators),
            &damage,
            &methods,
        )?;
        let maps = |q: MapQuantity, u: MapUnit, title: &str, file: &str| -> anyhow::Result<()> {
            let mut panels: Vec<_> = methods
                .iter()
                .map(|&m| {
                    map_panel(
                        &format!("method {}", m.name()),
                        &cycle.nodes,
                        &damage,
                        q,
                        m,
                        u,
                    )
                })
                .collect();
            let r = plot::value_range(panels.iter().flat_map(|p| p.cells.iter().map(|c| c.value)));
            for p in &mut panels {
                p.colour_range = Some(r);
            }
            MapFigure::new(title, panels).write_png(&out.join(file))?;
            Ok(())
        };
        let what = format!(
            "{}, cycle {} ({:.3}–{:.3} s)",
            self.run
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            cycle.cycle,
            cycle.t_start,
            cycle.t_end
        );
        maps(
            MapQuantity::Wear,
            unit,
            &format!("Linear wear: {what}"),
            "wear_map.png",
        )?;
        maps(
            MapQuantity::Damage,
            MapUnit::Mm,
            &format!(
                "Damage after {} cycles: {what}",
                plot::tick_label(damage.cycles)
            ),
            "damage_map.png",
        )?;
        println!(
            "cycle {} of {} recorded, {} nodes ({} in contact), N = {} cycles",
            cycle.cycle,
            rec.cycles.len(),
            json.nodes,
            json.nodes_in_contact,
            plot::tick_label(damage.cycles)
        );
        for &m in &methods {
            let s = &damage.methods[m.index()];
            println!(
                "method {:<3}  linear wear medial {:.4} / lateral {:.4} mm/Mc, volumetric {:.3} \
                 mm³/Mc, damage medial {:.4} / lateral {:.4} mm",
                m.name(),
                s.medial_mm_per_mc(),
                s.lateral_mm_per_mc(),
                s.volumetric_mm3_per_mc(),
                s.medial_damage * 1e3,
                s.lateral_damage * 1e3
            );
        }
        println!(
            "max creep medial {:.4} / lateral {:.4} mm; wrote {}",
            damage.max_creep[0] * 1e3,
            damage.max_creep[1] * 1e3,
            out.display()
        );
        Ok(())
    }
}
