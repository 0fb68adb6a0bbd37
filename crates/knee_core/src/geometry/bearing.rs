//! The tibial bearing surface and its node grid (paper §5.3, docs/conventions.md §3).
//!
//! The insert's articular surface is sampled by vertical rays (the first upward-facing
//! facet hit from above), a bicubic B-spline height field `Y(X, Z)` is fitted to the
//! samples of each compartment by least squares, and the slave nodes are placed on a
//! uniform grid of spacing `h` on the XZ plane wherever the insert's top surface exists.
//! Each node carries (global frame, SI):
//! - its position on the B-spline surface and the surface's upward unit normal
//!   `n = (−Y_X, 1, −Y_Z)/‖·‖` — or, where the fit misses the mesh by more than
//!   `fit_tolerance` (5 µm by default: the rims and the eminence's flanks, which a
//!   least-squares spline with 1 mm knots rounds off by up to ~0.1 mm on the GC6
//!   insert), on the mesh itself, with the hit facet's normal;
//! - its area `dA = h²·√(1 + Y_X² + Y_Z²) = h²/n_Y` (the surface area over its `h × h`
//!   cell);
//! - the insert thickness `Ξ = Y − Y_base` under it (height above the insert base; the
//!   global frame's origin is on the underside, so `Y_base = 0`);
//! - its compartment: medial or lateral.

use nalgebra::{Point3, Vector3};
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;

use super::bspline::{BSplineSurface, FitResidual};
use super::mesh::Mesh;
use crate::anatomy::Condyle;
use crate::error::{Error, Result};

/// One slave node of the tibial grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingNode {
    /// Position on the bearing surface, global frame [m].
    pub position: Point3<f64>,
    /// Upward unit normal of the bearing surface.
    pub normal: Vector3<f64>,
    /// Surface area the node stands for [m²].
    pub area: f64,
    /// Insert thickness under the node, Ξ [m].
    pub thickness: f64,
    /// Compartment.
    pub condyle: Condyle,
    /// Grid indices: X = (i + ½)·h + x_origin, Z = (j + ½)·h + z_origin.
    pub ij: (i32, i32),
}

/// The node grid of the tibial bearing surface.
#[derive(Debug, Clone)]
pub struct BearingGrid {
    /// Projected grid spacing h on the XZ plane [m].
    pub spacing: f64,
    /// Nodes, all medial ones first, each compartment in (i, j) order.
    pub nodes: Vec<BearingNode>,
    /// Number of medial nodes (`nodes[..n_medial]` are medial).
    pub n_medial: usize,
    /// The fitted surface of each compartment (medial, lateral).
    pub surfaces: [BSplineSurface; 2],
    /// Fit residual of each compartment against the mesh samples (medial, lateral).
    pub fit: [FitResidual; 2],
    /// Largest |B-spline − mesh| over the nodes placed on the B-spline [m] (at most
    /// [`BearingOptions::fit_tolerance`]).
    pub node_residual_max: f64,
    /// Nodes of each compartment (medial, lateral) placed on the mesh because the fit
    /// missed it there by more than the tolerance.
    pub nodes_on_mesh: [usize; 2],
    /// Z of the plane separating the compartments [m].
    pub z_split: f64,
}

/// Options of [`BearingGrid::build`].
#[derive(Debug, Clone, Copy)]
pub struct BearingOptions {
    /// Grid spacing h [m].
    pub spacing: f64,
    /// B-spline knot spacing [m].
    pub knot_spacing: f64,
    /// `true` if the medial compartment is on the +Z side.
    pub medial_positive_z: bool,
    /// Y of the insert base [m] (Ξ = Y − base).
    pub base_y: f64,
    /// Smallest upward normal component of a facet counted as bearing surface.
    pub min_normal_y: f64,
    /// Largest |B-spline − mesh| at a node that keeps the node on the B-spline [m];
    /// beyond it the node is placed on the mesh (its height and facet normal).
    pub fit_tolerance: f64,
}

fn geo(message: String) -> Error {
    Error::Geometry {
        path: "insert".into(),
        message,
    }
}

