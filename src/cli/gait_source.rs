//! `--gait SOURCE` shared by `simulate`, `node` and `gait`: the built-in profile, a CSV,
//! an OpenSim `.sto`/`.mot`, or a gait bag (`.mcap` / rosbag2 folder).

use std::path::PathBuf;

use clap::Args;
use knee_sim::gait::opensim::{self, StoMapping};
use knee_sim::gait::{Gait, GaitOptions};
use knee_sim::{topics, Params};

use super::UsageError;

/// Where the gait comes from.
#[derive(Debug, Clone, Default, Args)]
pub struct GaitSource {
    /// Gait input: a bag (.mcap or rosbag2 folder with /knee/flexion_angle and
    /// /knee/femur_load), a CSV (columns time, flexion, fx fy fz, mx my mz; SI), or an
    /// OpenSim .sto/.mot (see --sto-columns). Default: the built-in synthetic
    /// level-walking profile (gait.body_weight, gait.cycle_duration).
    #[arg(long, value_name = "BAG|CSV|STO")]
    pub gait: Option<PathBuf>,
    /// Columns of an OpenSim .sto/.mot, as KEY=COLUMN pairs separated by commas; keys:
    /// time, flexion, fx, fy, fz, mx, my, mz (unnamed load components are zero),
    /// degrees=yes|no when the header has no inDegrees.
    /// Example: flexion=knee_angle_r,fy=knee_r_on_femur_fy
    #[arg(long, value_name = "MAP")]
    pub sto_columns: Option<String>,
}

impl GaitSource {
    /// Load the gait with the parameters' options.
    pub fn load(&self, params: &Params) -> anyhow::Result<Gait> {
        let opts = GaitOptions::from_params(&params.gait);
        let Some(path) = &self.gait else {
            return Ok(Gait::builtin(&params.gait)?);
        };
        if !path.exists() {
            return Err(UsageError(format!("--gait {}: no such file", path.display())).into());
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let gait = match ext.as_str() {
            "csv" => Gait::read_csv(path, &opts)?,
            "sto" | "mot" => opensim::read(path, &self.sto_mapping()?, &opts)?,
            _ if ext == "mcap" || path.is_dir() => knee_sim::record::gait_bag::read_gait(
                path,
                topics::FLEXION_ANGLE,
                topics::FEMUR_LOAD,
                &opts,
            )?,
            _ => {
                return Err(UsageError(format!(
                    "--gait {}: unknown kind; use a .mcap bag (or rosbag2 folder), a .csv or an OpenSim .sto/.mot",
                    path.display()
                ))
                .into())
            }
        };
        Ok(gait)
    }

    fn sto_mapping(&self) -> anyhow::Result<StoMapping> {
        let mut m = StoMapping::default();
        let Some(spec) = &self.sto_columns else {
            return Ok(m);
        };
        for pair in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let Some((k, v)) = pair.split_once('=') else {
                return Err(
                    UsageError(format!("--sto-columns: `{pair}` is not KEY=COLUMN")).into(),
                );
            };
            let v = v.trim().to_string();
            match k.trim() {
                "time" => m.time = v,
                "flexion" => m.flexion = v,
                "degrees" => {
                    m.in_degrees = Some(match v.as_str() {
                        "yes" | "true" => true,
                        "no" | "false" => false,
                        _ => {
                            return Err(UsageError(format!(
                                "--sto-columns: degrees must be yes or no, got `{v}`"
                            ))
                            .into())
                        }
                    })
                }
                key => {
                    let Some(i) = knee_sim::gait::LOAD_COLUMNS.iter().position(|c| *c == key)
                    else {
                        return Err(UsageError(format!(
                            "--sto-columns: unknown key `{key}`; allowed: time, flexion, fx, fy, fz, mx, my, mz, degrees"
                        ))
                        .into());
                    };
                    m.load[i] = Some(v);
                }
            }
        }
        Ok(m)
    }
}
