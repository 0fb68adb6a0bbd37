//! Wear-driven geometry update (docs/wear_evolution.md): instead of extrapolating one
//! cycle's wear and creep linearly to N cycles, the service life is cut into intervals;
//! after each interval the depth it removed is taken off the insert's bearing surface
//! ([`crate::geometry::BearingGrid::worn`]) and the next interval's steady cycle is run
//! on the worn insert.
//!
//! # One update
//! With the steady cycle's per-node accumulators on the insert as it is after
//! `N_k` service cycles, and an interval of `ΔN` cycles (`N_{k+1} = N_k + ΔN`):
//!
//! ```text
//! wear:   Δw_i = h_i·ΔN                      h_i the method's depth per cycle [m]
//! creep:  Δc_i = δ_LP(N_{k+1}) − δ_LP(N_k)   time hardening of Lee–Pienkowski
//! depth:  D_i ← D_i + Δw_i + Δc_i            removed along the surface normal [m]
//! volume: ΔV  = Σ Δw_i·A_i                   A_i the node's (worn) area [m²]
//! ```
//!
//! `δ_LP(N) = ε(N·t_c)·σ̄·Γ` is eq. 42 ([`crate::creep::lee_pienkowski`]) with this
//! interval's contact time t_c per cycle, mean pressure σ̄ and the node's current
//! thickness Γ. Time hardening reads the creep strain's law as a function of the total
//! loaded time and takes each interval's share at its own stress: for a stress that does
//! not change, the increments add up to `δ_LP(N)` of a single interval exactly.
//! Creep removes no volume (it moves material), so only wear counts in V.
//!
//! With one update (`updates = 1`) the result is the linear extrapolation of the
//! paper (§6) exactly. A load case whose pressure and sliding do not change as the
//! surface wears (a flat pin under a constant load) wears linearly with any number of
//! updates; on the knee the worn surface conforms more, the pressure falls and wear
//! methods whose rate depends on pressure change their rate with it.

use crate::creep;
use crate::error::{Error, Result};
use crate::wear::{NodeAccumulator, WearMethod, WearNode, WearParams};

/// How the service life is cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvolvePlan {
    /// Service cycles in all [-] (`--service-cycles`).
    pub service_cycles: f64,
    /// Number of geometry updates, each after `service_cycles / updates` cycles [-].
    pub updates: usize,
    /// The wear method whose depth is removed.
    pub method: WearMethod,
}

impl EvolvePlan {
    /// Check the numbers (errors name the command-line option).
    pub fn validate(&self) -> Result<()> {
        if !(self.service_cycles.is_finite() && (1.0..=1e9).contains(&self.service_cycles)) {
            return Err(Error::param(
                "--service-cycles",
                format!("{} is out of range; allowed: 1 to 1e9", self.service_cycles),
            ));
        }
        if !(1..=1000).contains(&self.updates) {
            return Err(Error::param(
                "--updates",
                format!("{} is out of range; allowed: 1 to 1000", self.updates),
            ));
        }
        Ok(())
    }

    /// Cycles per interval ΔN.
    pub fn interval(&self) -> f64 {
        self.service_cycles / self.updates as f64
    }

    /// Service cycles after `k` intervals, N_k.
    pub fn cycles_after(&self, k: usize) -> f64 {
        if k >= self.updates {
            self.service_cycles
        } else {
            self.interval() * k as f64
        }
    }
}

/// What one interval removed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Increment {
    /// Service cycles at the interval's start and end [-].
    pub cycles: (f64, f64),
    /// Volume worn off in the interval by the plan's method [m³].
    pub volume: f64,
    /// Largest wear depth added at a node [m].
    pub max_wear: f64,
    /// Largest creep depth added at a node [m].
    pub max_creep: f64,
}

/// The insert's removed depth, node by node, and its two parts.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InsertDamage {
    /// Cumulative wear depth per node [m] (grid order).
    pub wear: Vec<f64>,
    /// Cumulative creep depth per node [m].
    pub creep: Vec<f64>,
    /// Cumulative worn volume [m³].
    pub volume: f64,
    /// Service cycles so far.
    pub cycles: f64,
}

impl InsertDamage {
    /// An insert as made, of `nodes` grid nodes.
    pub fn new(nodes: usize) -> InsertDamage {
        InsertDamage {
            wear: vec![0.0; nodes],
            creep: vec![0.0; nodes],
            volume: 0.0,
            cycles: 0.0,
        }
    }

