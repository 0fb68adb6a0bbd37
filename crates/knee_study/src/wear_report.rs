//! Damage outputs shared by `knee_sim wear` and the studies: the JSON summary, the
//! per-node CSV and the maps on the tibial plateau (paper Figures 4, 9, 10).
//!
//! Map convention: the tibial plateau seen from above, Z (medial–lateral) across and X
//! (anterior) up, both in mm; each node is a square of its area; the compartments are
//! labelled where their nodes are (so a left knee, whose +Z is medial, reads correctly);
//! nodes never in contact are light grey.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use knee_core::wear::{
    CycleDamage, MethodSummary, NodeAccumulator, NodeDamage, WearMethod, WearNode,
};
use knee_io::{Error, Result};

use crate::plot::{Axis, MapCell, MapLabel, MapPanel};
use crate::spec::{MapQuantity, MapUnit};

/// One wear method's results in the units users read (JSON of `knee_sim wear` and of
/// the studies' `summary.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodJson {
    /// Max linear wear, medial [mm per million cycles].
    pub medial_linear_mm_per_mc: f64,
    /// Max linear wear, lateral [mm per million cycles].
    pub lateral_linear_mm_per_mc: f64,
    /// Volumetric wear [mm³ per million cycles].
    pub volumetric_mm3_per_mc: f64,
    /// Max damage depth (wear × service cycles + creep), medial [mm].
    pub medial_damage_mm: f64,
    /// Max damage depth, lateral [mm].
    pub lateral_damage_mm: f64,
    /// Max creep after the service cycles, medial [mm] (the same for every method).
    pub medial_max_creep_mm: f64,
    /// Max creep, lateral [mm].
    pub lateral_max_creep_mm: f64,
}

impl MethodJson {
    /// From a method's summary and the damage it belongs to.
    pub fn new(m: &MethodSummary, d: &CycleDamage) -> MethodJson {
        MethodJson {
            medial_linear_mm_per_mc: m.medial_mm_per_mc(),
            lateral_linear_mm_per_mc: m.lateral_mm_per_mc(),
            volumetric_mm3_per_mc: m.volumetric_mm3_per_mc(),
            medial_damage_mm: m.medial_damage * 1e3,
            lateral_damage_mm: m.lateral_damage * 1e3,
            medial_max_creep_mm: d.max_creep[0] * 1e3,
            lateral_max_creep_mm: d.max_creep[1] * 1e3,
        }
    }
}

/// Per-method results keyed by the method's name (`i`, `ii`, `iii`; only those asked
/// for).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
#[serde(transparent)]
pub struct MethodsJson(pub std::collections::BTreeMap<&'static str, MethodJson>);

impl MethodsJson {
    /// The methods `which` of `d`.
    pub fn new(d: &CycleDamage, which: &[WearMethod]) -> MethodsJson {
        MethodsJson(
            WearMethod::ALL
                .into_iter()
                .filter(|m| which.contains(m))
                .map(|m| (m.name(), MethodJson::new(&d.methods[m.index()], d)))
                .collect(),
        )
    }
}

/// Creep maxima [mm].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CreepJson {
    /// Max creep after the service cycles, medial [mm].
    pub medial_max_mm: f64,
    /// Max creep, lateral [mm].
    pub lateral_max_mm: f64,
}

/// The JSON `knee_sim wear` writes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WearJson {
    /// The recording.
    pub file: String,
    /// The cycle used (index from 0).
    pub cycle: usize,
    /// Cycles stored in the recording.
    pub cycles_recorded: usize,
    /// Start and end of that cycle [s].
    pub t_start_s: f64,
    /// End of the cycle [s].
    pub t_end_s: f64,
    /// Service cycles of the extrapolation (`--cycles`).
    pub service_cycles: f64,
    /// Grid nodes.
    pub nodes: usize,
    /// Nodes in contact at some time of the cycle.
    pub nodes_in_contact: usize,
    /// Per method.
    pub wear: MethodsJson,
    /// Creep after the service cycles.
    pub creep: CreepJson,
    /// Largest cross-shear ratio over nodes in contact, medial and lateral [-].
    pub max_cross_shear: [f64; 2],
}

impl WearJson {
    /// The summary of one cycle's damage.
    pub fn new(
        file: &str,
        cycle: (usize, usize, f64, f64),
        acc: &[NodeAccumulator],
        nodes: &[WearNode],
        d: &CycleDamage,
        which: &[WearMethod],
    ) -> WearJson {
        let mut max_cs = [0.0f64; 2];
        for ((a, n), nd) in acc.iter().zip(nodes).zip(&d.nodes) {
            if a.work > 0.0 {
                let k = n.condyle.index();
                max_cs[k] = max_cs[k].max(nd.cs);
            }
        }
        WearJson {
            file: file.to_string(),
            cycle: cycle.0,
            cycles_recorded: cycle.1,
            t_start_s: cycle.2,
            t_end_s: cycle.3,
            service_cycles: d.cycles,
            nodes: nodes.len(),
            nodes_in_contact: acc.iter().filter(|a| a.contact_time > 0.0).count(),
            wear: MethodsJson::new(d, which),
            creep: CreepJson {
                medial_max_mm: d.max_creep[0] * 1e3,
                lateral_max_mm: d.max_creep[1] * 1e3,
            },
            max_cross_shear: max_cs,
        }
    }
}

