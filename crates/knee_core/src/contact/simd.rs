//! The height-map depth kernel: for each node of a list, its position in the femur
//! frame, the map parameter `t = w/(ρ + u)`, bilinear `r` and `g`, and `D = (ρ − r)·g`
//! in `f32` (see [`super::heightmap`]); NaN where the map cannot answer (outside its
//! range or next to an invalid vertex). The 8-wide AVX2+FMA version is chosen at run
//! time with `is_x86_feature_detected!`; the scalar version is the portable fallback and
//! the reference the SIMD one is tested against. No `target-cpu` flags are needed.

use nalgebra::Point3;

use super::heightmap::HeightMap;
use super::{CondyleMaps, FemurState};
use crate::anatomy::Condyle;
use crate::geometry::BearingGrid;

/// Node positions as `f32` structure-of-arrays, padded with zeros to a multiple of 8
/// plus 8 (so an 8-wide load at any index below the length is in bounds).
#[derive(Debug, Clone, Default)]
pub struct Soa {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    len: usize,
}

impl Soa {
    /// From points (global frame).
    pub fn from_points(points: impl Iterator<Item = Point3<f64>>) -> Soa {
        let mut s = Soa::default();
        for p in points {
            s.x.push(p.x as f32);
            s.y.push(p.y as f32);
            s.z.push(p.z as f32);
        }
        s.len = s.x.len();
        s.pad();
        s
    }

    fn pad(&mut self) {
        let n = self.len.div_ceil(8) * 8 + 8;
        self.x.resize(n, 0.0);
        self.y.resize(n, 0.0);
        self.z.resize(n, 0.0);
    }

    /// The entries `idx` of `self`, in that order.
    pub fn gather(&self, idx: &[u32]) -> Soa {
        let mut s = Soa::default();
        self.gather_into(idx, &mut s);
        s
    }

    /// The entries `idx` of `self` into `out`, reusing its buffers.
    pub fn gather_into(&self, idx: &[u32], out: &mut Soa) {
        for (dst, src) in [
            (&mut out.x, &self.x),
            (&mut out.y, &self.y),
            (&mut out.z, &self.z),
        ] {
            dst.clear();
            dst.extend(idx.iter().map(|&i| src[i as usize]));
        }
        out.len = idx.len();
        out.pad();
    }

    /// Number of points (without padding).
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if there are no points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Depth below which the kernel also computes the normal [m]: the contact model's band
/// slack, under which a node may be in contact.
pub const NORMAL_BELOW: f32 = 1e-5;

/// The kernel's per-node output (f32, same order as the node list, padded): first-order
/// depth `d` (NaN where the maps cannot answer), the femur's outward normal (femur
/// frame; only meaningful where `d ≤` [`NORMAL_BELOW`]) and `g` — the interpolated
/// `e·n`, negative when a corner of the node's cell is coarse (the depth is then only
/// good for band membership).
#[derive(Debug, Clone, Default)]
pub struct Depths {
    /// First-order signed distance [m].
    pub d: Vec<f32>,
    /// Outward unit normal, x component (femur frame).
    pub nx: Vec<f32>,
    /// y component.
    pub ny: Vec<f32>,
    /// z component.
    pub nz: Vec<f32>,
    /// ±g (see the type's docs).
    pub g: Vec<f32>,
}

impl Depths {
    /// Size the vectors for `n` entries with every depth NaN (a condyle without a map
    /// leaves its entries so). The other vectors keep stale values: an entry's `g` is
    /// only read where its depth was written, and its normal only where the depth is
    /// below [`NORMAL_BELOW`], where both kernels write it (at 0.2 mm, filling all five
    /// cost ≈ 2 % of an evaluation).
    fn reset(&mut self, n: usize) {
        self.d.clear();
        self.d.resize(n, f32::NAN);
        for v in [&mut self.nx, &mut self.ny, &mut self.nz, &mut self.g] {
            v.resize(n, f32::NAN);
        }
    }
}

/// Which kernel evaluates the height maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Portable scalar loop.
    Scalar,
    /// 8-wide AVX2 with FMA (x86-64, detected at run time).
    Avx2,
}

