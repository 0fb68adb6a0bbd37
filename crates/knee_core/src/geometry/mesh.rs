//! Indexed triangle meshes and the repairs an imported STL needs (paper §5.3):
//! vertex merging, removal of zero-area facets, consistent outward winding, removal of
//! facets that cannot touch the partner, and Laplacian smoothing.
//!
//! Units are whatever the caller uses (the import path works in metres). Winding:
//! counter-clockwise seen from outside, so `(b − a) × (c − a)` is the outward normal.

use std::collections::{HashMap, VecDeque};

use nalgebra::{Point3, Vector3};
use parry3d_f64::shape::{TriMesh, TriMeshFlags};

use super::stl::Facet;

/// An indexed triangle mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<Point3<f64>>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest corner.
    pub min: Point3<f64>,
    /// Largest corner.
    pub max: Point3<f64>,
}

impl Bounds {
    /// The box's diagonal vector.
    pub fn extent(&self) -> Vector3<f64> {
        self.max - self.min
    }
    /// Euclidean distance from `p` to the box (0 inside).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        let mut d2 = 0.0;
        for k in 0..3 {
            let e = (self.min[k] - p[k]).max(p[k] - self.max[k]).max(0.0);
            d2 += e * e;
        }
        d2.sqrt()
    }
}

/// What [`Mesh::orient`] changed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct OrientReport {
    /// Facets flipped so that neighbours traverse shared edges in opposite directions.
    pub flipped_for_consistency: usize,
    /// Connected components whose winding was reversed as a whole to face outward.
    pub components_reversed: usize,
    /// Number of connected components.
    pub components: usize,
    /// Edges shared by more than two facets (left as they are).
    pub non_manifold_edges: usize,
    /// Edges used by only one facet (the mesh is open there).
    pub boundary_edges: usize,
    /// Components in which no consistent winding exists (non-orientable).
    pub non_orientable_components: usize,
}

/// How each connected component decides which side is "outside".
#[derive(Debug, Clone, Copy)]
pub enum Outward {
    /// Closed components: positive enclosed volume. Open components: normals point away
    /// from this point on (area-weighted) average.
    AwayFrom(Point3<f64>),
    /// Closed components: positive volume. Open components: normals point along this
    /// direction on average.
    Along(Vector3<f64>),
}

impl Mesh {
    /// Build from a triangle soup, merging vertices closer than `tol` (exact duplicates
    /// always merge). Returns the mesh and how many soup vertices were merged away.
    pub fn from_soup(facets: &[Facet], tol: f64) -> (Mesh, usize) {
        let tol = tol.max(f64::MIN_POSITIVE);
        let key = |p: &Point3<f64>| {
            (
                (p.x / tol).floor() as i64,
                (p.y / tol).floor() as i64,
                (p.z / tol).floor() as i64,
            )
        };
        let mut cells: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
        let mut vertices: Vec<Point3<f64>> = Vec::new();
        let mut triangles = Vec::with_capacity(facets.len());
        let mut find_or_add = |p: &Point3<f64>, vertices: &mut Vec<Point3<f64>>| -> u32 {
            let (i, j, k) = key(p);
            for di in -1..=1 {
                for dj in -1..=1 {
                    for dk in -1..=1 {
                        if let Some(list) = cells.get(&(i + di, j + dj, k + dk)) {
                            for &v in list {
                                if (vertices[v as usize] - p).norm() <= tol {
                                    return v;
                                }
                            }
                        }
                    }
                }
            }
            let id = vertices.len() as u32;
            vertices.push(*p);
            cells.entry((i, j, k)).or_default().push(id);
            id
        };
        for f in facets {
            let t = [
                find_or_add(&f[0], &mut vertices),
                find_or_add(&f[1], &mut vertices),
                find_or_add(&f[2], &mut vertices),
            ];
            triangles.push(t);
        }
        let merged = 3 * facets.len() - vertices.len();
        (
            Mesh {
                vertices,
                triangles,
            },
            merged,
        )
    }

