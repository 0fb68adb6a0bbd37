//! The femoral (master) surface as a signed-distance function in the femur frame: the
//! exact triangle-mesh distance (parry3d, the reference and the fallback of the height
//! maps) and analytic shapes for validation.
//!
//! Sign convention (eq. 24): `D > 0` outside the femoral component (no contact),
//! `D ≤ 0` on or inside it (contact). The normal returned with `D` is the femoral
//! surface's outward unit normal at the closest point, so the closest point is
//! `p − D·n` and `∇D = n`.

use nalgebra::{Point3, Vector3};
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::TriMesh;
use parry3d_f64::shape::TrianglePointLocation;

use crate::geometry::{Bounds, Mesh};

/// A femoral surface as a signed distance in the femur frame.
pub trait FemurSurface: Send + Sync {
    /// Signed distance `D` [m] from `p` (femur frame) to the surface and the outward unit
    /// normal at the closest point (femur frame). `None` if `D > max_dist`; points
    /// deeper than `max_dist` inside may also give `None`, so callers pass a `max_dist`
    /// larger than any possible penetration.
    fn signed_distance(&self, p: &Point3<f64>, max_dist: f64) -> Option<(f64, Vector3<f64>)>;

    /// A cheap lower bound of `|D|` at `p` [m] (0 if unknown), for culling; it may stop
    /// improving the bound once it exceeds `want`.
    fn distance_lower_bound(&self, _p: &Point3<f64>, _want: f64) -> f64 {
        0.0
    }

    /// A cheap lower bound of `D` at `p` that also proves p outside [m]: a value > 0
    /// means p lies outside the femur, at least that far from its surface; 0 if unknown.
    fn outside_lower_bound(&self, _p: &Point3<f64>) -> f64 {
        0.0
    }

    /// Bounding box of the surface, femur frame.
    fn bounds(&self) -> Bounds;

    /// The lowest surface point's y above (x, z) of the femur frame [m] (the lower
    /// envelope seen from below), if the surface is there.
    fn lower_envelope(&self, x: f64, z: f64) -> Option<f64>;
}

/// The exact distance to a triangle mesh (parry3d `TriMesh` with oriented pseudo-normals
/// and merged vertices; `project_local_point_and_get_location`). A coarse grid of
/// distance lower bounds culls points far from the mesh without a BVH query.
///
/// **Open boundaries.** Where a mesh is cut (an articular "contact" surface stops at its
/// rims and at the intercondylar notch) the Euclidean distance to a boundary edge or
/// vertex flips sign at constant magnitude as a point passes below the edge: the signed
/// distance would jump by 2|D|, which no motion bound can follow. A point whose closest
/// feature is a boundary edge or vertex therefore gets the signed distance to the plane
/// of the facet the query found, which continues the surface beyond its cut and is
/// continuous across the edge's Voronoi boundary.
pub struct MeshSurface {
    mesh: TriMesh,
    bounds: Bounds,
    lb: LowerBoundGrid,
    /// Per triangle: bits 0–2 the edges AB, BC, AC, bits 3–5 the vertices A, B, C that lie
    /// on an open boundary (parry's feature order).
    open: Vec<u8>,
}

impl MeshSurface {
    /// From an outward-wound mesh in the femur frame [m]; `None` if it has no facets.
    pub fn new(mesh: &Mesh) -> Option<MeshSurface> {
        let tm = mesh.to_parry()?;
        let bounds = mesh.bounds()?;
        let lb = LowerBoundGrid::build(&tm, &bounds, 0.002, 0.005);
        let open = open_features(tm.indices(), tm.vertices().len());
        Some(MeshSurface {
            mesh: tm,
            bounds,
            lb,
            open,
        })
    }

    /// The parry mesh.
    pub fn trimesh(&self) -> &TriMesh {
        &self.mesh
    }
}

/// The open-boundary bits of every triangle (see [`MeshSurface`]).
fn open_features(indices: &[[u32; 3]], n_vertices: usize) -> Vec<u8> {
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut uses: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
    for t in indices {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[0], t[2])] {
            *uses.entry(key(a, b)).or_default() += 1;
        }
    }
    let mut vertex_open = vec![false; n_vertices];
    for (&(a, b), &n) in &uses {
        if n == 1 {
            vertex_open[a as usize] = true;
            vertex_open[b as usize] = true;
        }
    }
    indices
        .iter()
        .map(|t| {
            let mut bits = 0u8;
            for (e, (a, b)) in [(t[0], t[1]), (t[1], t[2]), (t[0], t[2])]
                .into_iter()
                .enumerate()
            {
                if uses[&key(a, b)] == 1 {
                    bits |= 1 << e;
                }
            }
            for (k, v) in t.iter().enumerate() {
                if vertex_open[*v as usize] {
                    bits |= 1 << (3 + k);
                }
            }
            bits
        })
        .collect()
}

