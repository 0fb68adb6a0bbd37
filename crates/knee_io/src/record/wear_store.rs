//! Per-cycle wear data inside a recording: the tibial grid nodes and each completed gait
//! cycle's [`NodeAccumulator`]s, stored as MCAP **attachments**, so `knee_sim wear RUN.mcap`
//! can compute wear, cross-shear and creep after the run.
//!
//! **Why attachments, not a topic.** The data is not a ROS message: no ROS tool
//! subscribes to it, it is large (one row per grid node) and written once per cycle.
//! An attachment keeps it out of the topic list `ros2 bag info` shows, needs no custom
//! `.msg`, is a top-level record (written between chunks and flushed at once, so a run
//! killed later keeps every completed cycle), and `mcap get attachment` extracts it as a
//! plain file.
//!
//! # Format, version 2 (written since 2026-12-20)
//!
//! Two kinds of attachment, media type `application/zstd`: each body is one zstd frame.
//! Decompressed, each starts with the 8 magic bytes `KSWEAR\0\x02`, a little-endian `u32`
//! header length and a JSON header of that length, followed by little-endian binary
//! arrays.
//!
//! 1. **`knee_sim/wear/grid.bin`**, once per recording, before the first cycle (log
//!    time: the first cycle's start). Header `{"format": "knee_sim/wear_grid",
//!    "version": 2, "nodes": N}`; then the columns `x_m`, `y_m`, `z_m` (node position on
//!    the insert, global frame), `area_m2` (node area projected on XZ), `thickness_m`
//!    (insert thickness Γ under the node) as N `f64` each, and `compartment` as N `u8`
//!    (0 medial, 1 lateral). Lossless.
//! 2. **`knee_sim/wear/cycle_NNNNNN.bin`** per completed cycle (cycle index from 0, six
//!    digits; log and create time: the cycle's end, ns of simulated time). Header:
//!
//!    ```text
//!    {"format": "knee_sim/wear_cycle", "version": 2, "cycle": 3,
//!     "t_start_s": 3.3, "t_end_s": 4.4, "nodes": N, "contact_nodes": M,
//!     "grid_crc32": …,            CRC-32 of the decompressed grid attachment
//!     "encoding": "quantized",    or "exact"
//!     "predictor": "lattice",     or "previous"
//!     "columns": ["sliding_m", "pressure_sliding_pa_m", "work_j", "work_cos2_j",
//!                 "work_sin2_j", "contact_time_s", "pressure_time_pa_s"],
//!     "quanta": [q₀, …, q₆]}      one per column, in the column's unit
//!    ```
//!
//!    Then a bit mask of ⌈N/8⌉ bytes (node k is bit k mod 8 of byte k div 8): the nodes
//!    with any non-zero accumulator (the M nodes that were in contact; the others are
//!    all zero). Then the seven columns, each with one value per contact node in grid
//!    order: Σ|Δs| [m], Σσ·|Δs| [Pa·m], Σ|F||Δs| [J] and its ·cos 2φ, ·sin 2φ parts [J],
//!    Σ Δt_c [s], Σ σ·Δt_c [Pa·s].
//!    - `"exact"`: M `f64`, lossless.
//!    - `"quantized"` (the default): the value v is stored as the integer n = round(v/q)
//!      with q = 2⁻²⁰ × the column's largest |v| in the cycle (q = 0: the column is all
//!      zero), so every value is within q/2 = 2⁻²¹ ≈ 4.8·10⁻⁷ of the column's largest
//!      value: five times finer than the integrator's relative error tolerance
//!      (5·10⁻⁶), which bounds how well the accumulators are known in the first place.
//!      n is written as the difference from a prediction, zigzag-mapped and LEB128
//!      varint-coded. The prediction is the Lorenzo predictor on the grid's XZ lattice,
//!      n(i−1, j) + n(i, j−1) − n(i−1, j−1), using only neighbours earlier in grid order
//!      (absent or later ones count 0) when the node positions form a lattice
//!      (`"lattice"`), else the previous node's n (`"previous"`). The reader derives
//!      the same lattice from the grid attachment's positions.
//!
//! Size at the default 0.4 mm grid (23,390 nodes, 6,400–6,700 in contact): 87–91 kB
//! per cycle quantized, 337–350 kB exact, and the grid once, 294 kB (the JSON of version 1 was
//! 3.4 MB per cycle). `record.wear_encoding` chooses; `knee_sim wear` reads both, and
//! version 1 (`knee_sim/wear/cycle_NNNNNN.json`, `application/json`: one JSON object
//! with the node and accumulator columns, every cycle) from older recordings.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{op, Record};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::reader::{bad, damage_message, open_scanner};
use super::{bag, Recorder};
use crate::error::{Error, Result};
use knee_core::anatomy::Condyle;
use knee_core::limits;
use knee_core::wear::{NodeAccumulator, WearNode};

/// Prefix of the per-cycle attachment names.
pub const WEAR_ATTACHMENT_PREFIX: &str = "knee_sim/wear/cycle_";
/// Name of the grid attachment.
pub const WEAR_GRID_ATTACHMENT: &str = "knee_sim/wear/grid.bin";
/// Media type of the attachments (version 2).
pub const WEAR_MEDIA_TYPE: &str = "application/zstd";
/// The `format` field of the cycle attachments.
pub const WEAR_FORMAT: &str = "knee_sim/wear_cycle";
/// The `format` field of the grid attachment.
pub const WEAR_GRID_FORMAT: &str = "knee_sim/wear_grid";
/// The version this build writes (it reads 1 and 2).
pub const WEAR_FORMAT_VERSION: u32 = 2;