/// First facet hit by a downward ray at (x, z): its height and unit normal.
fn cast_down(tm: &TriMesh, top: f64, x: f64, z: f64) -> Option<(f64, Vector3<f64>)> {
    let ray = Ray::new(
        parry3d_f64::na::Point3::new(x, top, z),
        parry3d_f64::na::Vector3::new(0.0, -1.0, 0.0),
    );
    let hit = tm.cast_local_ray_and_get_normal(&ray, f64::MAX, false)?;
    let tri = match hit.feature {
        parry3d_f64::shape::FeatureId::Face(f) => f as usize % tm.indices().len(),
        _ => return None,
    };
    let t = tm.triangle(tri as u32);
    let n = (t.b - t.a).cross(&(t.c - t.a));
    let n = n / n.norm();
    Some((top - hit.time_of_impact, Vector3::new(n.x, n.y, n.z)))
}

impl BearingGrid {
    /// Build the grid on the insert mesh (global frame, outward winding).
    pub fn build(insert: &Mesh, opt: &BearingOptions) -> Result<BearingGrid> {
        let h = opt.spacing;
        if !(h > 0.0 && opt.knot_spacing > 0.0) {
            return Err(geo(format!(
                "grid spacing {h} and knot spacing {} must be positive",
                opt.knot_spacing
            )));
        }
        let tm = insert
            .to_parry()
            .ok_or_else(|| geo("the insert mesh has no facets".into()))?;
        let b = insert
            .bounds()
            .ok_or_else(|| geo("the insert mesh is empty".into()))?;
        let top = b.max.y + 0.01;
        let z_split = 0.5 * (b.min.z + b.max.z);
        // 1. samples for the fit
        let ds = (0.25 * opt.knot_spacing).min(5e-4);
        let nsx = ((b.max.x - b.min.x) / ds).ceil() as usize + 1;
        let nsz = ((b.max.z - b.min.z) / ds).ceil() as usize + 1;
        let mut samples: [Vec<[f64; 3]>; 2] = [Vec::new(), Vec::new()];
        let side = |z: f64| -> usize {
            let pos = z >= z_split;
            if pos == opt.medial_positive_z {
                0
            } else {
                1
            }
        };
        for i in 0..nsx {
            for k in 0..nsz {
                let x = b.min.x + i as f64 * ds;
                let z = b.min.z + k as f64 * ds;
                if let Some((y, n)) = cast_down(&tm, top, x, z) {
                    if n.y >= opt.min_normal_y {
                        samples[side(z)].push([x, z, y]);
                    }
                }
            }
        }
        let mut fits = Vec::new();
        for (c, s) in samples.iter().enumerate() {
            if s.len() < 64 {
                return Err(geo(format!(
                    "the {} compartment has only {} points of upward-facing surface; is the insert in the global frame (Y superior)?",
                    if c == 0 { "medial" } else { "lateral" },
                    s.len()
                )));
            }
            let (mut xl, mut xh, mut zl, mut zh) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for p in s {
                xl = xl.min(p[0]);
                xh = xh.max(p[0]);
                zl = zl.min(p[1]);
                zh = zh.max(p[1]);
            }
            let m = opt.knot_spacing;
            fits.push(BSplineSurface::fit(
                s,
                (xl - m, xh + m),
                (zl - m, zh + m),
                opt.knot_spacing,
                1e-4,
            )?);
        }
        let (s1, f1) = fits.pop().unwrap();
        let (s0, f0) = fits.pop().unwrap();
        let surfaces = [s0, s1];
        // 2. nodes
        let i0 = (b.min.x / h).floor() as i32 - 1;
        let i1 = (b.max.x / h).ceil() as i32 + 1;
        let j0 = (b.min.z / h).floor() as i32 - 1;
        let j1 = (b.max.z / h).ceil() as i32 + 1;
        let mut lists: [Vec<BearingNode>; 2] = [Vec::new(), Vec::new()];
        let mut res_max: f64 = 0.0;
        let mut on_mesh = [0usize; 2];
        for i in i0..i1 {
            for j in j0..j1 {
                let x = (i as f64 + 0.5) * h;
                let z = (j as f64 + 0.5) * h;
                let Some((ymesh, nmesh)) = cast_down(&tm, top, x, z) else {
                    continue;
                };
                if nmesh.y < opt.min_normal_y {
                    continue;
                }
                let c = side(z);
                let (ys, yx, yz) = surfaces[c].eval(x, z);
                let miss = (ys - ymesh).abs();
                // where the fit misses the mesh by more than its tolerance (rims, the
                // eminence's flanks), the node stands on the mesh, with the facet's normal
                let (y, normal, g) = if miss.is_finite() && miss <= opt.fit_tolerance {
                    res_max = res_max.max(miss);
                    let g = (1.0 + yx * yx + yz * yz).sqrt();
                    (ys, Vector3::new(-yx, 1.0, -yz) / g, g)
                } else {
                    on_mesh[c] += 1;
                    (ymesh, nmesh, 1.0 / nmesh.y)
                };
                let thickness = y - opt.base_y;
                if thickness.is_nan() || thickness <= 0.0 {
                    let where_ = if thickness.is_nan() {
                        "has no height (the fit is not a number there)".to_string()
                    } else if thickness == 0.0 {
                        "lies on the insert base".to_string()
                    } else {
                        format!("lies {:.3e} m below the insert base", -thickness)
                    };
                    return Err(geo(format!(
                        "the bearing surface at X = {x:.4} m, Z = {z:.4} m {where_} (Y = {}); the insert must sit on the global XZ plane, above it",
                        opt.base_y
                    )));
                }
                lists[c].push(BearingNode {
                    position: Point3::new(x, y, z),
                    normal,
                    area: h * h * g,
                    thickness,
                    condyle: if c == 0 {
                        Condyle::Medial
                    } else {
                        Condyle::Lateral
                    },
                    ij: (i, j),
                });
            }
        }
        let n_medial = lists[0].len();
        let [mut med, lat] = lists;
        med.extend(lat);
        if med.is_empty() {
            return Err(geo("no grid node falls on the insert's top surface".into()));
        }
        Ok(BearingGrid {
            spacing: h,
            nodes: med,
            n_medial,
            surfaces,
            fit: [f0, f1],
            node_residual_max: res_max,
            nodes_on_mesh: on_mesh,
            z_split,
        })
    }

