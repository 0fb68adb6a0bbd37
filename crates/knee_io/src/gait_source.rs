//! The one gait loader: `--gait SOURCE` of `simulate`, `node` and `gait`, and a study's
//! `gait:` — the built-in profile, a CSV, an OpenSim `.sto`/`.mot`, or a gait bag
//! (`.mcap` / rosbag2 folder).
//!
//! * CSV (README, gait CSV): header row, columns `time` [s], `flexion` [rad], `fx fy fz` [N],
//!   `mx my mz` [N·m] ([`Gait::read_csv`]).
//! * OpenSim `.sto`/`.mot`: the columns a [`StoMapping`] names
//!   ([`knee_core::gait::opensim`]).
//! * Bag: `std_msgs/msg/Float64` flexion [rad] and `geometry_msgs/msg/WrenchStamped`
//!   load [N, N·m, frame `tibia`] on the input topics, or, when a bag has no such
//!   topic, on its only topic of that type (a bag recorded under another namespace); see
//!   [`gait_topics`].

use std::path::{Path, PathBuf};

use knee_core::gait::opensim::{self, StoMapping};
use knee_core::gait::{Gait, GaitOptions, GaitParams, LOAD_COLUMNS};

use crate::error::{Error, Result};
use crate::msgs::geometry_msgs::WrenchStamped;
use crate::msgs::std_msgs::Float64;
use crate::msgs::{split_type_name, RosMessage};
use crate::record::{self, gait_bag};
use crate::topics;

/// Where a gait comes from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GaitSource {
    /// The file; `None` is the built-in synthetic level-walking profile
    /// (`gait.body_weight`, `gait.cycle_duration`).
    pub path: Option<PathBuf>,
    /// Columns of an OpenSim `.sto`/`.mot`.
    pub sto: StoMapping,
}

/// The kinds of gait file, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitKind {
    /// `.csv`.
    Csv,
    /// `.sto` or `.mot`.
    OpenSim,
    /// `.mcap` or a rosbag2 folder.
    Bag,
}

impl GaitKind {
    /// The kind of `path`, or an error naming the kinds allowed.
    pub fn of(path: &Path) -> Result<GaitKind> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "csv" => Ok(GaitKind::Csv),
            "sto" | "mot" => Ok(GaitKind::OpenSim),
            "mcap" => Ok(GaitKind::Bag),
            _ if path.is_dir() => Ok(GaitKind::Bag),
            _ => Err(Error::GaitFile {
                path: path.to_path_buf(),
                message: "unknown kind; use a .mcap bag (or rosbag2 folder), a .csv or an OpenSim .sto/.mot".into(),
            }),
        }
    }
}

impl GaitSource {
    /// The built-in profile.
    pub fn builtin() -> GaitSource {
        GaitSource::default()
    }

    /// A file with the default `.sto` columns.
    pub fn file(path: impl Into<PathBuf>) -> GaitSource {
        GaitSource {
            path: Some(path.into()),
            sto: StoMapping::default(),
        }
    }

    /// Load the gait, a bag's inputs from the default topics ([`topics::FLEXION_ANGLE`],
    /// [`topics::FEMUR_LOAD`]).
    pub fn load(&self, params: &GaitParams) -> Result<Gait> {
        self.load_from_topics(params, topics::FLEXION_ANGLE.name, topics::FEMUR_LOAD.name)
    }

    /// Load the gait, a bag's inputs from `flexion_topic` and `load_topic` (the node's
    /// remapped input names), see [`gait_topics`].
    pub fn load_from_topics(
        &self,
        params: &GaitParams,
        flexion_topic: &str,
        load_topic: &str,
    ) -> Result<Gait> {
        match &self.path {
            None => Ok(Gait::builtin(params)?),
            Some(path) => read_file(
                path,
                &self.sto,
                &GaitOptions::from_params(params),
                flexion_topic,
                load_topic,
            ),
        }
    }
}