const MAGIC: &[u8; 8] = b"KSWEAR\x00\x02";
/// q = 2^-QUANTUM_BITS × the column's largest |value|.
const QUANTUM_BITS: i32 = 20;
/// zstd level of the grid (once per recording: level 19 makes it 294 kB instead of
/// 341 kB at level 3, for about 0.2 s).
const ZSTD_LEVEL_GRID: i32 = 19;
/// zstd level of the cycles: their varints compress to the same size at level 3 as at
/// level 19 (86.5 kB at 0.4 mm), in 0.5 ms instead of 37 ms per cycle.
const ZSTD_LEVEL_CYCLE: i32 = 3;
/// The accumulator columns, in storage order.
pub const WEAR_COLUMNS: [&str; 7] = [
    "sliding_m",
    "pressure_sliding_pa_m",
    "work_j",
    "work_cos2_j",
    "work_sin2_j",
    "contact_time_s",
    "pressure_time_pa_s",
];

/// How the per-cycle accumulators are stored (`record.wear_encoding`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WearEncoding {
    /// Integers on a step of 2⁻²⁰ × each column's largest value, predicted from the
    /// neighbouring nodes and varint-coded (≈ 90 kB per cycle at 0.4 mm).
    #[default]
    Quantized,
    /// The `f64` values, lossless (≈ 340 kB per cycle at 0.4 mm).
    Exact,
}

/// Attachment name of cycle `cycle`.
pub fn wear_attachment_name(cycle: usize) -> String {
    format!("{WEAR_ATTACHMENT_PREFIX}{cycle:06}.bin")
}

/// One completed cycle's wear data as read back from a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct WearCycle {
    /// Cycle index, from 0.
    pub cycle: usize,
    /// Start time of the cycle [s].
    pub t_start: f64,
    /// End time of the cycle [s].
    pub t_end: f64,
    /// The grid nodes, in grid order (shared by the cycles of a recording).
    pub nodes: Arc<Vec<WearNode>>,
    /// The cycle's accumulators, one per node.
    pub accumulators: Vec<NodeAccumulator>,
}

/// The wear cycles of a recording.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WearRecording {
    /// The cycles found, ordered by cycle index (a cycle stored twice: the later one).
    pub cycles: Vec<WearCycle>,
    /// Set when the file is damaged or truncated after the cycles found: what happened
    /// and where (the cycles before the damage are complete and usable).
    pub warning: Option<String>,
}

fn column(a: &NodeAccumulator, c: usize) -> f64 {
    match c {
        0 => a.sliding,
        1 => a.pressure_sliding,
        2 => a.work,
        3 => a.work_cos2,
        4 => a.work_sin2,
        5 => a.contact_time,
        _ => a.pressure_time,
    }
}

fn column_mut(a: &mut NodeAccumulator, c: usize) -> &mut f64 {
    match c {
        0 => &mut a.sliding,
        1 => &mut a.pressure_sliding,
        2 => &mut a.work,
        3 => &mut a.work_cos2,
        4 => &mut a.work_sin2,
        5 => &mut a.contact_time,
        _ => &mut a.pressure_time,
    }
}

/// No neighbour.
const NONE: u32 = u32::MAX;

/// Which earlier nodes a node's quantised value is predicted from.
#[derive(Debug, Clone, PartialEq)]
enum Predictor {
    /// Per node, the grid indices of its (i−1, j), (i, j−1) and (i−1, j−1) neighbours
    /// on the XZ lattice when they come earlier in grid order, else [`NONE`].
    Lattice(Vec<[u32; 3]>),
    /// The previous node in grid order.
    Previous,
}

impl Predictor {
    fn name(&self) -> &'static str {
        match self {
            Predictor::Lattice(_) => "lattice",
            Predictor::Previous => "previous",
        }
    }

    /// The prediction of node `k` from the values `n` of the nodes before it.
    #[inline]
    fn predict(&self, n: &[i64], k: usize) -> i64 {
        match self {
            Predictor::Lattice(nb) => {
                let v = |m: u32| if m == NONE { 0 } else { n[m as usize] };
                let [w, s, sw] = nb[k];
                // wrapping: a damaged body may hold any residuals; the writer's values
                // are within ±2²⁰, far from overflow
                v(w).wrapping_add(v(s)).wrapping_sub(v(sw))
            }
            Predictor::Previous => {
                if k == 0 {
                    0
                } else {
                    n[k - 1]
                }
            }
        }
    }

    /// The lattice predictor when the nodes' XZ positions lie on a regular lattice
    /// (within 0.1 % of its spacing, one node per lattice point), else the previous-node
    /// predictor. A pure function of the positions, so writer and reader agree.
    fn for_nodes(nodes: &[WearNode]) -> Predictor {
        let step = |f: fn(&WearNode) -> f64| {
            nodes
                .windows(2)
                .map(|w| (f(&w[1]) - f(&w[0])).abs())
                .filter(|d| *d > 1e-9)
                .fold(f64::INFINITY, f64::min)
        };
        let (hx, hz) = (step(|n| n.position.x), step(|n| n.position.z));
        if !(hx.is_finite() && hz.is_finite()) {
            return Predictor::Previous;
        }
        let x0 = nodes
            .iter()
            .map(|n| n.position.x)
            .fold(f64::INFINITY, f64::min);
        let z0 = nodes
            .iter()
            .map(|n| n.position.z)
            .fold(f64::INFINITY, f64::min);
        let mut at: HashMap<(i64, i64), u32> = HashMap::with_capacity(nodes.len());
        let mut ij = Vec::with_capacity(nodes.len());
        for (k, n) in nodes.iter().enumerate() {
            let (fi, fj) = ((n.position.x - x0) / hx, (n.position.z - z0) / hz);
            let (i, j) = (fi.round(), fj.round());
            if (fi - i).abs() > 1e-3 || (fj - j).abs() > 1e-3 || i > 1e7 || j > 1e7 {
                return Predictor::Previous;
            }
            let key = (i as i64, j as i64);
            if at.insert(key, k as u32).is_some() {
                return Predictor::Previous;
            }
            ij.push(key);
        }
        let nb = ij
            .iter()
            .enumerate()
            .map(|(k, &(i, j))| {
                let get = |di: i64, dj: i64| match at.get(&(i + di, j + dj)) {
                    Some(&m) if (m as usize) < k => m,
                    _ => NONE,
                };
                [get(-1, 0), get(0, -1), get(-1, -1)]
            })
            .collect();
        Predictor::Lattice(nb)
    }
}