/// Write the per-node CSV: position, compartment, area, thickness, (with `acc`:
/// contact time, mean pressure, sliding distance), cross-shear, PMO, wear per cycle of
/// each method in `which`, creep and damage after the service cycles. SI units, named
/// in the header.
pub fn write_node_csv(
    path: &Path,
    nodes: &[WearNode],
    acc: Option<&[NodeAccumulator]>,
    d: &CycleDamage,
    which: &[WearMethod],
) -> Result<()> {
    let io = |e: std::io::Error| Error::io(path, e);
    let f = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::new(f);
    let mut head = vec!["x_m", "y_m", "z_m", "compartment", "area_m2", "thickness_m"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    if acc.is_some() {
        head.extend(["contact_time_s", "mean_pressure_pa", "sliding_m"].map(String::from));
    }
    head.extend(["cs", "pmo_rad"].map(String::from));
    for m in which {
        head.push(format!("wear_{}_m_per_cycle", m.name()));
    }
    head.push("creep_m".into());
    for m in which {
        head.push(format!("damage_{}_m", m.name()));
    }
    writeln!(w, "{}", head.join(",")).map_err(io)?;
    for (i, (n, nd)) in nodes.iter().zip(&d.nodes).enumerate() {
        let mut row = vec![
            n.position.x.to_string(),
            n.position.y.to_string(),
            n.position.z.to_string(),
            n.condyle.name().into(),
            n.area.to_string(),
            n.thickness.to_string(),
        ];
        if let Some(a) = acc.and_then(|a| a.get(i)) {
            row.push(a.contact_time.to_string());
            row.push(a.mean_pressure().to_string());
            row.push(a.sliding.to_string());
        }
        row.push(nd.cs.to_string());
        row.push(nd.pmo.to_string());
        for m in which {
            row.push(nd.depth_per_cycle[m.index()].to_string());
        }
        row.push(nd.creep.to_string());
        for m in which {
            row.push((nd.depth_per_cycle[m.index()] * d.cycles + nd.creep).to_string());
        }
        writeln!(w, "{}", row.join(",")).map_err(io)?;
    }
    w.flush().map_err(io)
}

/// The colour-bar label of a map (quantity, method, unit).
pub fn map_label(q: MapQuantity, m: WearMethod, unit: MapUnit, cycles: f64) -> String {
    let n = crate::plot::tick_label(cycles);
    match q {
        MapQuantity::Wear if unit.is_rate() => {
            format!("linear wear rate, method {} [{}]", m.name(), unit.label())
        }
        MapQuantity::Wear => format!(
            "linear wear after {n} cycles, method {} [{}]",
            m.name(),
            unit.label()
        ),
        MapQuantity::Damage => format!(
            "damage (wear {} + creep), {n} cycles [{}]",
            m.name(),
            unit.label()
        ),
        MapQuantity::Creep => format!("creep after {n} cycles [{}]", unit.label()),
        MapQuantity::CrossShear => "cross-shear ratio CS [-]".into(),
    }
}

/// The value a map shows at one node, NaN for a node never in contact (or with no
/// wear for a wear map).
pub fn map_value(
    nd: &NodeDamage,
    cycles: f64,
    q: MapQuantity,
    m: WearMethod,
    unit: MapUnit,
) -> f64 {
    let depth = nd.depth_per_cycle[m.index()];
    let touched = nd.depth_per_cycle.iter().any(|&d| d > 0.0) || nd.creep > 0.0;
    if !touched {
        return f64::NAN;
    }
    match q {
        MapQuantity::Wear => {
            if depth <= 0.0 {
                f64::NAN
            } else if unit.is_rate() {
                depth * unit.from_m()
            } else {
                depth * cycles * unit.from_m()
            }
        }
        MapQuantity::Damage => (depth * cycles + nd.creep) * unit.from_m(),
        MapQuantity::Creep => nd.creep * unit.from_m(),
        MapQuantity::CrossShear => nd.cs,
    }
}

/// A map panel of one case: nodes as cells at (Z, X) [mm], compartments labelled.
pub fn map_panel(
    title: &str,
    nodes: &[WearNode],
    d: &CycleDamage,
    q: MapQuantity,
    m: WearMethod,
    unit: MapUnit,
) -> MapPanel {
    node_panel(
        title,
        nodes,
        d.nodes.iter().map(|nd| map_value(nd, d.cycles, q, m, unit)),
        map_label(q, m, unit, d.cycles),
    )
}

/// A map panel of per-node values (grid order; NaN = no data) on the tibial plateau:
/// nodes as cells at (Z, X) [mm], compartments labelled, `colour_label` on the bar.
pub fn node_panel(
    title: &str,
    nodes: &[WearNode],
    values: impl Iterator<Item = f64>,
    colour_label: String,
) -> MapPanel {
    let mut p = MapPanel::new(
        title,
        Axis::linear("Z, medial–lateral [mm]"),
        Axis::linear("X, anterior ↑ [mm]"),
        colour_label,
    );
    let mut top = f64::NEG_INFINITY;
    let mut zsum = [0.0f64; 2];
    let mut count = [0usize; 2];
    for (n, value) in nodes.iter().zip(values) {
        let (z, x) = (n.position.z * 1e3, n.position.x * 1e3);
        let size = n.area.max(0.0).sqrt() * 1e3;
        top = top.max(x + 0.5 * size);
        let k = n.condyle.index();
        zsum[k] += z;
        count[k] += 1;
        p.cells.push(MapCell {
            x: z,
            y: x,
            size,
            value,
        });
    }
    if top.is_finite() {
        let bottom = nodes
            .iter()
            .map(|n| n.position.x * 1e3)
            .fold(f64::INFINITY, f64::min);
        let lift = 0.08 * (top - bottom).max(1.0);
        for (k, text) in ["medial", "lateral"].iter().enumerate() {
            if count[k] > 0 {
                p.labels.push(MapLabel {
                    text: text.to_string(),
                    x: zsum[k] / count[k] as f64,
                    y: top + lift,
                });
            }
        }
    }
    p
}