    /// A flat foundation for tests and checks: nodes on `Y = thickness` over
    /// `[x_lo, x_hi) × [z_lo, z_hi)` (cell centres), normal +Y, all in one compartment
    /// (`Medial`), base at Y = 0.
    pub fn flat(
        h: f64,
        (x_lo, x_hi): (f64, f64),
        (z_lo, z_hi): (f64, f64),
        thickness: f64,
    ) -> BearingGrid {
        let mut nodes = Vec::new();
        let i0 = (x_lo / h).floor() as i32;
        let i1 = (x_hi / h).ceil() as i32;
        let j0 = (z_lo / h).floor() as i32;
        let j1 = (z_hi / h).ceil() as i32;
        for i in i0..i1 {
            for j in j0..j1 {
                let (x, z) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
                if x < x_lo || x >= x_hi || z < z_lo || z >= z_hi {
                    continue;
                }
                nodes.push(BearingNode {
                    position: Point3::new(x, thickness, z),
                    normal: Vector3::y(),
                    area: h * h,
                    thickness,
                    condyle: Condyle::Medial,
                    ij: (i, j),
                });
            }
        }
        let n = nodes.len();
        let surf = BSplineSurface::constant((x_lo, x_hi), (z_lo, z_hi), thickness);
        BearingGrid {
            spacing: h,
            nodes,
            n_medial: n,
            surfaces: [surf.clone(), surf],
            fit: [FitResidual::default(); 2],
            node_residual_max: 0.0,
            nodes_on_mesh: [0, 0],
            z_split: f64::INFINITY,
        }
    }

    /// Total node area [m²].
    pub fn total_area(&self) -> f64 {
        self.nodes.iter().map(|n| n.area).sum()
    }

    /// Nodes of one compartment.
    pub fn condyle_nodes(&self, c: Condyle) -> &[BearingNode] {
        match c {
            Condyle::Medial => &self.nodes[..self.n_medial],
            Condyle::Lateral => &self.nodes[self.n_medial..],
        }
    }
}