/// The grid of a recording's wear data, as written or read back.
#[derive(Debug, Clone, PartialEq)]
pub struct WearGrid {
    /// The nodes, in grid order.
    pub nodes: Arc<Vec<WearNode>>,
    /// CRC-32 of the decompressed grid attachment.
    pub crc32: u32,
    predictor: Predictor,
}

#[derive(Serialize, Deserialize)]
struct GridHeader {
    format: String,
    version: u32,
    nodes: usize,
}

#[derive(Serialize, Deserialize)]
struct CycleHeader {
    format: String,
    version: u32,
    cycle: usize,
    t_start_s: f64,
    t_end_s: f64,
    nodes: usize,
    contact_nodes: usize,
    grid_crc32: u32,
    encoding: WearEncoding,
    predictor: String,
    columns: Vec<String>,
    quanta: Vec<f64>,
}

fn frame(header: &impl Serialize, payload: &[u8]) -> Vec<u8> {
    let h = serde_json::to_vec(header).expect("a header serialises");
    let mut raw = Vec::with_capacity(12 + h.len() + payload.len());
    raw.extend_from_slice(MAGIC);
    raw.extend_from_slice(&(h.len() as u32).to_le_bytes());
    raw.extend_from_slice(&h);
    raw.extend_from_slice(payload);
    raw
}

fn compress(raw: &[u8], level: i32, what: &str) -> Result<Vec<u8>> {
    zstd::bulk::compress(raw, level).map_err(|e| Error::Record {
        path: what.to_string(),
        message: format!("cannot compress: {e}"),
    })
}

/// Decompress a body (bounded by [`limits::MCAP_RECORD`]) and split it into its JSON
/// header and its binary payload.
fn unframe<'a, H: serde::de::DeserializeOwned>(
    raw: &'a [u8],
    what: &str,
) -> std::result::Result<(H, &'a [u8]), String> {
    if raw.len() < 12 || &raw[..8] != MAGIC {
        return Err(format!("{what}: not knee_sim wear data (no KSWEAR magic)"));
    }
    let len = u32::from_le_bytes(raw[8..12].try_into().expect("4 bytes")) as usize;
    let body = &raw[12..];
    if len > body.len() {
        return Err(format!(
            "{what}: the header claims {len} bytes, {} follow",
            body.len()
        ));
    }
    let h: H = serde_json::from_slice(&body[..len])
        .map_err(|e| format!("{what}: the header does not read: {e}"))?;
    Ok((h, &body[len..]))
}

fn decompress(bytes: &[u8], what: &str) -> std::result::Result<Vec<u8>, String> {
    let limit = limits::MCAP_RECORD.bytes;
    let mut out = Vec::new();
    zstd::stream::read::Decoder::new(bytes)
        .and_then(|d| d.take(limit + 1).read_to_end(&mut out))
        .map_err(|e| format!("{what}: not a zstd frame: {e}"))?;
    if out.len() as u64 > limit {
        return Err(format!(
            "{what}: decompresses to more than {}",
            limits::human(limit)
        ));
    }
    Ok(out)
}

fn check_format(
    what: &str,
    format: &str,
    version: u32,
    want: &str,
) -> std::result::Result<(), String> {
    if format != want {
        return Err(format!("{what}: format `{format}`, expected `{want}`"));
    }
    if version != WEAR_FORMAT_VERSION {
        return Err(format!(
            "{what}: format version {version}, this build reads versions 1 and \
             {WEAR_FORMAT_VERSION}"
        ));
    }
    Ok(())
}

/// The grid attachment's body and the grid it describes.
pub fn encode_wear_grid(nodes: &[WearNode]) -> Result<(Vec<u8>, WearGrid)> {
    let mut payload = Vec::with_capacity(nodes.len() * 41);
    let cols: [fn(&WearNode) -> f64; 5] = [
        |n| n.position.x,
        |n| n.position.y,
        |n| n.position.z,
        |n| n.area,
        |n| n.thickness,
    ];
    for f in cols {
        for n in nodes {
            payload.extend_from_slice(&f(n).to_le_bytes());
        }
    }
    payload.extend(nodes.iter().map(|n| n.condyle.index() as u8));
    let raw = frame(
        &GridHeader {
            format: WEAR_GRID_FORMAT.into(),
            version: WEAR_FORMAT_VERSION,
            nodes: nodes.len(),
        },
        &payload,
    );
    let grid = WearGrid {
        nodes: Arc::new(nodes.to_vec()),
        crc32: crc32fast::hash(&raw),
        predictor: Predictor::for_nodes(nodes),
    };
    Ok((compress(&raw, ZSTD_LEVEL_GRID, WEAR_GRID_ATTACHMENT)?, grid))
}

