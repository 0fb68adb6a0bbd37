//! OpenSim storage files (`.sto`, `.mot`) as gait input.
//!
//! The format: a header block of free lines and `key=value` lines (`version=1`,
//! `nRows=…`, `nColumns=…`, `inDegrees=yes|no`) ending in a line `endheader`; then a
//! line of column labels and rows of numbers, separated by tabs or spaces.
//!
//! The user names the columns ([`StoMapping`]): one for time, one for the flexion
//! angle, and one for each of the six load components (an unmapped component is zero).
//! Units:
//!
//! - time in s;
//! - flexion in degrees when the header says `inDegrees=yes`, radians when `no`
//!   (OpenSim's convention: the flag applies to rotational coordinates only); then
//!   multiplied by [`StoMapping::flexion_scale`] (−1 for models whose knee angle is
//!   negative in flexion, e.g. gait2392's `knee_angle_r`);
//! - forces in N and moments in N·m, never converted: they must already be the load on
//!   the femur in the tibia frame about the femur origin (as `/knee/femur_load` defines it, README topic table),
//!   e.g. exported from the musculoskeletal model with that frame and point.
//!
//! A header without `inDegrees` is an error unless [`StoMapping::in_degrees`] says
//! what the angles are; when the header has the flag, the header wins.
//!
//! Errors name the file line (1-based) as the row and the user's column name.

use std::path::Path;

use super::{csv::field, gait_error, Gait, GaitOptions, GaitSamples, Table, LOAD_COLUMNS};
use crate::error::Result;

/// Which `.sto`/`.mot` columns hold the gait input.
#[derive(Debug, Clone, PartialEq)]
pub struct StoMapping {
    /// Time column. Default `time`.
    pub time: String,
    /// Flexion column. Default `knee_angle_r`.
    pub flexion: String,
    /// Factor applied to the flexion after the degree conversion [-]. Default 1.
    pub flexion_scale: f64,
    /// Columns of `fx fy fz` [N] and `mx my mz` [N·m]; `None` = zero. Default all
    /// `None`.
    pub load: [Option<String>; 6],
    /// Whether angles are in degrees when the header has no `inDegrees`. Default
    /// `None` (such a header is an error).
    pub in_degrees: Option<bool>,
}

impl Default for StoMapping {
    fn default() -> Self {
        StoMapping {
            time: "time".into(),
            flexion: "knee_angle_r".into(),
            flexion_scale: 1.0,
            load: Default::default(),
            in_degrees: None,
        }
    }
}