impl Kernel {
    /// The best kernel this CPU supports.
    pub fn detect() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return Kernel::Avx2;
            }
        }
        Kernel::Scalar
    }

    /// Depths and normals of the entries `part` of `nodes` (positions in `soa`, same
    /// order) into `out`, entry `k` of `nodes` at `k − part.start` (`out` is resized to
    /// the part's padded length; entries past its end are meaningless). Each entry
    /// depends on its own node only, so any split of a list into parts gives the same
    /// values as the whole. Nodes must be grouped medial first, as every list of the
    /// contact model is.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn depths(
        &self,
        maps: &CondyleMaps,
        grid: &BearingGrid,
        nodes: &[u32],
        soa: &Soa,
        part: std::ops::Range<usize>,
        state: &FemurState,
        out: &mut Depths,
    ) {
        out.reset(part.len().div_ceil(8) * 8 + 8);
        let split = nodes.partition_point(|&i| grid.nodes[i as usize].condyle == Condyle::Medial);
        let frame = Frame::new(state);
        let (lo, hi) = (part.start, part.end);
        for (c, range) in [(0, lo..split.clamp(lo, hi)), (1, split.clamp(lo, hi)..hi)] {
            if range.is_empty() {
                continue;
            }
            let Some(map) = maps.maps[c].as_ref() else {
                continue;
            };
            let k = MapConsts::new(map);
            match self {
                Kernel::Scalar => scalar(map, &k, &frame, soa, range, lo, out),
                Kernel::Avx2 => {
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: `Kernel::Avx2` is only constructed after run-time detection
                    // of AVX2 and FMA (`Kernel::detect`, or by a caller that checked).
                    unsafe {
                        avx2::depths(map, &k, &frame, soa, range, lo, out)
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    scalar(map, &k, &frame, soa, range, lo, out)
                }
            }
        }
    }
}

/// The femur pose in f32: Rᵀ row-major and X.
struct Frame {
    rt: [f32; 9],
    x: [f32; 3],
}

impl Frame {
    fn new(s: &FemurState) -> Frame {
        let r = s.rotation;
        let mut rt = [0.0f32; 9];
        for i in 0..3 {
            for j in 0..3 {
                rt[3 * i + j] = r[(j, i)] as f32;
            }
        }
        Frame {
            rt,
            x: [
                s.position.x as f32,
                s.position.y as f32,
                s.position.z as f32,
            ],
        }
    }
}

/// A map's constants in f32.
struct MapConsts {
    ax: f32,
    ay: f32,
    dc: [f32; 2],
    pc: [f32; 2],
    t0: f32,
    inv_dt: f32,
    z0: f32,
    inv_dz: f32,
    imax: f32,
    jmax: f32,
    nz: i32,
}

impl MapConsts {
    fn new(m: &HeightMap) -> MapConsts {
        MapConsts {
            ax: m.ax as f32,
            ay: m.ay as f32,
            dc: [m.dc[0] as f32, m.dc[1] as f32],
            pc: [m.pc[0] as f32, m.pc[1] as f32],
            t0: m.t0 as f32,
            inv_dt: (1.0 / m.dt) as f32,
            z0: m.z0 as f32,
            inv_dz: (1.0 / m.dz) as f32,
            imax: (m.nt - 1) as f32,
            jmax: (m.nz - 1) as f32,
            nz: m.nz as i32,
        }
    }
}