/// Decode a grid attachment body; `what` names it in errors.
pub fn decode_wear_grid(bytes: &[u8], what: &str) -> std::result::Result<WearGrid, String> {
    let raw = decompress(bytes, what)?;
    let (h, p): (GridHeader, _) = unframe(&raw, what)?;
    check_format(what, &h.format, h.version, WEAR_GRID_FORMAT)?;
    let n = h.nodes;
    if Some(p.len()) != n.checked_mul(41) {
        return Err(format!(
            "{what}: {} bytes of columns for {n} nodes, expected {}",
            p.len(),
            n.saturating_mul(41)
        ));
    }
    let f = |c: usize, k: usize| {
        let o = (c * n + k) * 8;
        f64::from_le_bytes(p[o..o + 8].try_into().expect("8 bytes"))
    };
    let mut nodes = Vec::with_capacity(n);
    for k in 0..n {
        let condyle = match p[5 * n * 8 + k] {
            0 => Condyle::Medial,
            1 => Condyle::Lateral,
            c => {
                return Err(format!(
                    "{what}: compartment of node {k} is {c}, allowed: 0 (medial) or 1 (lateral)"
                ))
            }
        };
        nodes.push(WearNode {
            position: Vector3::new(f(0, k), f(1, k), f(2, k)),
            area: f(3, k),
            thickness: f(4, k),
            condyle,
        });
    }
    let predictor = Predictor::for_nodes(&nodes);
    Ok(WearGrid {
        nodes: Arc::new(nodes),
        crc32: crc32fast::hash(&raw),
        predictor,
    })
}

fn push_varint(out: &mut Vec<u8>, v: i64) {
    let mut z = ((v << 1) ^ (v >> 63)) as u64;
    while z >= 0x80 {
        out.push((z as u8) | 0x80);
        z >>= 7;
    }
    out.push(z as u8);
}

fn read_varint(p: &[u8], at: &mut usize) -> Option<i64> {
    let mut z = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *p.get(*at)?;
        *at += 1;
        z |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            return Some((z >> 1) as i64 ^ -((z & 1) as i64));
        }
    }
    None
}

/// The body of cycle `cycle`'s attachment (`t_start`..`t_end` [s]): the accumulators
/// `acc` of the nodes of `grid` (same order), stored as `encoding` says.
pub fn encode_wear_cycle(
    cycle: usize,
    t_start: f64,
    t_end: f64,
    grid: &WearGrid,
    acc: &[NodeAccumulator],
    encoding: WearEncoding,
) -> Result<Vec<u8>> {
    let name = wear_attachment_name(cycle);
    let err = |message: String| Error::Record {
        path: name.clone(),
        message,
    };
    let n = grid.nodes.len();
    if acc.len() != n {
        return Err(err(format!(
            "{n} nodes but {} accumulators; they must match one to one",
            acc.len()
        )));
    }
    let contact: Vec<bool> = acc
        .iter()
        .map(|a| (0..7).any(|c| column(a, c) != 0.0))
        .collect();
    let mut payload = vec![0u8; n.div_ceil(8)];
    for (k, _) in contact.iter().enumerate().filter(|(_, c)| **c) {
        payload[k / 8] |= 1 << (k % 8);
    }
    let mut quanta = vec![0.0; 7];
    let mut q_int = vec![0i64; n];
    for c in 0..7 {
        let vals = acc
            .iter()
            .zip(&contact)
            .filter(|(_, c)| **c)
            .map(|(a, _)| column(a, c));
        if let Some(v) = vals.clone().find(|v| !v.is_finite()) {
            return Err(err(format!("column {} holds {v}", WEAR_COLUMNS[c])));
        }
        match encoding {
            WearEncoding::Exact => {
                for v in vals {
                    payload.extend_from_slice(&v.to_le_bytes());
                }
            }
            WearEncoding::Quantized => {
                let max = vals.fold(0.0f64, |m, v| m.max(v.abs()));
                let q = max * 2f64.powi(-QUANTUM_BITS);
                quanta[c] = q;
                for (k, a) in acc.iter().enumerate() {
                    q_int[k] = if contact[k] && q > 0.0 {
                        (column(a, c) / q).round() as i64
                    } else {
                        0
                    };
                }
                for k in (0..n).filter(|&k| contact[k]) {
                    push_varint(&mut payload, q_int[k] - grid.predictor.predict(&q_int, k));
                }
            }
        }
    }
    let raw = frame(
        &CycleHeader {
            format: WEAR_FORMAT.into(),
            version: WEAR_FORMAT_VERSION,
            cycle,
            t_start_s: t_start,
            t_end_s: t_end,
            nodes: n,
            contact_nodes: contact.iter().filter(|c| **c).count(),
            grid_crc32: grid.crc32,
            encoding,
            predictor: grid.predictor.name().into(),
            columns: WEAR_COLUMNS.iter().map(|s| s.to_string()).collect(),
            quanta,
        },
        &payload,
    );
    compress(&raw, ZSTD_LEVEL_CYCLE, &name)
}