/// Parse `.sto`/`.mot` text into a gait. `path` is used in errors and the
/// description.
pub fn parse(text: &str, path: &str, mapping: &StoMapping, opts: &GaitOptions) -> Result<Gait> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let mut in_degrees: Option<bool> = None;
    // nRows= / nColumns= of the header, with their rows.
    let mut declared: [Option<(usize, usize)>; 2] = [None; 2];
    let mut end_row = None;
    let mut last_row = 0;
    for (row, line) in lines.by_ref() {
        last_row = row;
        if line.eq_ignore_ascii_case("endheader") {
            end_row = Some(row);
            break;
        }
        if let Some((k, v)) = line.split_once('=') {
            for (slot, key) in ["nrows", "ncolumns"].iter().enumerate() {
                if k.trim().eq_ignore_ascii_case(key) {
                    let n = v.trim().parse::<usize>().map_err(|_| {
                        gait_error(
                            path,
                            row,
                            k.trim(),
                            format!("`{}` is not a count", v.trim()),
                        )
                    })?;
                    declared[slot] = Some((n, row));
                }
            }
            if k.trim().eq_ignore_ascii_case("indegrees") {
                in_degrees = match v.trim().to_ascii_lowercase().as_str() {
                    "yes" => Some(true),
                    "no" => Some(false),
                    other => {
                        return Err(gait_error(
                            path,
                            row,
                            "inDegrees",
                            format!("`{other}` is neither yes nor no"),
                        ))
                    }
                };
            }
        }
    }
    let Some(end_row) = end_row else {
        return Err(gait_error(
            path,
            last_row.max(1),
            "endheader",
            "no `endheader` line: not an OpenSim storage file",
        ));
    };
    let degrees =
        match in_degrees.or(mapping.in_degrees) {
            Some(d) => d,
            None => return Err(gait_error(
                path,
                end_row,
                "inDegrees",
                "the header has no inDegrees=yes|no; say in the mapping whether angles are degrees",
            )),
        };
    let mut lines = lines.filter(|(_, l)| !l.is_empty());
    let Some((label_row, labels)) = lines.next() else {
        return Err(gait_error(
            path,
            end_row + 1,
            &mapping.time,
            "no column labels after endheader",
        ));
    };
    let labels: Vec<&str> = labels.split_whitespace().collect();
    if let Some((n, row)) = declared[1] {
        if n != labels.len() {
            return Err(gait_error(
                path,
                label_row,
                "nColumns",
                format!(
                    "{} column labels, but the header says nColumns={n} (row {row})",
                    labels.len()
                ),
            ));
        }
    }
    let find = |name: &str| -> Result<usize> {
        let hits: Vec<usize> = labels
            .iter()
            .enumerate()
            .filter(|(_, l)| **l == name)
            .map(|(i, _)| i)
            .collect();
        match hits.len() {
            1 => Ok(hits[0]),
            0 => Err(gait_error(
                path,
                label_row,
                name,
                format!("missing column (the file has: {})", labels.join(", ")),
            )),
            k => Err(gait_error(
                path,
                label_row,
                name,
                format!("column appears {k} times"),
            )),
        }
    };
    let i_time = find(&mapping.time)?;
    let i_flex = find(&mapping.flexion)?;
    let mut i_load = [None; 6];
    for (c, name) in mapping.load.iter().enumerate() {
        if let Some(name) = name {
            i_load[c] = Some(find(name)?);
        }
    }
    let mut names: [String; 8] = Default::default();
    names[0] = mapping.time.clone();
    names[1] = mapping.flexion.clone();
    for c in 0..6 {
        names[2 + c] = mapping.load[c]
            .clone()
            .unwrap_or_else(|| format!("{} (unmapped)", LOAD_COLUMNS[c]));
    }
    let to_rad = if degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    let mut samples = GaitSamples::default();
    let mut rows = Vec::new();
    for (row, line) in lines {
        let f: Vec<&str> = line.split_whitespace().collect();
        samples
            .time
            .push(field(path, row, &names[0], f.get(i_time))?);
        samples
            .flexion
            .push(field(path, row, &names[1], f.get(i_flex))? * to_rad * mapping.flexion_scale);
        let mut load = [0.0; 6];
        for c in 0..6 {
            if let Some(i) = i_load[c] {
                load[c] = field(path, row, &names[2 + c], f.get(i))?;
            }
        }
        samples.load.push(load);
        rows.push(row);
    }
    if let Some((n, row)) = declared[0] {
        if n != rows.len() {
            return Err(gait_error(
                path,
                rows.last().copied().unwrap_or(label_row),
                "nRows",
                format!(
                    "{} data rows, but the header says nRows={n} (row {row}): a truncated or \
                     edited file?",
                    rows.len()
                ),
            ));
        }
    }
    let source = format!(
        "OpenSim storage {path} (flexion `{}`{}, {})",
        mapping.flexion,
        if degrees {
            " in degrees"
        } else {
            " in radians"
        },
        if mapping.load.iter().all(Option::is_none) {
            "no load columns".to_string()
        } else {
            format!("loads {}", names[2..].join(", "))
        }
    );
    Table {
        samples,
        rows,
        header_row: label_row,
        names,
        path: path.to_string(),
    }
    .into_gait(opts, source)
}

/// Read a `.sto`/`.mot` file (see [`parse`]).
pub fn read(path: &Path, mapping: &StoMapping, opts: &GaitOptions) -> Result<Gait> {
    let text = super::read_table_text(path)?;
    parse(&text, &path.display().to_string(), mapping, opts)
}