impl BearingGrid {
    /// The grid of an insert worn (and crept) by `depth[i]` [m] at node `i` (grid order,
    /// ≥ 0), measured along the bearing surface's normal: what the contact sees after
    /// that much of the bearing surface has been removed (wear-driven geometry update,
    /// docs/wear_evolution.md).
    ///
    /// Nodes stay on their grid columns (X, Z) and drop by the height the removal takes
    /// there, `ΔY = d/n_Y` (a layer of normal thickness d on a surface of upward normal
    /// n); the thickness the foundation uses drops by the same amount, `Ξ' = Ξ − ΔY`. The
    /// worn surface's slopes come from the worn heights by central differences between
    /// grid neighbours of the same compartment (one-sided at its edge),
    /// `Y'_X = Y_X − ∂ΔY/∂X` with `Y_X = −n_X/n_Y` the node's original slope, and give the
    /// new normal `(−Y'_X, 1, −Y'_Z)/g'` and area `h²·g'`, `g' = √(1 + Y'_X² + Y'_Z²)`.
    /// A zero depth everywhere gives the grid unchanged.
    ///
    /// Errors: a depth list of the wrong length, a negative or non-finite depth, or a
    /// node worn through (Ξ' ≤ 0).
    pub fn worn(&self, depth: &[f64]) -> Result<BearingGrid> {
        if depth.len() != self.nodes.len() {
            return Err(geo(format!(
                "the wear depth map has {} values for {} grid nodes",
                depth.len(),
                self.nodes.len()
            )));
        }
        if let Some((i, d)) = depth
            .iter()
            .enumerate()
            .find(|(_, d)| !(d.is_finite() && **d >= 0.0))
        {
            let n = &self.nodes[i];
            return Err(geo(format!(
                "the wear depth at X = {:.4} m, Z = {:.4} m is {d}; depths must be finite and ≥ 0",
                n.position.x, n.position.z
            )));
        }
        let drop: Vec<f64> = self
            .nodes
            .iter()
            .zip(depth)
            .map(|(n, d)| d / n.normal.y)
            .collect();
        let index: std::collections::HashMap<((i32, i32), Condyle), usize> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(k, n)| ((n.ij, n.condyle), k))
            .collect();
        let h = self.spacing;
        // ∂ΔY along one grid axis at node k: central, one-sided at an edge, 0 if alone
        let slope = |k: usize, di: i32, dj: i32| -> f64 {
            let n = &self.nodes[k];
            let at = |s: i32| index.get(&((n.ij.0 + s * di, n.ij.1 + s * dj), n.condyle));
            match (at(1), at(-1)) {
                (Some(&a), Some(&b)) => (drop[a] - drop[b]) / (2.0 * h),
                (Some(&a), None) => (drop[a] - drop[k]) / h,
                (None, Some(&b)) => (drop[k] - drop[b]) / h,
                (None, None) => 0.0,
            }
        };
        let mut nodes = self.nodes.clone();
        for (k, node) in nodes.iter_mut().enumerate() {
            if drop[k] == 0.0 && slope(k, 1, 0) == 0.0 && slope(k, 0, 1) == 0.0 {
                continue;
            }
            let thickness = node.thickness - drop[k];
            if thickness.is_nan() || thickness <= 0.0 {
                return Err(geo(format!(
                    "the insert is worn through at X = {:.4} m, Z = {:.4} m: {:.3} mm removed from {:.3} mm",
                    node.position.x,
                    node.position.z,
                    drop[k] * 1e3,
                    node.thickness * 1e3
                )));
            }
            let n0 = node.normal;
            let yx = -n0.x / n0.y - slope(k, 1, 0);
            let yz = -n0.z / n0.y - slope(k, 0, 1);
            let g = (1.0 + yx * yx + yz * yz).sqrt();
            node.position.y -= drop[k];
            node.thickness = thickness;
            node.normal = Vector3::new(-yx, 1.0, -yz) / g;
            node.area = h * h * g;
        }
        Ok(BearingGrid {
            nodes,
            ..self.clone()
        })
    }
}