/// Decode a cycle attachment body (version 2) against the recording's `grid`; `what`
/// names it in errors.
pub fn decode_wear_cycle(
    bytes: &[u8],
    grid: &WearGrid,
    what: &str,
) -> std::result::Result<WearCycle, String> {
    let raw = decompress(bytes, what)?;
    let (h, p): (CycleHeader, _) = unframe(&raw, what)?;
    check_format(what, &h.format, h.version, WEAR_FORMAT)?;
    let n = grid.nodes.len();
    if h.nodes != n || h.grid_crc32 != grid.crc32 {
        return Err(format!(
            "{what}: written for a grid of {} nodes (CRC {:08x}), the recording's grid has \
             {n} (CRC {:08x})",
            h.nodes, h.grid_crc32, grid.crc32
        ));
    }
    if h.columns != WEAR_COLUMNS || h.quanta.len() != 7 {
        return Err(format!(
            "{what}: columns {:?}, expected {WEAR_COLUMNS:?} with one quantum each",
            h.columns
        ));
    }
    if h.predictor != grid.predictor.name() {
        return Err(format!(
            "{what}: predictor `{}`, the grid gives `{}`",
            h.predictor,
            grid.predictor.name()
        ));
    }
    let mask_len = n.div_ceil(8);
    if p.len() < mask_len {
        return Err(format!("{what}: truncated in the contact mask"));
    }
    let contact: Vec<bool> = (0..n).map(|k| p[k / 8] & (1 << (k % 8)) != 0).collect();
    let m = contact.iter().filter(|c| **c).count();
    if m != h.contact_nodes {
        return Err(format!(
            "{what}: the mask marks {m} contact nodes, the header {}",
            h.contact_nodes
        ));
    }
    let mut acc = vec![NodeAccumulator::default(); n];
    let mut at = mask_len;
    let mut q_int = vec![0i64; n];
    for (c, name) in WEAR_COLUMNS.iter().enumerate() {
        match h.encoding {
            WearEncoding::Exact => {
                if p.len() < at + 8 * m {
                    return Err(format!("{what}: truncated in column {}", name));
                }
                for k in (0..n).filter(|&k| contact[k]) {
                    *column_mut(&mut acc[k], c) =
                        f64::from_le_bytes(p[at..at + 8].try_into().expect("8 bytes"));
                    at += 8;
                }
            }
            WearEncoding::Quantized => {
                let q = h.quanta[c];
                if !(q.is_finite() && q >= 0.0) {
                    return Err(format!("{what}: quantum {q} of column {}", name));
                }
                for k in (0..n).filter(|&k| contact[k]) {
                    let r = read_varint(p, &mut at).ok_or_else(|| {
                        format!("{what}: truncated or damaged in column {}", name)
                    })?;
                    q_int[k] = grid.predictor.predict(&q_int, k).wrapping_add(r);
                    *column_mut(&mut acc[k], c) = q_int[k] as f64 * q;
                }
            }
        }
    }
    if at != p.len() {
        return Err(format!(
            "{what}: {} bytes follow the last column",
            p.len() - at
        ));
    }
    Ok(WearCycle {
        cycle: h.cycle,
        t_start: h.t_start_s,
        t_end: h.t_end_s,
        nodes: grid.nodes.clone(),
        accumulators: acc,
    })
}

/// Writes a recording's wear data: the grid with the first cycle, then one attachment
/// per cycle.
#[derive(Debug)]
pub struct WearWriter {
    encoding: WearEncoding,
    grid: Option<WearGrid>,
}

impl WearWriter {
    /// A writer that stores the accumulators as `encoding` says.
    pub fn new(encoding: WearEncoding) -> Self {
        WearWriter {
            encoding,
            grid: None,
        }
    }

    /// Store one completed cycle (`t_start`..`t_end` [s]): the grid `nodes` (written
    /// with the first cycle; later cycles must have the same nodes) and the cycle's
    /// accumulators `acc` (same order). Waits until it is written.
    pub fn record(
        &mut self,
        recorder: &Recorder,
        cycle: usize,
        t_start: f64,
        t_end: f64,
        nodes: &[WearNode],
        acc: &[NodeAccumulator],
    ) -> Result<()> {
        let ns = |t: f64| (t.max(0.0) * 1e9).round() as u64;
        let grid = match &self.grid {
            Some(g) if g.nodes.as_slice() == nodes => g,
            Some(_) => {
                return Err(Error::Record {
                    path: wear_attachment_name(cycle),
                    message: "the wear grid changed during the recording; one recording \
                              holds one grid"
                        .into(),
                })
            }
            None => {
                let (body, grid) = encode_wear_grid(nodes)?;
                recorder.attach(ns(t_start), WEAR_GRID_ATTACHMENT, WEAR_MEDIA_TYPE, body)?;
                self.grid.insert(grid)
            }
        };
        let body = encode_wear_cycle(cycle, t_start, t_end, grid, acc, self.encoding)?;
        recorder.attach(
            ns(t_end),
            &wear_attachment_name(cycle),
            WEAR_MEDIA_TYPE,
            body,
        )
    }
}

/// Version 1 (JSON) of a cycle attachment, as recordings before 2026-12-20 hold it.
#[derive(Deserialize)]
struct CycleFileV1 {
    format: String,
    version: u32,
    cycle: usize,
    t_start_s: f64,
    t_end_s: f64,
    x_m: Vec<f64>,
    y_m: Vec<f64>,
    z_m: Vec<f64>,
    area_m2: Vec<f64>,
    thickness_m: Vec<f64>,
    compartment: Vec<u8>,
    sliding_m: Vec<f64>,
    pressure_sliding_pa_m: Vec<f64>,
    work_j: Vec<f64>,
    work_cos2_j: Vec<f64>,
    work_sin2_j: Vec<f64>,
    contact_time_s: Vec<f64>,
    pressure_time_pa_s: Vec<f64>,
}