/// Read a gait file of any kind ([`GaitKind::of`]) with the options `opts`; a `.sto`'s
/// columns are `sto`'s, a bag's inputs are on `flexion_topic` and `load_topic` (see
/// [`gait_topics`]).
pub fn read_file(
    path: &Path,
    sto: &StoMapping,
    opts: &GaitOptions,
    flexion_topic: &str,
    load_topic: &str,
) -> Result<Gait> {
    if !path.exists() {
        return Err(Error::GaitFile {
            path: path.to_path_buf(),
            message: "no such file".into(),
        });
    }
    Ok(match GaitKind::of(path)? {
        GaitKind::Csv => Gait::read_csv(path, opts)?,
        GaitKind::OpenSim => opensim::read(path, sto, opts)?,
        GaitKind::Bag => {
            let (flexion, load) = gait_topics(path, flexion_topic, load_topic)?;
            gait_bag::read_gait(path, &flexion, &load, opts)?
        }
    })
}

/// The topics of a bag to read the gait inputs from: `flexion_topic` when the bag has
/// it as `std_msgs/msg/Float64`, otherwise the bag's only Float64 topic if it has
/// exactly one (else `flexion_topic`, which [`gait_bag::read_gait`] then reports as
/// empty); likewise `load_topic` with `geometry_msgs/msg/WrenchStamped`.
pub fn gait_topics(path: &Path, flexion_topic: &str, load_topic: &str) -> Result<(String, String)> {
    let topics = record::info(path)?.topics;
    let pick = |wanted: &str, package: &str, name: &str| -> String {
        let of_type: Vec<&str> = topics
            .iter()
            .filter(|t| split_type_name(&t.type_name) == Some((package, name)))
            .map(|t| t.name.as_str())
            .collect();
        match of_type.as_slice() {
            _ if of_type.contains(&wanted) => wanted.to_string(),
            [only] => only.to_string(),
            _ => wanted.to_string(),
        }
    };
    Ok((
        pick(flexion_topic, Float64::PACKAGE, Float64::NAME),
        pick(load_topic, WrenchStamped::PACKAGE, WrenchStamped::NAME),
    ))
}

/// Parse the columns of an OpenSim `.sto`/`.mot` given as `KEY=COLUMN` pairs separated
/// by commas; keys: `time`, `flexion`, `fx fy fz mx my mz` (unnamed load components
/// are zero), `degrees=yes|no` when the header has no `inDegrees`. Example:
/// `flexion=knee_angle_r,fy=knee_r_on_femur_fy`. The error says what is wrong.
pub fn parse_sto_columns(spec: &str) -> std::result::Result<StoMapping, String> {
    let mut m = StoMapping::default();
    for pair in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let Some((k, v)) = pair.split_once('=') else {
            return Err(format!("`{pair}` is not KEY=COLUMN"));
        };
        let v = v.trim().to_string();
        match k.trim() {
            "time" => m.time = v,
            "flexion" => m.flexion = v,
            "degrees" => {
                m.in_degrees = Some(match v.as_str() {
                    "yes" | "true" => true,
                    "no" | "false" => false,
                    _ => return Err(format!("degrees must be yes or no, got `{v}`")),
                })
            }
            key => {
                let Some(i) = LOAD_COLUMNS.iter().position(|c| *c == key) else {
                    return Err(format!(
                        "unknown key `{key}`; allowed: time, flexion, fx, fy, fz, mx, my, mz, degrees"
                    ));
                };
                m.load[i] = Some(v);
            }
        }
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_by_extension() {
        assert_eq!(GaitKind::of(Path::new("a.CSV")).unwrap(), GaitKind::Csv);
        assert_eq!(GaitKind::of(Path::new("a.mot")).unwrap(), GaitKind::OpenSim);
        assert_eq!(GaitKind::of(Path::new("a.mcap")).unwrap(), GaitKind::Bag);
        let e = GaitKind::of(Path::new("a.txt")).unwrap_err().to_string();
        assert!(e.contains(".csv") && e.contains(".sto"), "{e}");
    }

    #[test]
    fn sto_columns_parse_and_refuse() {
        let m =
            parse_sto_columns("flexion=knee_angle_r, fy=knee_r_on_femur_fy,degrees=no").unwrap();
        assert_eq!(m.flexion, "knee_angle_r");
        assert_eq!(m.load[1].as_deref(), Some("knee_r_on_femur_fy"));
        assert_eq!(m.in_degrees, Some(false));
        assert!(parse_sto_columns("flexion")
            .unwrap_err()
            .contains("KEY=COLUMN"));
        assert!(parse_sto_columns("fq=x").unwrap_err().contains("allowed"));
        assert!(parse_sto_columns("degrees=maybe").is_err());
    }
}
