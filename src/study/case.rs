//! The interface between a study and one simulation: what a study asks of a case
//! ([`CaseRequest`]) and what it needs back ([`CaseOutput`]), through [`CaseRunner`].
//!
//! The study machinery (parallel cases, tables, figures, report) never runs physics
//! itself; the simulation side implements [`CaseRunner`] on top of
//! [`crate::sim::Simulation`] and [`crate::sim::Runner`]. Tests implement it with
//! analytic doubles.

use std::path::PathBuf;

use serde::Serialize;

use crate::error::Result;
use crate::sim::{CondyleResult, CycleSummary};
use crate::wear::{CycleDamage, WearNode};
use crate::Params;

/// How many gait cycles a case runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleSpec {
    /// Exactly this many cycles.
    Fixed(usize),
    /// Until the RMS change of the femur-origin trajectory from the previous cycle
    /// ([`CycleRecord::trajectory_change_m`]) is below `threshold_m`, after at least
    /// `min_cycles` and at most `max_cycles` cycles.
    Steady {
        /// Threshold of the trajectory change [m].
        threshold_m: f64,
        /// Cycles run at least (≥ 2: the first cycle has no change to compare).
        min_cycles: usize,
        /// Cycles run at most.
        max_cycles: usize,
    },
}

impl CycleSpec {
    /// The most cycles this spec can run (for progress fractions).
    pub fn max_cycles(&self) -> usize {
        match *self {
            CycleSpec::Fixed(n) => n,
            CycleSpec::Steady { max_cycles, .. } => max_cycles,
        }
    }

    /// True when a case that has completed `done` should stop.
    pub fn finished(&self, done: &[CycleRecord]) -> bool {
        match *self {
            CycleSpec::Fixed(n) => done.len() >= n,
            CycleSpec::Steady {
                threshold_m,
                min_cycles,
                max_cycles,
            } => {
                if done.len() >= max_cycles {
                    return true;
                }
                done.len() >= min_cycles
                    && done
                        .last()
                        .and_then(|c| c.trajectory_change_m)
                        .is_some_and(|d| d < threshold_m)
            }
        }
    }

    /// Whether the last cycle of `done` met the steady-state threshold; `None` for a
    /// fixed count, which asks for no test (the trajectory change is still reported).
    pub fn reached_steady(&self, done: &[CycleRecord]) -> Option<bool> {
        match *self {
            CycleSpec::Fixed(_) => None,
            CycleSpec::Steady { threshold_m, .. } => Some(
                done.last()
                    .and_then(|c| c.trajectory_change_m)
                    .is_some_and(|d| d < threshold_m),
            ),
        }
    }
}

/// What a study asks of one case, besides its parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseRequest {
    /// How many cycles.
    pub cycles: CycleSpec,
    /// Gait input file (bag, CSV or OpenSim); `None` = the built-in level-walking gait.
    pub gait: Option<PathBuf>,
    /// Fractions of the gait cycle in [0, 1) at which to snapshot the contact of the
    /// last cycle ([`CaseOutput::probes`], same order). Empty = none.
    pub probe_phases: Vec<f64>,
    /// Femur trajectory samples wanted over the last cycle, evenly spaced in time
    /// ([`CaseOutput::trajectory`]); 0 = none.
    pub trajectory_samples: usize,
    /// Whether the femur acceleration at every accepted integrator step of the last
    /// cycle is wanted ([`CaseOutput::acceleration`], for the FFT).
    pub acceleration: bool,
}

impl Default for CaseRequest {
    fn default() -> Self {
        CaseRequest {
            cycles: CycleSpec::Fixed(3),
            gait: None,
            probe_phases: Vec::new(),
            trajectory_samples: 400,
            acceleration: false,
        }
    }
}

/// Peaks of one completed cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct CycleRecord {
    /// Cycle number, from 0.
    pub index: usize,
    /// Peak medial contact force magnitude [N].
    pub peak_medial_force_n: f64,
    /// Peak lateral contact force magnitude [N].
    pub peak_lateral_force_n: f64,
    /// Peak contact pressure [Pa].
    pub peak_max_pressure_pa: f64,
    /// RMS change of the femur-origin trajectory from the previous cycle [m] (None for
    /// the first).
    pub trajectory_change_m: Option<f64>,
    /// RMS change of abduction and rotation from the previous cycle [rad].
    pub rotation_change_rad: Option<f64>,
}

