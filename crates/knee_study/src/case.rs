//! The interface between a study and one simulation: what a study asks of a case
//! ([`CaseRequest`]) and what it needs back ([`CaseOutput`]), through [`CaseRunner`].
//!
//! The study machinery (parallel cases, tables, figures, report) never runs physics
//! itself; the simulation side implements [`CaseRunner`] on top of
//! [`knee_core::sim::Simulation`] and [`knee_core::sim::Driver`]
//! ([`crate::sim_case::SimCaseRunner`]). Tests implement it with analytic doubles.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use knee_core::contact::CondyleSummary;
use knee_core::sim::CycleSummary;
use knee_core::wear::{CycleDamage, NodeAccumulator, WearNode};
use knee_io::{Params, Result};

/// How many gait cycles a case runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleSpec {
    /// Exactly this many cycles.
    Fixed(usize),
    /// Until the RMS change of the femur-origin trajectory from the previous cycle
    /// ([`CycleSummary::trajectory_change_m`]) is below `threshold_m`, after at least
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
    pub fn finished(&self, done: &[CycleSummary]) -> bool {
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
    pub fn reached_steady(&self, done: &[CycleSummary]) -> Option<bool> {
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

/// The contact at one requested phase of the last cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactProbe {
    /// The requested phase (fraction of the cycle).
    pub phase: f64,
    /// The time of the snapshot [s].
    pub t: f64,
    /// Medial (0) and lateral (1) condyle ([`knee_core::anatomy::Condyle::index`]).
    /// `summary.json` gives each as `{"force_n": [x, y, z], "moment_nm": [x, y, z],
    /// "max_pressure_pa", "area_m2", "nodes"}` (global frame, SI; the moment about the
    /// femur origin).
    pub condyles: [CondyleSummary; 2],
}

/// The femur at one time (global frame, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AccelerationSample {
    /// Time [s].
    pub t: f64,
    /// Ẍ [m/s²].
    pub a: [f64; 3],
}

/// What one case gives back (stored by [`crate::store`] for resumed and Slurm runs).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CaseOutput {
    /// Every completed cycle, in order (the last is the steady cycle the rest refers to).
    pub cycles: Vec<CycleSummary>,
    /// Contact at [`CaseRequest::probe_phases`] of the last cycle, same order.
    pub probes: Vec<ContactProbe>,
    /// The tibial grid nodes (position, area, thickness, condyle), grid order.
    pub wear_nodes: Vec<WearNode>,
    /// Wear, cross-shear and creep of the last cycle (per node in grid order, and per
    /// method), from [`knee_core::wear::cycle_damage`] with the case's `wear.*` parameters.
    pub damage: CycleDamage,
    /// The last cycle's wear accumulators, one per node (grid order), which `damage`
    /// was computed from (the wear-driven geometry update takes its creep from them).
    pub accumulators: Vec<NodeAccumulator>,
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
    /// What the model's construction found doubtful (implant repairs, placement), one
    /// line each; the study prints each distinct line once.
    pub warnings: Vec<String>,
}

/// Runs one case of a study: one simulation, on the calling thread (a study runs
/// several cases at once, one per thread, so an implementation must not spread one
/// simulation over threads itself, except onto the cores `spare` hands out).
pub trait CaseRunner: Sync {
    /// Simulate `params` as `request` asks. Call `progress` now and then with the
    /// fraction done in [0, 1] (cheap; any thread). An error fails this case only.
    fn run(
        &self,
        params: &Params,
        request: &CaseRequest,
        progress: &dyn Fn(f64),
    ) -> Result<CaseOutput>;

    /// [`CaseRunner::run`], where the simulation may take a second thread from `spare`,
    /// the cores the study's finished threads have left, while one is free (see
    /// [`knee_core::sim::Simulation::share_cores`]). The result must be the same as
    /// `run`'s. By default `spare` is not used.
    fn run_sharing(
        &self,
        params: &Params,
        request: &CaseRequest,
        progress: &dyn Fn(f64),
        spare: &knee_core::parallel::CoreBudget,
    ) -> Result<CaseOutput> {
        let _ = spare;
        self.run(params, request, progress)
    }
}