fn scalar(
    map: &HeightMap,
    k: &MapConsts,
    f: &Frame,
    soa: &Soa,
    range: std::ops::Range<usize>,
    off: usize,
    out: &mut Depths,
) {
    let rt = &f.rt;
    let v = &map.data;
    for n in range {
        let o = n - off;
        let dx = soa.x[n] - f.x[0];
        let dy = soa.y[n] - f.x[1];
        let dz = soa.z[n] - f.x[2];
        let px = rt[0] * dx + rt[1] * dy + rt[2] * dz;
        let py = rt[3] * dx + rt[4] * dy + rt[5] * dz;
        let pz = rt[6] * dx + rt[7] * dy + rt[8] * dz;
        let ex = px - k.ax;
        let ey = py - k.ay;
        let u = ex * k.dc[0] + ey * k.dc[1];
        let w = ex * k.pc[0] + ey * k.pc[1];
        let rho = (u * u + w * w).sqrt();
        let den = rho + u;
        let t = w / den;
        let fi = (t - k.t0) * k.inv_dt;
        let fj = (pz - k.z0) * k.inv_dz;
        let inside = den > 1e-3 * rho && fi >= 0.0 && fi < k.imax && fj >= 0.0 && fj < k.jmax;
        if !inside {
            out.d[o] = f32::NAN;
            continue;
        }
        let (i, j) = (fi as i32, fj as i32);
        let (a, b) = (fi - i as f32, fj - j as f32);
        // vertex records are 4 f32: r, g, r_θ/r, r_z
        let c = [
            4 * (i * k.nz + j) as usize,
            4 * (i * k.nz + j + 1) as usize,
            4 * ((i + 1) * k.nz + j) as usize,
            4 * ((i + 1) * k.nz + j + 1) as usize,
        ];
        let lerp = |f: usize, abs: bool| {
            let x = |q: usize| if abs { v[q + f].abs() } else { v[q + f] };
            let c0 = x(c[0]) + b * (x(c[1]) - x(c[0]));
            let c1 = x(c[2]) + b * (x(c[3]) - x(c[2]));
            c0 + a * (c1 - c0)
        };
        let r = lerp(0, false);
        let g = lerp(1, true);
        let gmin = v[c[0] + 1]
            .min(v[c[1] + 1])
            .min(v[c[2] + 1])
            .min(v[c[3] + 1]);
        let d = (rho - r) * g;
        out.d[o] = d;
        out.g[o] = if gmin > 0.0 { g } else { -g };
        // the normal only where the node may be in contact
        if d.is_nan() || d > NORMAL_BELOW {
            continue;
        }
        let rth = lerp(2, false);
        let rz = lerp(3, false);
        let inv = 1.0 / rho;
        let (e0, e1) = (ex * inv, ey * inv);
        let (nx, ny, nzz) = (e0 - rth * e1, e1 + rth * e0, -rz);
        let l = 1.0 / (nx * nx + ny * ny + nzz * nzz).sqrt();
        out.nx[o] = nx * l;
        out.ny[o] = ny * l;
        out.nz[o] = nzz * l;
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{Depths, HeightMap, MapConsts, Soa};

    /// AVX2+FMA twin of [`super::scalar`], 8 nodes per iteration.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA. `soa` must be padded (every 8-wide load from an
    /// index below its length is in bounds), `off ≤ range.start`, and `out`'s vectors at
    /// least `range.end − off` rounded up to a multiple of 8, plus 8.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn depths(
        map: &HeightMap,
        k: &MapConsts,
        f: &super::Frame,
        soa: &Soa,
        range: std::ops::Range<usize>,
        off: usize,
        out: &mut Depths,
    ) {
        let set = |v: f32| _mm256_set1_ps(v);
        let (x0, y0, z0) = (set(f.x[0]), set(f.x[1]), set(f.x[2]));
        let rt: [__m256; 9] = core::array::from_fn(|i| set(f.rt[i]));
        let (ax, ay) = (set(k.ax), set(k.ay));
        let (dc0, dc1, pc0, pc1) = (set(k.dc[0]), set(k.dc[1]), set(k.pc[0]), set(k.pc[1]));
        let (t0, inv_dt, mz0, inv_dz) = (set(k.t0), set(k.inv_dt), set(k.z0), set(k.inv_dz));
        let (imax, jmax) = (set(k.imax), set(k.jmax));
        // the largest index whose +1 neighbour is still inside: max − 1 in cell units
        let (icap, jcap) = (set(k.imax - 1.0), set(k.jmax - 1.0));
        let zero = _mm256_setzero_ps();
        let one = set(1.0);
        let eps = set(1e-3);
        let nan = set(f32::NAN);
        let sign = set(-0.0);
        let near = set(super::NORMAL_BELOW);
        let nzv = _mm256_set1_epi32(k.nz);
        // vertex records are 4 f32 (r, g, r_θ/r, r_z): element index 4·vertex
        let k_nz = k.nz;
        // rows of eight lanes' records → one vector per record field
        let transpose = |v: [__m256; 8]| -> [__m256; 8] {
            let t0 = _mm256_unpacklo_ps(v[0], v[1]);
            let t1 = _mm256_unpackhi_ps(v[0], v[1]);
            let t2 = _mm256_unpacklo_ps(v[2], v[3]);
            let t3 = _mm256_unpackhi_ps(v[2], v[3]);
            let t4 = _mm256_unpacklo_ps(v[4], v[5]);
            let t5 = _mm256_unpackhi_ps(v[4], v[5]);
            let t6 = _mm256_unpacklo_ps(v[6], v[7]);
            let t7 = _mm256_unpackhi_ps(v[6], v[7]);
            let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
            let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
            let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
            let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
            let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
            let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
            let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
            let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
            [
                _mm256_permute2f128_ps::<0x20>(s0, s4),
                _mm256_permute2f128_ps::<0x20>(s1, s5),
                _mm256_permute2f128_ps::<0x20>(s2, s6),
                _mm256_permute2f128_ps::<0x20>(s3, s7),
                _mm256_permute2f128_ps::<0x31>(s0, s4),
                _mm256_permute2f128_ps::<0x31>(s1, s5),
                _mm256_permute2f128_ps::<0x31>(s2, s6),
                _mm256_permute2f128_ps::<0x31>(s3, s7),
            ]
        };
        let base = map.data.as_ptr();
        // Two passes over each chunk of BLOCKS × 8 nodes: first every block's cell
        // (index, fractions, ρ, e) with no load from the map, then the map's corners and
        // the depths. One pass per block made each block wait through its whole chain
        // (square root, division, index, then the loads); with the indices in memory
        // the second pass's loads issue at once, many blocks in flight. Each lane does
        // the same operations as in one pass, so the values are the same to the bit.
        const BLOCKS: usize = 8;
        let mut n = range.start;
        while n < range.end {
            let blocks = (range.end - n).div_ceil(8).min(BLOCKS);
            let mut at = [0i32; 8 * BLOCKS];
            let mut cell = [[zero; 6]; BLOCKS];
            for (k, c) in cell.iter_mut().enumerate().take(blocks) {
                let m = n + 8 * k;
                // SAFETY: the padding guarantees m + 8 ≤ soa.x.len()
                let dx = _mm256_sub_ps(_mm256_loadu_ps(soa.x.as_ptr().add(m)), x0);
                let dy = _mm256_sub_ps(_mm256_loadu_ps(soa.y.as_ptr().add(m)), y0);
                let dz = _mm256_sub_ps(_mm256_loadu_ps(soa.z.as_ptr().add(m)), z0);
                let px = _mm256_fmadd_ps(
                    rt[2],
                    dz,
                    _mm256_fmadd_ps(rt[1], dy, _mm256_mul_ps(rt[0], dx)),
                );
                let py = _mm256_fmadd_ps(
                    rt[5],
                    dz,
                    _mm256_fmadd_ps(rt[4], dy, _mm256_mul_ps(rt[3], dx)),
                );
                let pz = _mm256_fmadd_ps(
                    rt[8],
                    dz,
                    _mm256_fmadd_ps(rt[7], dy, _mm256_mul_ps(rt[6], dx)),
                );
                let ex = _mm256_sub_ps(px, ax);
                let ey = _mm256_sub_ps(py, ay);
                let u = _mm256_fmadd_ps(ey, dc1, _mm256_mul_ps(ex, dc0));
                let w = _mm256_fmadd_ps(ey, pc1, _mm256_mul_ps(ex, pc0));
                let rho = _mm256_sqrt_ps(_mm256_fmadd_ps(w, w, _mm256_mul_ps(u, u)));
                let den = _mm256_add_ps(rho, u);
                let t = _mm256_div_ps(w, den);
                let fi = _mm256_mul_ps(_mm256_sub_ps(t, t0), inv_dt);
                let fj = _mm256_mul_ps(_mm256_sub_ps(pz, mz0), inv_dz);
                let ok = _mm256_and_ps(
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GT_OQ>(den, _mm256_mul_ps(eps, rho)),
                        _mm256_and_ps(
                            _mm256_cmp_ps::<_CMP_GE_OQ>(fi, zero),
                            _mm256_cmp_ps::<_CMP_LT_OQ>(fi, imax),
                        ),
                    ),
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GE_OQ>(fj, zero),
                        _mm256_cmp_ps::<_CMP_LT_OQ>(fj, jmax),
                    ),
                );
                // clamp so every load stays in bounds (max/min return the second operand
                // for NaN input, i.e. a finite bound)
                let fic = _mm256_min_ps(_mm256_max_ps(fi, zero), icap);
                let fjc = _mm256_min_ps(_mm256_max_ps(fj, zero), jcap);
                let ii = _mm256_cvttps_epi32(fic);
                let jj = _mm256_cvttps_epi32(fjc);
                let a = _mm256_sub_ps(fi, _mm256_cvtepi32_ps(ii));
                let b = _mm256_sub_ps(fj, _mm256_cvtepi32_ps(jj));
                let idx = _mm256_slli_epi32::<2>(_mm256_add_epi32(_mm256_mullo_epi32(ii, nzv), jj));
                _mm256_storeu_si256(at.as_mut_ptr().add(8 * k).cast(), idx);
                *c = [a, b, rho, ex, ey, ok];
            }
            for (k, &[a, b, rho, ex, ey, ok]) in cell.iter().enumerate().take(blocks) {
                let m = n + 8 * k;
                let at = &at[8 * k..8 * k + 8];
                // The two corners (i, j) and (i, j + 1) of a lane's cell are adjacent
                // records, 8 consecutive f32 (r, g, r_θ/r, r_z twice): one unaligned
                // 256-bit load per lane and row, then an 8×8 transpose gives every field
                // of both corners for all 8 lanes. The same values as 16 gathers of
                // single fields, without them (a gather is microcoded on the x86 cores
                // this runs on). Row i + 1 starts 4·nz further.
                let [r00, g00, h00, z00, r01, g01, h01, z01] =
                    transpose(core::array::from_fn(|l| {
                        _mm256_loadu_ps(base.add(at[l] as usize))
                    }));
                let [r10, g10, h10, z10, r11, g11, h11, z11] =
                    transpose(core::array::from_fn(|l| {
                        _mm256_loadu_ps(base.add((at[l] + 4 * k_nz) as usize))
                    }));
                let lerp = |(v00, v01, v10, v11): (__m256, __m256, __m256, __m256)| {
                    let c0 = _mm256_fmadd_ps(b, _mm256_sub_ps(v01, v00), v00);
                    let c1 = _mm256_fmadd_ps(b, _mm256_sub_ps(v11, v10), v10);
                    _mm256_fmadd_ps(a, _mm256_sub_ps(c1, c0), c0)
                };
                let rr = lerp((r00, r01, r10, r11));
                let gmin = _mm256_min_ps(_mm256_min_ps(g00, g01), _mm256_min_ps(g10, g11));
                // g's sign bit marks coarse vertices; the depth uses |g|
                let abs = |v: __m256| _mm256_andnot_ps(sign, v);
                let gg = lerp((abs(g00), abs(g01), abs(g10), abs(g11)));
                let d = _mm256_mul_ps(_mm256_sub_ps(rho, rr), gg);
                let d = _mm256_blendv_ps(nan, d, ok);
                // precise (all corners g > 0): +g, else −g
                let precise = _mm256_cmp_ps::<_CMP_GT_OQ>(gmin, zero);
                let gs = _mm256_blendv_ps(_mm256_or_ps(gg, sign), gg, precise);
                // SAFETY: the padding guarantees m − off + 8 ≤ the outputs' lengths
                _mm256_storeu_ps(out.d.as_mut_ptr().add(m - off), d);
                _mm256_storeu_ps(out.g.as_mut_ptr().add(m - off), gs);
                // the normal only where a lane may be in contact
                let cand = _mm256_cmp_ps::<_CMP_LE_OQ>(d, near);
                if _mm256_movemask_ps(cand) != 0 {
                    let rth = lerp((h00, h01, h10, h11));
                    let rz = lerp((z00, z01, z10, z11));
                    // e − (r_θ/r)·e_θ − r_z·ẑ, e_θ = (e_y, −e_x)
                    let inv = _mm256_div_ps(one, rho);
                    let (e0, e1) = (_mm256_mul_ps(ex, inv), _mm256_mul_ps(ey, inv));
                    let nx = _mm256_fnmadd_ps(rth, e1, e0);
                    let ny = _mm256_fmadd_ps(rth, e0, e1);
                    let nzz = _mm256_sub_ps(zero, rz);
                    let l2 =
                        _mm256_fmadd_ps(nzz, nzz, _mm256_fmadd_ps(ny, ny, _mm256_mul_ps(nx, nx)));
                    let l = _mm256_div_ps(one, _mm256_sqrt_ps(l2));
                    _mm256_storeu_ps(out.nx.as_mut_ptr().add(m - off), _mm256_mul_ps(nx, l));
                    _mm256_storeu_ps(out.ny.as_mut_ptr().add(m - off), _mm256_mul_ps(ny, l));
                    _mm256_storeu_ps(out.nz.as_mut_ptr().add(m - off), _mm256_mul_ps(nzz, l));
                }
            }
            n += 8 * blocks;
        }
    }
}