impl From<&CycleSummary> for CycleRecord {
    fn from(s: &CycleSummary) -> Self {
        CycleRecord {
            index: s.index,
            peak_medial_force_n: s.peak_medial_force_n,
            peak_lateral_force_n: s.peak_lateral_force_n,
            peak_max_pressure_pa: s.peak_max_pressure_pa,
            trajectory_change_m: s.trajectory_change_m,
            rotation_change_rad: s.rotation_change_rad,
        }
    }
}

/// The contact of one condyle at a probe time.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct CondyleProbe {
    /// Normal contact force on the femur [N] (global frame).
    pub force_n: [f64; 3],
    /// Its moment about the femur origin [N·m] (global frame).
    pub moment_nm: [f64; 3],
    /// Maximum contact pressure [Pa].
    pub max_pressure_pa: f64,
    /// Contact area [m²].
    pub area_m2: f64,
    /// Nodes in contact.
    pub nodes: usize,
}

impl From<&CondyleResult> for CondyleProbe {
    fn from(c: &CondyleResult) -> Self {
        CondyleProbe {
            force_n: c.force.into(),
            moment_nm: c.moment.into(),
            max_pressure_pa: c.max_pressure,
            area_m2: c.area,
            nodes: c.nodes,
        }
    }
}

/// The contact at one requested phase of the last cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ContactProbe {
    /// The requested phase (fraction of the cycle).
    pub phase: f64,
    /// The time of the snapshot [s].
    pub t: f64,
    /// Medial (0) and lateral (1) condyle.
    pub condyles: [CondyleProbe; 2],
}

/// The femur at one time (global frame, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrajectorySample {
    /// Time [s].
    pub t: f64,
    /// Femur origin X [m].
    pub x: [f64; 3],
    /// Euler angles [φ flexion, θ abduction, ψ rotation] [rad].
    pub q: [f64; 3],
    /// Origin velocity Ẋ [m/s].
    pub v: [f64; 3],
    /// Origin acceleration Ẍ [m/s²].
    pub a: [f64; 3],
}

/// The femur-origin acceleration at one time (global frame).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct AccelerationSample {
    /// Time [s].
    pub t: f64,
    /// Ẍ [m/s²].
    pub a: [f64; 3],
}

/// What one case gives back.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CaseOutput {
    /// Every completed cycle, in order (the last is the steady cycle the rest refers to).
    pub cycles: Vec<CycleRecord>,
    /// Contact at [`CaseRequest::probe_phases`] of the last cycle, same order.
    pub probes: Vec<ContactProbe>,
    /// The tibial grid nodes (position, area, thickness, compartment), grid order.
    pub wear_nodes: Vec<WearNode>,
    /// Wear, cross-shear and creep of the last cycle (per node in grid order, and per
    /// method), from [`crate::wear::cycle_damage`] with the case's `wear.*` parameters.
    pub damage: CycleDamage,
    /// [`CaseRequest::trajectory_samples`] samples of the last cycle, in time order.
    pub trajectory: Vec<TrajectorySample>,
    /// With [`CaseRequest::acceleration`]: the femur acceleration at every accepted
    /// step of the last cycle (times increasing, not uniform); else empty.
    pub acceleration: Vec<AccelerationSample>,
    /// Simulated time [s].
    pub sim_time_s: f64,
    /// Accepted integrator steps.
    pub steps_accepted: u64,
    /// Rejected integrator steps.
    pub steps_rejected: u64,
}

/// Runs one case of a study: one simulation, on the calling thread (a study runs
/// several cases at once, one per thread, so an implementation must not spread one
/// simulation over threads itself).
pub trait CaseRunner: Sync {
    /// Simulate `params` as `request` asks. Call `progress` now and then with the
    /// fraction done in [0, 1] (cheap; any thread). An error fails this case only.
    fn run(
        &self,
        params: &Params,
        request: &CaseRequest,
        progress: &dyn Fn(f64),
    ) -> Result<CaseOutput>;
}