    /// The depth removed from the bearing surface at each node, wear + creep [m].
    pub fn depth(&self) -> Vec<f64> {
        self.wear
            .iter()
            .zip(&self.creep)
            .map(|(w, c)| w + c)
            .collect()
    }

    /// Add one interval of `interval` cycles at the steady cycle `acc` measured on the
    /// insert `nodes` as it is now (grid order; see the module docs).
    pub fn advance(
        &mut self,
        acc: &[NodeAccumulator],
        nodes: &[WearNode],
        params: &WearParams,
        method: WearMethod,
        interval: f64,
    ) -> Result<Increment> {
        let n = self.wear.len();
        if acc.len() != n || nodes.len() != n {
            return Err(Error::param(
                "geometry.insert_wear_map",
                format!(
                    "the cycle has {} accumulators and {} nodes for an insert of {n} nodes (the grid changed between updates: keep contact.mesh_size)",
                    acc.len(),
                    nodes.len()
                ),
            ));
        }
        let (n0, n1) = (self.cycles, self.cycles + interval);
        let mut inc = Increment {
            cycles: (n0, n1),
            ..Default::default()
        };
        for (i, (a, node)) in acc.iter().zip(nodes).enumerate() {
            let (cs, _) = a.cross_shear();
            let dw = method.depth_per_cycle(a, cs, params) * interval;
            let lp = |cycles: f64| {
                creep::lee_pienkowski(a.contact_time, a.pressure_time, node.thickness, cycles)
            };
            let dc = (lp(n1) - lp(n0)).max(0.0);
            self.wear[i] += dw;
            self.creep[i] += dc;
            inc.volume += dw * node.area;
            inc.max_wear = inc.max_wear.max(dw);
            inc.max_creep = inc.max_creep.max(dc);
        }
        self.volume += inc.volume;
        self.cycles = n1;
        Ok(inc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anatomy::Condyle;
    use nalgebra::Vector3;

    fn node(thickness: f64) -> WearNode {
        WearNode {
            position: Vector3::zeros(),
            area: 2e-7,
            thickness,
            condyle: Condyle::Medial,
        }
    }

    fn loaded_cycle() -> NodeAccumulator {
        let mut a = NodeAccumulator::default();
        for _ in 0..100 {
            a.add(8e6, &Vector3::new(0.02, 0.0, 0.0), 4.0, 5e-3);
        }
        a
    }

    #[test]
    fn creep_increments_at_a_constant_stress_add_up_to_one_interval() {
        let p = WearParams::default();
        let a = loaded_cycle();
        let nd = node(0.008);
        let mut one = InsertDamage::new(1);
        one.advance(&[a], &[nd], &p, WearMethod::I, 5e6).unwrap();
        let mut ten = InsertDamage::new(1);
        for _ in 0..10 {
            ten.advance(&[a], &[nd], &p, WearMethod::I, 5e5).unwrap();
        }
        let direct = creep::lee_pienkowski(a.contact_time, a.pressure_time, 0.008, 5e6);
        assert!((one.creep[0] - direct).abs() < 1e-18);
        assert!((ten.creep[0] / direct - 1.0).abs() < 1e-12);
        // wear: k·σ·s per cycle × N, the same cut either way
        let w = 2.2e-16 * 8e6 * (0.02 * 5e-3 * 100.0) * 5e6;
        assert!((one.wear[0] / w - 1.0).abs() < 1e-12);
        assert!((ten.wear[0] / w - 1.0).abs() < 1e-12);
        assert!((ten.volume / (w * 2e-7) - 1.0).abs() < 1e-12);
        assert_eq!(ten.cycles, 5e6);
    }

    #[test]
    fn a_plan_checks_its_numbers() {
        let ok = EvolvePlan {
            service_cycles: 5e6,
            updates: 10,
            method: WearMethod::Ii,
        };
        ok.validate().unwrap();
        assert_eq!(ok.interval(), 5e5);
        assert_eq!(ok.cycles_after(3), 1.5e6);
        assert_eq!(ok.cycles_after(10), 5e6);
        let e = EvolvePlan { updates: 0, ..ok }.validate().unwrap_err();
        assert!(e.to_string().contains("--updates"), "{e}");
        let e = EvolvePlan {
            service_cycles: 0.5,
            ..ok
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("--service-cycles"), "{e}");
    }
}