/// Decode a version-1 (JSON) cycle attachment body; `what` names it in errors.
pub fn decode_wear_cycle_v1(bytes: &[u8], what: &str) -> std::result::Result<WearCycle, String> {
    let f: CycleFileV1 =
        serde_json::from_slice(bytes).map_err(|e| format!("{what}: not a wear cycle: {e}"))?;
    if f.format != WEAR_FORMAT {
        return Err(format!(
            "{what}: format `{}`, expected `{WEAR_FORMAT}`",
            f.format
        ));
    }
    if f.version != 1 {
        return Err(format!(
            "{what}: format version {} in a .json attachment, which is version 1",
            f.version
        ));
    }
    let n = f.x_m.len();
    let lens = [
        ("y_m", f.y_m.len()),
        ("z_m", f.z_m.len()),
        ("area_m2", f.area_m2.len()),
        ("thickness_m", f.thickness_m.len()),
        ("compartment", f.compartment.len()),
        ("sliding_m", f.sliding_m.len()),
        ("pressure_sliding_pa_m", f.pressure_sliding_pa_m.len()),
        ("work_j", f.work_j.len()),
        ("work_cos2_j", f.work_cos2_j.len()),
        ("work_sin2_j", f.work_sin2_j.len()),
        ("contact_time_s", f.contact_time_s.len()),
        ("pressure_time_pa_s", f.pressure_time_pa_s.len()),
    ];
    if let Some((k, l)) = lens.iter().find(|(_, l)| *l != n) {
        return Err(format!(
            "{what}: column `{k}` has {l} entries, `x_m` has {n}"
        ));
    }
    if let Some(i) = f.compartment.iter().position(|&c| c > 1) {
        return Err(format!(
            "{what}: compartment of node {i} is {}, allowed: 0 (medial) or 1 (lateral)",
            f.compartment[i]
        ));
    }
    let nodes = (0..n)
        .map(|i| WearNode {
            position: Vector3::new(f.x_m[i], f.y_m[i], f.z_m[i]),
            area: f.area_m2[i],
            thickness: f.thickness_m[i],
            condyle: if f.compartment[i] == 0 {
                Condyle::Medial
            } else {
                Condyle::Lateral
            },
        })
        .collect();
    let accumulators = (0..n)
        .map(|i| NodeAccumulator {
            sliding: f.sliding_m[i],
            pressure_sliding: f.pressure_sliding_pa_m[i],
            work: f.work_j[i],
            work_cos2: f.work_cos2_j[i],
            work_sin2: f.work_sin2_j[i],
            contact_time: f.contact_time_s[i],
            pressure_time: f.pressure_time_pa_s[i],
        })
        .collect();
    Ok(WearCycle {
        cycle: f.cycle,
        t_start: f.t_start_s,
        t_end: f.t_end_s,
        nodes: Arc::new(nodes),
        accumulators,
    })
}