    /// The triangles as a soup.
    pub fn facets(&self) -> impl ExactSizeIterator<Item = Facet> + '_ {
        self.triangles.iter().map(|t| {
            [
                self.vertices[t[0] as usize],
                self.vertices[t[1] as usize],
                self.vertices[t[2] as usize],
            ]
        })
    }

    /// `(b − a) × (c − a)` of triangle `i` (twice the area, along the outward normal).
    pub fn scaled_normal(&self, i: usize) -> Vector3<f64> {
        let [a, b, c] = self.triangles[i];
        let (a, b, c) = (
            self.vertices[a as usize],
            self.vertices[b as usize],
            self.vertices[c as usize],
        );
        (b - a).cross(&(c - a))
    }

    /// Unit outward normal of triangle `i` (zero for a degenerate triangle).
    pub fn normal(&self, i: usize) -> Vector3<f64> {
        let n = self.scaled_normal(i);
        let l = n.norm();
        if l > 0.0 {
            n / l
        } else {
            n
        }
    }

    /// Centroid of triangle `i`.
    pub fn centroid(&self, i: usize) -> Point3<f64> {
        let [a, b, c] = self.triangles[i];
        Point3::from(
            (self.vertices[a as usize].coords
                + self.vertices[b as usize].coords
                + self.vertices[c as usize].coords)
                / 3.0,
        )
    }

    /// Total area.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|i| 0.5 * self.scaled_normal(i).norm())
            .sum()
    }

    /// Signed enclosed volume (positive for a closed, outward-wound mesh).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let a = self.vertices[t[0] as usize].coords;
                let b = self.vertices[t[1] as usize].coords;
                let c = self.vertices[t[2] as usize].coords;
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Bounding box of the vertices used by triangles (None if there are none).
    pub fn bounds(&self) -> Option<Bounds> {
        let mut it = self.triangles.iter().flatten();
        let first = self.vertices[*it.next()? as usize];
        let mut b = Bounds {
            min: first,
            max: first,
        };
        for &v in self.triangles.iter().flatten() {
            let p = self.vertices[v as usize];
            for k in 0..3 {
                b.min[k] = b.min[k].min(p[k]);
                b.max[k] = b.max[k].max(p[k]);
            }
        }
        Some(b)
    }

    /// Apply `f` to every vertex.
    pub fn map_vertices(&mut self, f: impl Fn(&Point3<f64>) -> Point3<f64>) {
        for v in &mut self.vertices {
            *v = f(v);
        }
    }

    /// Reverse the winding of every triangle.
    pub fn reverse(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }

    /// Remove triangles with two equal indices or area at most `min_area`. Returns how
    /// many were removed.
    pub fn remove_degenerate(&mut self, min_area: f64) -> usize {
        let before = self.triangles.len();
        let keep: Vec<bool> = (0..before)
            .map(|i| {
                let [a, b, c] = self.triangles[i];
                a != b && b != c && a != c && 0.5 * self.scaled_normal(i).norm() > min_area
            })
            .collect();
        let mut k = keep.iter();
        self.triangles.retain(|_| *k.next().unwrap());
        before - self.triangles.len()
    }

    /// Keep the triangles for which `keep(i)` is true, then drop unused vertices.
    /// Returns how many triangles were removed.
    pub fn retain_triangles(&mut self, keep: impl Fn(usize) -> bool) -> usize {
        let before = self.triangles.len();
        let flags: Vec<bool> = (0..before).map(keep).collect();
        let mut k = flags.iter();
        self.triangles.retain(|_| *k.next().unwrap());
        self.compact();
        before - self.triangles.len()
    }

    /// Drop vertices no triangle uses and renumber.
    pub fn compact(&mut self) {
        let mut map = vec![u32::MAX; self.vertices.len()];
        let mut verts = Vec::new();
        for t in &mut self.triangles {
            for v in t.iter_mut() {
                let m = &mut map[*v as usize];
                if *m == u32::MAX {
                    *m = verts.len() as u32;
                    verts.push(self.vertices[*v as usize]);
                }
                *v = *m;
            }
        }
        self.vertices = verts;
    }

    /// Undirected edge → the triangles using it, with the direction each traverses it
    /// (`true` if the triangle goes from the smaller to the larger index).
    fn edge_map(&self) -> HashMap<(u32, u32), Vec<(u32, bool)>> {
        let mut m: HashMap<(u32, u32), Vec<(u32, bool)>> = HashMap::new();
        for (i, t) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m.entry(key).or_default().push((i as u32, a < b));
            }
        }
        m
    }

    /// Make the winding consistent within each connected component (neighbours traverse
    /// a shared edge in opposite directions), then reverse components that face inward
    /// according to `outward`.
    pub fn orient(&mut self, outward: Outward) -> OrientReport {
        let n = self.triangles.len();
        let edges = self.edge_map();
        let mut rep = OrientReport::default();
        // adjacency: for each triangle, (neighbour, same_direction_on_shared_edge)
        let mut adj: Vec<Vec<(u32, bool)>> = vec![Vec::new(); n];
        for users in edges.values() {
            match users.len() {
                1 => rep.boundary_edges += 1,
                2 => {
                    let (a, da) = users[0];
                    let (b, db) = users[1];
                    if a != b {
                        adj[a as usize].push((b, da == db));
                        adj[b as usize].push((a, da == db));
                    }
                }
                _ => rep.non_manifold_edges += 1,
            }
        }
        // flip[i]: whether triangle i must be reversed relative to its component's seed
        let mut flip = vec![false; n];
        let mut comp = vec![u32::MAX; n];
        let mut ncomp = 0u32;
        let mut comp_bad = Vec::new();
        for seed in 0..n {
            if comp[seed] != u32::MAX {
                continue;
            }
            comp[seed] = ncomp;
            let mut bad = false;
            let mut q = VecDeque::from([seed as u32]);
            while let Some(t) = q.pop_front() {
                for &(nb, same) in &adj[t as usize] {
                    // same direction on the shared edge → they disagree unless one flips
                    let want = flip[t as usize] ^ same;
                    if comp[nb as usize] == u32::MAX {
                        comp[nb as usize] = ncomp;
                        flip[nb as usize] = want;
                        q.push_back(nb);
                    } else if flip[nb as usize] != want {
                        bad = true;
                    }
                }
            }
            comp_bad.push(bad);
            ncomp += 1;
        }
        rep.components = ncomp as usize;
        rep.non_orientable_components = comp_bad.iter().filter(|b| **b).count();
        // Within each component choose the flip polarity that changes fewer facets.
        let mut counts = vec![(0usize, 0usize); ncomp as usize];
        for i in 0..n {
            let c = &mut counts[comp[i] as usize];
            if flip[i] {
                c.1 += 1;
            } else {
                c.0 += 1;
            }
        }
        for i in 0..n {
            let (keep, flipn) = counts[comp[i] as usize];
            let invert = flipn > keep;
            if flip[i] != invert {
                self.triangles[i].swap(1, 2);
                rep.flipped_for_consistency += 1;
            }
        }
        // Now decide outward per component.
        let mut vol = vec![0.0; ncomp as usize];
        let mut dir = vec![0.0; ncomp as usize];
        let mut closed = vec![true; ncomp as usize];
        for users in edges.values() {
            if users.len() == 1 {
                closed[comp[users[0].0 as usize] as usize] = false;
            }
        }
        for (i, &ci) in comp.iter().enumerate() {
            let c = ci as usize;
            let t = self.triangles[i];
            let a = self.vertices[t[0] as usize].coords;
            let b = self.vertices[t[1] as usize].coords;
            let cc = self.vertices[t[2] as usize].coords;
            vol[c] += a.dot(&b.cross(&cc)) / 6.0;
            let sn = self.scaled_normal(i);
            dir[c] += match outward {
                Outward::AwayFrom(o) => {
                    let r = self.centroid(i) - o;
                    let l = r.norm();
                    if l > 0.0 {
                        sn.dot(&r) / l
                    } else {
                        0.0
                    }
                }
                Outward::Along(d) => sn.dot(&d),
            };
        }
        let reverse: Vec<bool> = (0..ncomp as usize)
            .map(|c| {
                if closed[c] {
                    vol[c] < 0.0
                } else {
                    dir[c] < 0.0
                }
            })
            .collect();
        rep.components_reversed = reverse.iter().filter(|r| **r).count();
        for i in 0..n {
            if reverse[comp[i] as usize] {
                self.triangles[i].swap(1, 2);
            }
        }
        rep
    }

    /// Vertex neighbours (one ring) and a flag for vertices on an open boundary.
    fn rings(&self) -> (Vec<Vec<u32>>, Vec<bool>) {
        let mut ring: Vec<Vec<u32>> = vec![Vec::new(); self.vertices.len()];
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                ring[a as usize].push(b);
                ring[b as usize].push(a);
            }
        }
        for r in &mut ring {
            r.sort_unstable();
            r.dedup();
        }
        let mut boundary = vec![false; self.vertices.len()];
        for (&(a, b), users) in &self.edge_map() {
            if users.len() != 2 {
                boundary[a as usize] = true;
                boundary[b as usize] = true;
            }
        }
        (ring, boundary)
    }

    /// Laplacian smoothing (paper §5.3): `iterations` passes of
    /// `x ← x + λ·(mean of neighbours − x)`; with `mu` < 0 each pass is followed by a
    /// second one with factor μ (Taubin's λ|μ smoothing, which does not shrink the
    /// surface). Vertices on open boundaries and non-manifold edges stay fixed.
    pub fn smooth(&mut self, iterations: u32, lambda: f64, mu: f64) {
        if iterations == 0 {
            return;
        }
        let (ring, fixed) = self.rings();
        let mut next = self.vertices.clone();
        let mut pass = |verts: &mut Vec<Point3<f64>>, f: f64| {
            for (i, r) in ring.iter().enumerate() {
                if fixed[i] || r.is_empty() {
                    next[i] = verts[i];
                    continue;
                }
                let mean: Vector3<f64> = r
                    .iter()
                    .map(|&j| verts[j as usize].coords)
                    .sum::<Vector3<f64>>()
                    / r.len() as f64;
                next[i] = verts[i] + f * (mean - verts[i].coords);
            }
            std::mem::swap(verts, &mut next);
        };
        for _ in 0..iterations {
            pass(&mut self.vertices, lambda);
            if mu < 0.0 {
                pass(&mut self.vertices, mu);
            }
        }
    }

    /// Unit vertex normals: the area-weighted mean of the adjacent facets' normals.
    /// `None` for a vertex whose adjacent facets bend by more than `crease` [rad] from
    /// that mean (a sharp edge or corner of the part) or that has no facet.
    pub fn vertex_normals(&self, crease: f64) -> Vec<Option<Vector3<f64>>> {
        let mut sum = vec![Vector3::zeros(); self.vertices.len()];
        for (i, t) in self.triangles.iter().enumerate() {
            let n = self.scaled_normal(i);
            for &v in t {
                sum[v as usize] += n;
            }
        }
        let mut out: Vec<Option<Vector3<f64>>> = sum
            .iter()
            .map(|s| (s.norm() > 0.0).then(|| s.normalize()))
            .collect();
        let cos = crease.cos();
        for (i, t) in self.triangles.iter().enumerate() {
            let n = self.normal(i);
            for &v in t {
                if let Some(m) = out[v as usize] {
                    if m.dot(&n) < cos {
                        out[v as usize] = None;
                    }
                }
            }
        }
        out
    }

    /// Phong tessellation (Boubekeur & Alexa 2008): every facet split into `n²` facets
    /// whose vertices lie on the facet's quadratic patch
    ///
    /// ```text
    /// p*(u, v, w) = (1 − α)·P + α·(u·π_a(P) + v·π_b(P) + w·π_c(P)),
    /// P = u·a + v·b + w·c,   π_i(P) = P − ((P − p_i)·n_i)·n_i
    /// ```
    ///
    /// (`n_i` the vertex normals of [`Mesh::vertex_normals`]; a vertex without one, at a
    /// crease sharper than `crease` [rad], projects nothing: `π_i(P) = P`). The patch
    /// passes through the original vertices and, with α = ½, reproduces a circular arc
    /// to fourth order in the facet's angle: for a facet spanning 2θ of a circle of
    /// radius R the chord lies R·θ²/2 inside the arc, the patch's midpoint R·θ⁴·O(1).
    /// Points on an edge depend only on that edge's two vertices, so the result is
    /// watertight wherever the input is. `n ≤ 1` returns a copy.
    pub fn refine_phong(&self, n: u32, alpha: f64, crease: f64) -> Mesh {
        if n <= 1 {
            return self.clone();
        }
        let n = n as usize;
        let normals = self.vertex_normals(crease);
        let project = |p: &Point3<f64>, v: u32| -> Point3<f64> {
            match normals[v as usize] {
                Some(nv) => p - nv * (p - self.vertices[v as usize]).dot(&nv),
                None => *p,
            }
        };
        let patch = |t: &[u32; 3], w: [f64; 3]| -> Point3<f64> {
            let [a, b, c] = t.map(|v| self.vertices[v as usize].coords);
            let lin = Point3::from(a * w[0] + b * w[1] + c * w[2]);
            let proj = project(&lin, t[0]).coords * w[0]
                + project(&lin, t[1]).coords * w[1]
                + project(&lin, t[2]).coords * w[2];
            Point3::from(lin.coords * (1.0 - alpha) + proj * alpha)
        };
        let mut vertices = self.vertices.clone();
        // points inside an edge, shared by its facets: key (low, high vertex), k-th from low
        let mut edge_points: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
        let mut triangles = Vec::with_capacity(self.triangles.len() * n * n);
        for t in &self.triangles {
            // local index of lattice point (i, j): i steps from a toward b, j toward c
            let mut id = vec![u32::MAX; (n + 1) * (n + 1)];
            let at = |i: usize, j: usize| i * (n + 1) + j;
            id[at(0, 0)] = t[0];
            id[at(n, 0)] = t[1];
            id[at(0, n)] = t[2];
            // the three edges a→b, b→c, c→a: the lattice point k steps from the start
            let lattice = |edge: usize, k: usize| match edge {
                0 => (k, 0),
                1 => (n - k, k),
                _ => (0, n - k),
            };
            let edges = [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
            for (edge, (s, e)) in edges.into_iter().enumerate() {
                let key = (s.min(e), s.max(e));
                let list = edge_points.entry(key).or_insert_with(|| {
                    // points from the low vertex to the high one, computed from the edge alone
                    (1..n)
                        .map(|k| {
                            let f = k as f64 / n as f64;
                            let edge = [key.0, key.1, key.1];
                            let p = patch(&edge, [1.0 - f, f, 0.0]);
                            vertices.push(p);
                            (vertices.len() - 1) as u32
                        })
                        .collect()
                });
                for k in 1..n {
                    // step k from s is step n − k from e
                    let idx = if s == key.0 { k - 1 } else { n - k - 1 };
                    let (i, j) = lattice(edge, k);
                    id[at(i, j)] = list[idx];
                }
            }
            for i in 1..n {
                for j in 1..n - i {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    vertices.push(patch(t, [1.0 - u - v, u, v]));
                    id[at(i, j)] = (vertices.len() - 1) as u32;
                }
            }
            for i in 0..n {
                for j in 0..n - i {
                    triangles.push([id[at(i, j)], id[at(i + 1, j)], id[at(i, j + 1)]]);
                    if i + j + 1 < n {
                        triangles.push([id[at(i + 1, j)], id[at(i + 1, j + 1)], id[at(i, j + 1)]]);
                    }
                }
            }
        }
        Mesh {
            vertices,
            triangles,
        }
    }

    /// A parry triangle mesh with oriented pseudo-normals (for signed distances) and
    /// merged duplicate vertices (measured, docs/performance.md: a soup gives wrong signs otherwise).
    pub fn to_parry(&self) -> Option<TriMesh> {
        let verts: Vec<parry3d_f64::na::Point3<f64>> = self
            .vertices
            .iter()
            .map(|p| parry3d_f64::na::Point3::new(p.x, p.y, p.z))
            .collect();
        TriMesh::with_flags(
            verts,
            self.triangles.clone(),
            TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES,
        )
        .ok()
    }

    /// Per triangle: whether it lies within `rings` vertex rings of an open boundary (or
    /// non-manifold edge) — where a mesh that was cut (an articular "contact" surface)
    /// stops representing the real part.
    pub fn near_boundary(&self, rings: usize) -> Vec<bool> {
        let (ring, boundary) = self.rings();
        let mut near = boundary;
        for _ in 0..rings {
            let prev = near.clone();
            for (v, r) in ring.iter().enumerate() {
                if !prev[v] && r.iter().any(|&w| prev[w as usize]) {
                    near[v] = true;
                }
            }
        }
        self.triangles
            .iter()
            .map(|t| t.iter().any(|&v| near[v as usize]))
            .collect()
    }

    /// Number of edges used by exactly one triangle (0 for a closed mesh).
    pub fn boundary_edge_count(&self) -> usize {
        self.edge_map().values().filter(|u| u.len() == 1).count()
    }

    /// A coarser copy of at most `max_triangles` triangles, for display only (the
    /// contact never uses it): vertex clustering on a cubic grid. Every vertex moves to
    /// the mean of the vertices in its grid cell; a triangle whose corners fall into
    /// fewer than three cells is dropped, a repeated one kept once; the winding is kept.
    /// The cell starts at √(2·area/max_triangles) (the edge of a triangle of the target
    /// size) and grows until the count fits. Vertices move by less than a cell's
    /// diagonal; thin features narrower than a cell may close up.
    pub fn simplified(&self, max_triangles: usize) -> Mesh {
        if self.triangles.len() <= max_triangles {
            return self.clone();
        }
        let Some(b) = self.bounds() else {
            return self.clone();
        };
        let diag = (b.max - b.min).norm();
        let mut cell = (2.0 * self.area() / max_triangles.max(1) as f64).sqrt();
        loop {
            let m = self.clustered(b.min, cell);
            if m.triangles.len() <= max_triangles || cell > diag {
                return m;
            }
            cell *= (m.triangles.len() as f64 / max_triangles as f64)
                .sqrt()
                .max(1.05);
        }
    }

    /// [`Mesh::simplified`] with one cell size `cell` [m], grid origin `origin`.
    fn clustered(&self, origin: Point3<f64>, cell: f64) -> Mesh {
        let mut cluster_of_cell: HashMap<[i64; 3], u32> = HashMap::new();
        let mut sums: Vec<(Vector3<f64>, u32)> = Vec::new();
        let mut cluster = vec![u32::MAX; self.vertices.len()];
        for t in &self.triangles {
            for &v in t {
                let v = v as usize;
                if cluster[v] != u32::MAX {
                    continue;
                }
                let p = self.vertices[v];
                let key = [0, 1, 2].map(|k| ((p[k] - origin[k]) / cell).floor() as i64);
                let id = *cluster_of_cell.entry(key).or_insert_with(|| {
                    sums.push((Vector3::zeros(), 0));
                    (sums.len() - 1) as u32
                });
                cluster[v] = id;
                sums[id as usize].0 += p.coords;
                sums[id as usize].1 += 1;
            }
        }
        let vertices = sums
            .iter()
            .map(|(s, n)| Point3::from(s / f64::from(*n)))
            .collect();
        let mut seen = std::collections::HashSet::new();
        let triangles = self
            .triangles
            .iter()
            .map(|t| t.map(|v| cluster[v as usize]))
            .filter(|[a, b, c]| a != b && b != c && a != c)
            .filter(|t| {
                let mut k = *t;
                k.sort_unstable();
                seen.insert(k)
            })
            .collect();
        Mesh {
            vertices,
            triangles,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed unit cube as a soup (outward winding), 12 facets.
    pub(crate) fn cube_soup() -> Vec<Facet> {
        let p = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
        let quads = [
            [p(0., 0., 0.), p(0., 1., 0.), p(1., 1., 0.), p(1., 0., 0.)], // z=0, normal −z
            [p(0., 0., 1.), p(1., 0., 1.), p(1., 1., 1.), p(0., 1., 1.)], // z=1
            [p(0., 0., 0.), p(1., 0., 0.), p(1., 0., 1.), p(0., 0., 1.)], // y=0
            [p(0., 1., 0.), p(0., 1., 1.), p(1., 1., 1.), p(1., 1., 0.)], // y=1
            [p(0., 0., 0.), p(0., 0., 1.), p(0., 1., 1.), p(0., 1., 0.)], // x=0
            [p(1., 0., 0.), p(1., 1., 0.), p(1., 1., 1.), p(1., 0., 1.)], // x=1
        ];
        let mut out = Vec::new();
        for q in quads {
            out.push([q[0], q[1], q[2]]);
            out.push([q[0], q[2], q[3]]);
        }
        out
    }

    #[test]
    fn cube_merges_to_8_vertices_and_has_unit_volume() {
        let (m, merged) = Mesh::from_soup(&cube_soup(), 1e-9);
        assert_eq!(m.vertices.len(), 8);
        assert_eq!(merged, 36 - 8);
        assert!((m.signed_volume() - 1.0).abs() < 1e-12);
        assert!((m.area() - 6.0).abs() < 1e-12);
        assert_eq!(m.boundary_edge_count(), 0);
    }

    #[test]
    fn near_duplicates_merge_within_tolerance() {
        let mut s = cube_soup();
        s[3][1].x += 3e-10;
        let (m, _) = Mesh::from_soup(&s, 1e-9);
        assert_eq!(m.vertices.len(), 8);
    }

    #[test]
    fn orient_repairs_flipped_facets_and_inverted_components() {
        let mut s = cube_soup();
        s[4].swap(1, 2);
        s[7].swap(1, 2);
        let (mut m, _) = Mesh::from_soup(&s, 1e-9);
        let r = m.orient(Outward::AwayFrom(Point3::new(0.5, 0.5, 0.5)));
        assert_eq!(r.flipped_for_consistency, 2);
        assert_eq!(r.components_reversed, 0);
        assert!((m.signed_volume() - 1.0).abs() < 1e-12);
        // whole mesh inverted
        m.reverse();
        let r = m.orient(Outward::AwayFrom(Point3::new(0.5, 0.5, 0.5)));
        assert_eq!(r.components_reversed, 1);
        assert!((m.signed_volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn open_surface_orientation_follows_the_hint() {
        let s = cube_soup();
        // keep the z=1 face only, wound inward
        let mut top = vec![s[2], s[3]];
        for t in &mut top {
            t.swap(1, 2);
        }
        let (mut m, _) = Mesh::from_soup(&top, 1e-9);
        let r = m.orient(Outward::Along(Vector3::z()));
        assert_eq!(r.components_reversed, 1);
        assert!(m.normal(0).z > 0.99);
        assert_eq!(r.boundary_edges, 4);
    }

    #[test]
    fn degenerate_facets_are_removed() {
        let mut s = cube_soup();
        s.push([s[0][0], s[0][0], s[0][1]]);
        s.push([
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.5, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
        ]);
        let (mut m, _) = Mesh::from_soup(&s, 1e-9);
        assert_eq!(m.remove_degenerate(1e-15), 2);
        assert_eq!(m.triangles.len(), 12);
    }

    #[test]
    fn laplacian_smoothing_moves_a_spike_toward_its_neighbours() {
        // a flat 3x3 vertex patch with the centre raised
        let mut m = Mesh::default();
        for j in 0..3 {
            for i in 0..3 {
                m.vertices.push(Point3::new(i as f64, j as f64, 0.0));
            }
        }
        m.vertices[4].z = 1.0;
        for j in 0..2u32 {
            for i in 0..2u32 {
                let a = j * 3 + i;
                m.triangles.push([a, a + 1, a + 4]);
                m.triangles.push([a, a + 4, a + 3]);
            }
        }
        m.smooth(1, 0.5, 0.0);
        // centre has 6 neighbours at z = 0 (diagonal mesh): z ← 1 + 0.5·(0 − 1)
        assert!((m.vertices[4].z - 0.5).abs() < 1e-12);
        // boundary vertices fixed
        assert_eq!(m.vertices[0], Point3::new(0.0, 0.0, 0.0));
    }

    /// An octahedron subdivided `k` times and pushed onto the sphere of radius `r`.
    fn coarse_sphere(r: f64, k: usize) -> Mesh {
        let mut m = Mesh {
            vertices: vec![
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(-1.0, 0.0, 0.0),
                Point3::new(0.0, 1.0, 0.0),
                Point3::new(0.0, -1.0, 0.0),
                Point3::new(0.0, 0.0, 1.0),
                Point3::new(0.0, 0.0, -1.0),
            ],
            triangles: vec![
                [0, 2, 4],
                [2, 1, 4],
                [1, 3, 4],
                [3, 0, 4],
                [2, 0, 5],
                [1, 2, 5],
                [3, 1, 5],
                [0, 3, 5],
            ],
        };
        for _ in 0..k {
            // split at the edge midpoints, through the same refinement with no projection
            m = m.refine_phong(2, 0.0, 0.0);
        }
        for v in &mut m.vertices {
            *v = Point3::from(v.coords.normalize() * r);
        }
        m
    }

    #[test]
    fn phong_refinement_follows_a_sphere_far_closer_than_its_facets() {
        let r = 0.02;
        let m = coarse_sphere(r, 4); // 2048 facets, ≈ 5.6° each
        assert_eq!(m.boundary_edge_count(), 0);
        // the facets' midpoints sag inside the sphere by about R·θ²/2
        let sag = m
            .triangles
            .iter()
            .map(|t| {
                let c = (m.vertices[t[0] as usize].coords
                    + m.vertices[t[1] as usize].coords
                    + m.vertices[t[2] as usize].coords)
                    / 3.0;
                r - c.norm()
            })
            .fold(0.0, f64::max);
        let fine = m.refine_phong(4, 0.5, 30f64.to_radians());
        assert_eq!(fine.triangles.len(), 16 * m.triangles.len());
        // watertight: every edge still has two facets; the winding still faces out
        assert_eq!(fine.boundary_edge_count(), 0);
        assert!(fine.signed_volume() > 0.0);
        // every new vertex lies on the sphere far closer than the facets do
        let off = fine
            .vertices
            .iter()
            .map(|v| (v.coords.norm() - r).abs())
            .fold(0.0, f64::max);
        println!(
            "facet sag {:.2} µm, refined vertices within {:.3} µm",
            sag * 1e6,
            off * 1e6
        );
        assert!(sag > 40e-6, "{sag}");
        assert!(off < sag / 20.0, "{off} vs {sag}");
        // the enclosed volume approaches 4/3·π·R³
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let e0 = (exact - m.signed_volume()) / exact;
        let e1 = (exact - fine.signed_volume()).abs() / exact;
        assert!(e1 < e0 / 10.0, "{e0} → {e1}");
        // the original vertices are kept
        assert_eq!(&fine.vertices[..m.vertices.len()], &m.vertices[..]);
    }

    #[test]
    fn phong_refinement_keeps_a_sharp_crease_sharp() {
        // a cube's faces meet at 90°: their vertices have no normal, the faces stay flat
        let mut soup = Vec::new();
        let c = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
        let quads = [
            [c(0., 0., 0.), c(0., 1., 0.), c(1., 1., 0.), c(1., 0., 0.)],
            [c(0., 0., 1.), c(1., 0., 1.), c(1., 1., 1.), c(0., 1., 1.)],
            [c(0., 0., 0.), c(1., 0., 0.), c(1., 0., 1.), c(0., 0., 1.)],
            [c(0., 1., 0.), c(0., 1., 1.), c(1., 1., 1.), c(1., 1., 0.)],
            [c(0., 0., 0.), c(0., 0., 1.), c(0., 1., 1.), c(0., 1., 0.)],
            [c(1., 0., 0.), c(1., 1., 0.), c(1., 1., 1.), c(1., 0., 1.)],
        ];
        for q in quads {
            soup.push([q[0], q[1], q[2]]);
            soup.push([q[0], q[2], q[3]]);
        }
        let (m, _) = Mesh::from_soup(&soup, 1e-9);
        let fine = m.refine_phong(3, 0.5, 30f64.to_radians());
        for v in &fine.vertices {
            let on_face = (0..3).any(|k| v[k].abs() < 1e-12 || (v[k] - 1.0).abs() < 1e-12);
            assert!(on_face, "{v:?} left the cube's faces");
        }
        assert!((fine.signed_volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn simplified_mesh_keeps_the_sphere_within_its_cell_and_its_winding() {
        let r = 0.02;
        let m = coarse_sphere(r, 5); // 8192 facets
        let area = 4.0 * std::f64::consts::PI * r * r;
        for max in [2000, 500] {
            let s = m.simplified(max);
            let n = s.triangles.len();
            assert!(n <= max && n >= max / 3, "{n} triangles for at most {max}");
            // the cell the loop ended with is at most about twice the starting one
            let cell = 2.0 * (2.0 * m.area() / max as f64).sqrt();
            for t in &s.triangles {
                for &v in t {
                    let d = (s.vertices[v as usize].coords.norm() - r).abs();
                    assert!(d < cell, "vertex {d} m off the sphere, cell {cell}");
                }
            }
            assert!(
                (s.area() / area - 1.0).abs() < 0.1,
                "area {}",
                s.area() / area
            );
            let vol = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            assert!(
                (s.signed_volume() / vol - 1.0).abs() < 0.1,
                "outward winding kept: volume {}",
                s.signed_volume() / vol
            );
        }
        // already small enough: unchanged
        assert_eq!(m.simplified(10_000).triangles.len(), m.triangles.len());
    }
}
