//! Depth maps of a worn insert: how much of the bearing surface wear and creep have
//! removed, node by node (`geometry.insert_wear_map`, written by `knee_sim evolve`).
//!
//! # File
//! CSV, SI units, one row per grid node with a non-zero depth (nodes not listed have
//! none); `#` lines are comments:
//!
//! ```text
//! x_m,z_m,depth_m
//! 0.0002,-0.0218,1.234e-5
//! ```
//!
//! `x_m`, `z_m` are the node's grid column on the insert (global frame: X anterior,
//! Z medial–lateral) [m], `depth_m` the depth removed along the surface normal [m].
//!
//! # Sampling on a grid
//! [`DepthMap::at_nodes`] gives each node of a grid its depth by bilinear interpolation
//! between the map's cells (spacing: the smallest gap between the listed X or Z
//! columns; unlisted cells count as 0). On the grid the map was written from (the same
//! `contact.mesh_size`) this returns the written values exactly; on another spacing it
//! resamples (exact for a depth linear in X and Z).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use super::BearingGrid;
use crate::error::{Error, Result};

/// Header of the CSV columns.
pub const HEADER: &str = "x_m,z_m,depth_m";

/// A depth map: (X, Z, depth) per node [m].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DepthMap {
    /// (X, Z, depth) [m], depth ≥ 0.
    pub points: Vec<[f64; 3]>,
}

fn bad(path: &Path, message: String) -> Error {
    Error::Geometry {
        path: path.display().to_string(),
        message,
    }
}

impl DepthMap {
    /// The map of `depth[i]` [m] at the nodes of `grid` (grid order); zero depths are
    /// left out.
    pub fn from_grid(grid: &BearingGrid, depth: &[f64]) -> DepthMap {
        let h = grid.spacing;
        Self::from_columns(
            grid.nodes
                .iter()
                .map(|n| [(n.ij.0 as f64 + 0.5) * h, (n.ij.1 as f64 + 0.5) * h]),
            depth,
        )
    }

    /// The map of `depth[i]` [m] at the grid columns (X, Z) [m] `columns` gives, in the
    /// same order (a worn grid keeps its nodes' X and Z); zero depths are left out.
    pub fn from_columns(columns: impl Iterator<Item = [f64; 2]>, depth: &[f64]) -> DepthMap {
        let points = columns
            .zip(depth)
            .filter(|(_, d)| **d > 0.0)
            .map(|(c, d)| [c[0], c[1], *d])
            .collect();
        DepthMap { points }
    }

    /// The CSV text (see the module docs), with `comment` lines first.
    pub fn to_csv(&self, comment: &[String]) -> String {
        let mut s = String::new();
        for c in comment {
            let _ = writeln!(s, "# {c}");
        }
        let _ = writeln!(s, "{HEADER}");
        for p in &self.points {
            let _ = writeln!(s, "{:e},{:e},{:e}", p[0], p[1], p[2]);
        }
        s
    }

    /// Write the CSV to `path`.
    pub fn write(&self, path: &Path, comment: &[String]) -> Result<()> {
        std::fs::write(path, self.to_csv(comment)).map_err(|e| Error::io(path, e))
    }

    /// Parse the CSV text of `path` (for messages).
    pub fn parse(text: &str, path: &Path) -> Result<DepthMap> {
        let mut rows = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        match rows.next() {
            Some((_, h)) if h.trim().replace(' ', "") == HEADER => {}
            Some((i, h)) => {
                return Err(bad(
                    path,
                    format!(
                    "line {}: the header is `{}`; a depth map's columns are `{HEADER}` (SI units)",
                    i + 1,
                    h.trim()
                ),
                ))
            }
            None => return Err(bad(path, format!("empty; expected the header `{HEADER}`"))),
        }
        let mut points = Vec::new();
        for (i, line) in rows {
            let cols: Vec<&str> = line.split(',').map(str::trim).collect();
            if cols.len() != 3 {
                return Err(bad(
                    path,
                    format!(
                        "line {}: {} columns, expected 3 ({HEADER})",
                        i + 1,
                        cols.len()
                    ),
                ));
            }
            let mut v = [0.0; 3];
            for (k, c) in cols.iter().enumerate() {
                v[k] = c
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        bad(
                            path,
                            format!("line {}: `{c}` is not a finite number", i + 1),
                        )
                    })?;
            }
            if v[2] < 0.0 {
                return Err(bad(
                    path,
                    format!(
                        "line {}: depth {} m is negative; a depth map holds material removed (≥ 0)",
                        i + 1,
                        v[2]
                    ),
                ));
            }
            if v[0].abs() > 1.0 || v[1].abs() > 1.0 || v[2] > 0.1 {
                return Err(bad(
                    path,
                    format!(
                        "line {}: ({}, {}, {}) is not a depth map row in metres (|X|, |Z| ≤ 1 m, depth ≤ 0.1 m)",
                        i + 1,
                        v[0],
                        v[1],
                        v[2]
                    ),
                ));
            }
            points.push(v);
        }
        Ok(DepthMap { points })
    }

    /// Read a depth map file (at most [`crate::limits::GAIT_TABLE`] bytes).
    pub fn read(path: &Path) -> Result<DepthMap> {
        let text = crate::limits::GAIT_TABLE.read_text(path)?;
        Self::parse(&text, path)
    }

    /// The map's cell spacing: the smallest gap between distinct X or Z columns; `None`
    /// with fewer than two distinct columns on both axes.
    fn spacing(&self) -> Option<f64> {
        let mut best: Option<f64> = None;
        for axis in [0, 1] {
            let mut v: Vec<f64> = self.points.iter().map(|p| p[axis]).collect();
            v.sort_by(f64::total_cmp);
            for w in v.windows(2) {
                let d = w[1] - w[0];
                // columns closer than 1 µm are the same column written with rounding
                if d > 1e-6 {
                    best = Some(best.map_or(d, |b: f64| b.min(d)));
                }
            }
        }
        best
    }

    /// The depth at every node of `grid` [m] (grid order; see the module docs).
    pub fn at_nodes(&self, grid: &BearingGrid) -> Vec<f64> {
        if self.points.is_empty() {
            return vec![0.0; grid.nodes.len()];
        }
        let h = self.spacing().unwrap_or(grid.spacing);
        let cell = |x: f64| (x / h - 0.5).round() as i64;
        let cells: HashMap<(i64, i64), f64> = self
            .points
            .iter()
            .map(|p| ((cell(p[0]), cell(p[1])), p[2]))
            .collect();
        let get = |i: i64, j: i64| cells.get(&(i, j)).copied().unwrap_or(0.0);
        grid.nodes
            .iter()
            .map(|n| {
                let fx = n.position.x / h - 0.5;
                let fz = n.position.z / h - 0.5;
                let (i0, j0) = (fx.floor(), fz.floor());
                let (tx, tz) = (fx - i0, fz - j0);
                let (i0, j0) = (i0 as i64, j0 as i64);
                // on a cell centre (to rounding) take the cell itself
                let snap = |t: f64| !(1e-9..=1.0 - 1e-9).contains(&t);
                if snap(tx) && snap(tz) {
                    return get(cell(n.position.x), cell(n.position.z));
                }
                (1.0 - tx) * (1.0 - tz) * get(i0, j0)
                    + tx * (1.0 - tz) * get(i0 + 1, j0)
                    + (1.0 - tx) * tz * get(i0, j0 + 1)
                    + tx * tz * get(i0 + 1, j0 + 1)
            })
            .collect()
    }
}