fn na_p(p: &Point3<f64>) -> parry3d_f64::na::Point3<f64> {
    parry3d_f64::na::Point3::new(p.x, p.y, p.z)
}

impl FemurSurface for MeshSurface {
    fn signed_distance(&self, p: &Point3<f64>, max_dist: f64) -> Option<(f64, Vector3<f64>)> {
        let q = na_p(p);
        let (proj, (tri, loc)) = self
            .mesh
            .project_local_point_and_get_location_with_max_dist(&q, false, max_dist.abs())?;
        let bits = self.open[tri as usize];
        let on_open = match loc {
            TrianglePointLocation::OnEdge(e, _) => bits & (1 << e) != 0,
            TrianglePointLocation::OnVertex(v) => bits & (1 << (3 + v)) != 0,
            _ => false,
        };
        if on_open {
            // beyond the cut: the distance to the facet's plane (see the type's docs)
            let t = self.mesh.triangle(tri);
            let sn = (t.b - t.a).cross(&(t.c - t.a));
            let nn = sn / sn.norm();
            let d = (q - t.a).dot(&nn);
            if d > max_dist {
                return None;
            }
            return Some((d, Vector3::new(nn.x, nn.y, nn.z)));
        }
        let diff = q - proj.point;
        let dist = diff.norm();
        let d = if proj.is_inside { -dist } else { dist };
        let n = if dist > 1e-12 {
            let v = diff / d;
            Vector3::new(v.x, v.y, v.z)
        } else {
            let t = self.mesh.triangle(tri);
            let sn = (t.b - t.a).cross(&(t.c - t.a));
            let v = sn / sn.norm();
            Vector3::new(v.x, v.y, v.z)
        };
        Some((d, n))
    }

    fn distance_lower_bound(&self, p: &Point3<f64>, want: f64) -> f64 {
        self.lb.lower_bound(p, want)
    }

    fn outside_lower_bound(&self, p: &Point3<f64>) -> f64 {
        self.lb.outside_bound(p)
    }

    fn bounds(&self) -> Bounds {
        self.bounds
    }

    fn lower_envelope(&self, x: f64, z: f64) -> Option<f64> {
        let y0 = self.bounds.min.y - 0.01;
        let ray = parry3d_f64::query::Ray::new(
            parry3d_f64::na::Point3::new(x, y0, z),
            parry3d_f64::na::Vector3::new(0.0, 1.0, 0.0),
        );
        let t = parry3d_f64::query::RayCast::cast_local_ray(&self.mesh, &ray, 1.0, false)?;
        Some(y0 + t)
    }
}

/// Lower bounds of the unsigned distance to a mesh from a coarse grid of exact distances
/// at the grid's vertices: the distance is 1-Lipschitz, so for a point p in a cell,
/// `d(p) ≥ max over the cell's corners c of (d(c) − |p − c|)`. Outside the grid the
/// distance to the grid box is a bound (the mesh lies inside it). Each vertex also
/// keeps its side (inside or outside the closed mesh, from the pseudo-normals): a p
/// within d(c) of an outside corner c lies in a ball free of the surface, so on c's
/// side, outside, at least d(c) − |p − c| from the surface.
struct LowerBoundGrid {
    origin: Point3<f64>,
    cell: f64,
    /// Vertices per axis.
    n: [usize; 3],
    d: Vec<f32>,
    /// Per vertex: outside the closed mesh.
    outside: Vec<bool>,
    outer: Bounds,
}

impl LowerBoundGrid {
    fn build(tm: &TriMesh, b: &Bounds, cell: f64, margin: f64) -> LowerBoundGrid {
        let origin = b.min - Vector3::repeat(margin);
        let ext = b.extent() + Vector3::repeat(2.0 * margin);
        let n = [
            (ext.x / cell).ceil() as usize + 1,
            (ext.y / cell).ceil() as usize + 1,
            (ext.z / cell).ceil() as usize + 1,
        ];
        let mut d = Vec::with_capacity(n[0] * n[1] * n[2]);
        let mut outside = Vec::with_capacity(n[0] * n[1] * n[2]);
        for i in 0..n[0] {
            for j in 0..n[1] {
                for k in 0..n[2] {
                    let c = na_p(&(origin + Vector3::new(i as f64, j as f64, k as f64) * cell));
                    // (the located projection decides the side by the pseudo-normals)
                    let (proj, _) = tm.project_local_point_and_get_location(&c, false);
                    let dist = (c - proj.point).norm();
                    // rounded down to f32 so it stays a lower bound
                    d.push((dist as f32) * 0.999_99);
                    outside.push(!proj.is_inside);
                }
            }
        }
        let outer = Bounds {
            min: origin,
            max: origin
                + Vector3::new(
                    (n[0] - 1) as f64 * cell,
                    (n[1] - 1) as f64 * cell,
                    (n[2] - 1) as f64 * cell,
                ),
        };
        LowerBoundGrid {
            origin,
            cell,
            n,
            d,
            outside,
            outer,
        }
    }