/// Every wear cycle stored in a recording (an `.mcap` file or a rosbag2 folder), in
/// either format version.
///
/// Not MCAP, or a wear attachment that does not decode: an [`Error::BadRecording`].
/// A file truncated or damaged after some cycles: those cycles, and
/// [`WearRecording::warning`] saying where the damage is (attachments are top-level
/// records, so they survive a crash that loses the chunk being written).
pub fn read_wear_cycles(path: impl AsRef<Path>) -> Result<WearRecording> {
    let path = path.as_ref();
    let files: Vec<PathBuf> = if path.is_dir() {
        bag::bag_files(path)?
    } else {
        vec![path.to_path_buf()]
    };
    let mut out = WearRecording::default();
    let mut grid: Option<WearGrid> = None;
    for file in &files {
        let mut scanner = open_scanner(file)?;
        loop {
            let rec = match scanner.next_record() {
                Ok(Some(r)) => r,
                Ok(None) => {
                    if !scanner.footer_seen() {
                        out.warning = Some(format!(
                            "{}: truncated at byte {} (no MCAP footer: the recording was not \
                             closed); the cycles before it are complete",
                            file.display(),
                            scanner.len()
                        ));
                    }
                    break;
                }
                Err(e) => {
                    out.warning = Some(format!(
                        "{}: {}",
                        file.display(),
                        damage_message(&e, scanner.len(), file)
                    ));
                    break;
                }
            };
            if rec.opcode != op::ATTACHMENT {
                continue;
            }
            let (name, data) = match mcap::parse_record(op::ATTACHMENT, &rec.body) {
                Ok(Record::Attachment { header, data, .. }) => (header.name, data),
                _ => {
                    return Err(bad(
                        file,
                        format!(
                            "damaged: the attachment at byte {} does not parse",
                            rec.offset
                        ),
                    ))
                }
            };
            let what = format!("attachment {name} at byte {}", rec.offset);
            if name == WEAR_GRID_ATTACHMENT {
                grid = Some(decode_wear_grid(&data, &what).map_err(|m| bad(file, m))?);
                continue;
            }
            if !name.starts_with(WEAR_ATTACHMENT_PREFIX) {
                continue;
            }
            let c = if name.ends_with(".json") {
                decode_wear_cycle_v1(&data, &what)
            } else {
                match &grid {
                    Some(g) => decode_wear_cycle(&data, g, &what),
                    None => Err(format!(
                        "{what} comes before any {WEAR_GRID_ATTACHMENT}, which holds its \
                         nodes: the grid was lost or the recording was not written by knee_sim"
                    )),
                }
            }
            .map_err(|m| bad(file, m))?;
            out.cycles.retain(|x| x.cycle != c.cycle);
            out.cycles.push(c);
        }
    }
    out.cycles.sort_by_key(|c| c.cycle);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(x: f64, z: f64, condyle: Condyle) -> WearNode {
        WearNode {
            position: Vector3::new(x, 0.01 + 0.1 * x * x, z),
            area: 1.6e-7,
            thickness: 0.008,
            condyle,
        }
    }

    /// A 0.4 mm lattice of two compartments (rows of constant x, z increasing; rows of
    /// different lengths), with smooth, odd-valued accumulators on a patch of it.
    fn lattice_case() -> (Vec<WearNode>, Vec<NodeAccumulator>) {
        let h = 4e-4;
        let mut nodes = Vec::new();
        for (cz, c) in [(-0.02, Condyle::Medial), (0.02, Condyle::Lateral)] {
            for i in -20i32..=20 {
                let half = 30 - (i.abs() / 2);
                for j in -half..=half {
                    nodes.push(node(i as f64 * h, cz + j as f64 * h, c));
                }
            }
        }
        let acc = nodes
            .iter()
            .map(|n| {
                let (x, z) = (n.position.x, n.position.z.abs() - 0.02);
                let r2 = (x * x + z * z) / 4e-5;
                if r2 >= 1.0 {
                    return NodeAccumulator::default();
                }
                let p = 2e7 * (1.0 - r2) + 1.0 / 3.0;
                NodeAccumulator {
                    sliding: 0.01 + x,
                    pressure_sliding: p * (0.01 + x),
                    work: 0.3 * (1.0 - r2).sqrt(),
                    work_cos2: -0.1 * x / 3e-3,
                    work_sin2: 0.0,
                    contact_time: 0.4 + z,
                    pressure_time: p * 0.4,
                }
            })
            .collect();
        (nodes, acc)
    }

    #[test]
    fn exact_encoding_round_trips_bit_for_bit() {
        let (nodes, acc) = lattice_case();
        let (gbody, grid) = encode_wear_grid(&nodes).unwrap();
        assert_eq!(grid.predictor.name(), "lattice");
        let g = decode_wear_grid(&gbody, "grid").unwrap();
        assert_eq!(g, grid);
        assert_eq!(*g.nodes, nodes);
        let body = encode_wear_cycle(7, 7.7, 8.8, &grid, &acc, WearEncoding::Exact).unwrap();
        let c = decode_wear_cycle(&body, &g, "t").unwrap();
        assert_eq!((c.cycle, c.t_start, c.t_end), (7, 7.7, 8.8));
        assert_eq!(c.accumulators, acc);
        assert_eq!(wear_attachment_name(7), "knee_sim/wear/cycle_000007.bin");
    }

    #[test]
    fn quantized_encoding_is_within_its_stated_bound_and_exact_for_zeros() {
        let (nodes, acc) = lattice_case();
        let (_, grid) = encode_wear_grid(&nodes).unwrap();
        let body = encode_wear_cycle(0, 0.0, 1.1, &grid, &acc, WearEncoding::Quantized).unwrap();
        let c = decode_wear_cycle(&body, &grid, "t").unwrap();
        for (col, name) in WEAR_COLUMNS.iter().enumerate() {
            let max = acc.iter().map(|a| column(a, col).abs()).fold(0.0, f64::max);
            let bound = max * 2f64.powi(-21) * (1.0 + 1e-12);
            for (a, b) in acc.iter().zip(&c.accumulators) {
                let (x, y) = (column(a, col), column(b, col));
                assert!((x - y).abs() <= bound, "{name}: {x} vs {y}");
                if x == 0.0 {
                    assert_eq!(y, 0.0, "zeros stay zero");
                }
            }
        }
        // an all-zero column (no sliding work in sin 2φ) and the non-contact nodes
        assert!(c.accumulators.iter().all(|a| a.work_sin2 == 0.0));
        let off = acc.iter().position(|a| a.contact_time == 0.0).unwrap();
        assert_eq!(c.accumulators[off], NodeAccumulator::default());
    }

    #[test]
    fn the_lattice_predictor_pays_and_a_non_lattice_grid_still_round_trips() {
        let (nodes, acc) = lattice_case();
        let (_, lattice) = encode_wear_grid(&nodes).unwrap();
        let mut previous = lattice.clone();
        previous.predictor = Predictor::Previous;
        let q = WearEncoding::Quantized;
        let a = encode_wear_cycle(0, 0.0, 1.0, &lattice, &acc, q).unwrap();
        let b = encode_wear_cycle(0, 0.0, 1.0, &previous, &acc, q).unwrap();
        assert!(
            a.len() < b.len(),
            "lattice {} vs previous {}",
            a.len(),
            b.len()
        );
        // scattered nodes: the previous-node predictor, same values decoded
        let mut scattered = nodes.clone();
        scattered[3].position.x += 1.3e-4;
        let (gb, g) = encode_wear_grid(&scattered).unwrap();
        assert_eq!(g.predictor.name(), "previous");
        let g2 = decode_wear_grid(&gb, "g").unwrap();
        let body = encode_wear_cycle(0, 0.0, 1.0, &g, &acc, q).unwrap();
        let c = decode_wear_cycle(&body, &g2, "t").unwrap();
        let c0 = decode_wear_cycle(&a, &lattice, "t").unwrap();
        assert_eq!(c.accumulators, c0.accumulators);
    }

    #[test]
    fn decoding_rejects_foreign_damaged_and_mismatched_bodies() {
        let (nodes, acc) = lattice_case();
        let (_, grid) = encode_wear_grid(&nodes).unwrap();
        assert!(encode_wear_cycle(0, 0.0, 1.0, &grid, &acc[1..], WearEncoding::Exact).is_err());
        let mut nan = acc.clone();
        nan[0].work = f64::NAN;
        let e = encode_wear_cycle(0, 0.0, 1.0, &grid, &nan, WearEncoding::Quantized).unwrap_err();
        assert!(e.to_string().contains("work_j"), "{e}");
        let body = encode_wear_cycle(0, 0.0, 1.0, &grid, &acc, WearEncoding::Quantized).unwrap();
        let e = decode_wear_cycle(b"{\"format\":", &grid, "x").unwrap_err();
        assert!(e.contains("not a zstd frame"), "{e}");
        // another grid
        let (_, other) = encode_wear_grid(&nodes[1..]).unwrap();
        let e = decode_wear_cycle(&body, &other, "x").unwrap_err();
        assert!(e.contains("grid"), "{e}");
        // a cut payload
        let raw = decompress(&body, "x").unwrap();
        let cut = zstd::bulk::compress(&raw[..raw.len() - 3], 1).unwrap();
        let e = decode_wear_cycle(&cut, &grid, "x").unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        // a grid body that is a cycle body
        let e = decode_wear_grid(&body, "x").unwrap_err();
        assert!(e.contains("expected `knee_sim/wear_grid`"), "{e}");
        // a bad compartment in the grid
        let (gb, _) = encode_wear_grid(&nodes).unwrap();
        let mut raw = decompress(&gb, "g").unwrap();
        let last = raw.len() - 1;
        raw[last] = 5;
        let e = decode_wear_grid(&zstd::bulk::compress(&raw, 1).unwrap(), "g").unwrap_err();
        assert!(e.contains("allowed: 0 (medial) or 1 (lateral)"), "{e}");
    }

    #[test]
    fn version_1_json_still_reads() {
        let v = serde_json::json!({
            "format": WEAR_FORMAT, "version": 1, "cycle": 2, "t_start_s": 2.2, "t_end_s": 3.3,
            "x_m": [0.001], "y_m": [0.01], "z_m": [-0.02], "area_m2": [1.6e-7],
            "thickness_m": [0.008], "compartment": [1], "sliding_m": [0.5],
            "pressure_sliding_pa_m": [1.5e6], "work_j": [0.5], "work_cos2_j": [0.5],
            "work_sin2_j": [0.0], "contact_time_s": [0.6], "pressure_time_pa_s": [1.8e6],
            "future_column": [1]
        });
        let c = decode_wear_cycle_v1(&serde_json::to_vec(&v).unwrap(), "v1").unwrap();
        assert_eq!(c.cycle, 2);
        assert_eq!(c.nodes[0].condyle, Condyle::Lateral);
        assert_eq!(c.accumulators[0].pressure_time, 1.8e6);
        let mut w = v.clone();
        w["work_j"] = serde_json::json!([1.0, 2.0]);
        let e = decode_wear_cycle_v1(&serde_json::to_vec(&w).unwrap(), "x").unwrap_err();
        assert!(e.contains("`work_j` has 2 entries"), "{e}");
    }

    #[test]
    fn recorder_attachments_are_read_back_in_cycle_order_next_to_messages() {
        use crate::msgs::std_msgs::Float64;
        let dir = std::env::temp_dir().join(format!("knee_sim_wear_store_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.mcap");
        let (nodes, acc) = lattice_case();
        let rec = Recorder::create(&path, super::super::RecordOptions::default()).unwrap();
        let ch = rec
            .channel::<Float64>("/knee/flexion_angle", crate::qos::Qos::ros_default())
            .unwrap();
        for k in 0..3u64 {
            rec.write(&ch, k * 1_000_000, &Float64 { data: k as f64 })
                .unwrap();
        }
        let mut w = WearWriter::new(WearEncoding::Exact);
        w.record(&rec, 1, 1.1, 2.2, &nodes, &acc).unwrap();
        rec.write(&ch, 5_000_000, &Float64 { data: 5.0 }).unwrap();
        w.record(&rec, 0, 0.0, 1.1, &nodes, &acc).unwrap();
        assert!(w.record(&rec, 2, 2.2, 3.3, &nodes[1..], &acc[1..]).is_err());
        // another attachment that is not wear data is ignored
        rec.attach(0, "other/notes.txt", "text/plain", b"hello".to_vec())
            .unwrap();
        rec.close().unwrap();
        let r = read_wear_cycles(&path).unwrap();
        assert!(r.warning.is_none());
        assert_eq!(r.cycles.iter().map(|c| c.cycle).collect::<Vec<_>>(), [0, 1]);
        assert_eq!(r.cycles[1].t_end, 2.2);
        assert_eq!(r.cycles[0].accumulators, acc);
        assert!(Arc::ptr_eq(&r.cycles[0].nodes, &r.cycles[1].nodes));
        // the messages are intact for the ordinary reader
        let n = crate::record::Reader::open(&path).unwrap().count();
        assert_eq!(n, 4);
        // the `mcap` crate's own reader finds the attachments through the summary index
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        let names: Vec<&str> = summary
            .attachment_indexes
            .iter()
            .map(|i| i.name.as_str())
            .collect();
        assert_eq!(
            names,
            [
                WEAR_GRID_ATTACHMENT,
                "knee_sim/wear/cycle_000001.bin",
                "knee_sim/wear/cycle_000000.bin",
                "other/notes.txt"
            ]
        );
        let idx = &summary.attachment_indexes[1];
        assert_eq!(idx.media_type, WEAR_MEDIA_TYPE);
        assert_eq!(idx.log_time, 2_200_000_000);
        let g = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
        let grid = decode_wear_grid(&g.data, "grid").unwrap();
        let a = mcap::read::attachment(&bytes, idx).unwrap();
        let c = decode_wear_cycle(&a.data, &grid, "mcap crate").unwrap();
        assert_eq!(c.accumulators, acc);
        std::fs::remove_dir_all(&dir).ok();
    }
}