    /// The cell of `p` (its lowest corner's indices), if p is inside the grid.
    fn cell_of(&self, p: &Point3<f64>) -> (usize, usize, usize, Vector3<f64>) {
        let f = (p - self.origin) / self.cell;
        // for v ≥ 0 the cast truncates, which is floor (and without SSE4.1 `floor` is a
        // libm call); negative and NaN v give 0 either way
        let idx = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 2);
        (
            idx(f.x, self.n[0]),
            idx(f.y, self.n[1]),
            idx(f.z, self.n[2]),
            f,
        )
    }

    /// A signed lower bound: > 0 proves p outside, at least that far from the surface.
    fn outside_bound(&self, p: &Point3<f64>) -> f64 {
        let out = self.outer.distance(p);
        if out > 0.0 {
            return out;
        }
        let (i, j, k, _) = self.cell_of(p);
        let mut lb: f64 = 0.0;
        for c in 0..8 {
            let (a, b, e) = (i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
            let v = (a * self.n[1] + b) * self.n[2] + e;
            if !self.outside[v] {
                continue;
            }
            let corner = self.origin + Vector3::new(a as f64, b as f64, e as f64) * self.cell;
            lb = lb.max(self.d[v] as f64 - (p - corner).norm());
        }
        lb
    }

    fn lower_bound(&self, p: &Point3<f64>, want: f64) -> f64 {
        let out = self.outer.distance(p);
        if out > 0.0 {
            return out;
        }
        let (i, j, k, f) = self.cell_of(p);
        let bound = |c: usize| {
            let (a, b, e) = (i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
            let dc = self.d[(a * self.n[1] + b) * self.n[2] + e] as f64;
            let corner = self.origin + Vector3::new(a as f64, b as f64, e as f64) * self.cell;
            dc - (p - corner).norm()
        };
        // the nearest corner first: usually enough to rule the point out
        let near = |v: f64, i: usize| usize::from(v - i as f64 > 0.5);
        let c0 = near(f.x, i) | (near(f.y, j) << 1) | (near(f.z, k) << 2);
        let mut lb = bound(c0).max(0.0);
        if lb > want {
            return lb;
        }
        for c in 0..8 {
            lb = lb.max(bound(c));
        }
        lb
    }
}

/// A rigid sphere (centre in the femur frame, radius) — the analytic check of docs/conventions.md §3.
#[derive(Debug, Clone, Copy)]
pub struct Sphere {
    /// Centre, femur frame [m].
    pub centre: Point3<f64>,
    /// Radius [m].
    pub radius: f64,
}

impl FemurSurface for Sphere {
    fn signed_distance(&self, p: &Point3<f64>, max_dist: f64) -> Option<(f64, Vector3<f64>)> {
        let v = p - self.centre;
        let l = v.norm();
        let d = l - self.radius;
        if d > max_dist || l == 0.0 {
            return None;
        }
        Some((d, v / l))
    }
    fn bounds(&self) -> Bounds {
        Bounds {
            min: self.centre - Vector3::repeat(self.radius),
            max: self.centre + Vector3::repeat(self.radius),
        }
    }
    fn lower_envelope(&self, x: f64, z: f64) -> Option<f64> {
        let q = self.radius.powi(2) - (x - self.centre.x).powi(2) - (z - self.centre.z).powi(2);
        (q >= 0.0).then(|| self.centre.y - q.sqrt())
    }
}

/// A flat face: the femur occupies `y ≥ y0` of its frame (a half-space whose face looks
/// down) — for the uniform-pressure check.
#[derive(Debug, Clone, Copy)]
pub struct FlatFace {
    /// Height of the face in the femur frame [m].
    pub y0: f64,
}

impl FemurSurface for FlatFace {
    fn signed_distance(&self, p: &Point3<f64>, max_dist: f64) -> Option<(f64, Vector3<f64>)> {
        let d = self.y0 - p.y;
        (d <= max_dist).then_some((d, -Vector3::y()))
    }
    fn bounds(&self) -> Bounds {
        Bounds {
            min: Point3::new(-0.05, self.y0, -0.05),
            max: Point3::new(0.05, self.y0 + 0.05, 0.05),
        }
    }
    fn lower_envelope(&self, _x: f64, _z: f64) -> Option<f64> {
        Some(self.y0)
    }
}
