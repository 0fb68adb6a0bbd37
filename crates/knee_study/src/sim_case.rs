//! The real [`CaseRunner`]: one [`Simulation`] per case on the calling thread, driven
//! by the one [`Driver`] in one run ([`run_cycles_until`]) until the case's
//! [`CycleSpec`](crate::case::CycleSpec) is met or its `max_cycles` have run.
//!
//! Same physics, same numbers: a case samples the run at the parameters'
//! `publish_rate` (pose) and `pressure_rate` (contact), exactly as `simulate` does, so a
//! case that stops after N cycles has the path of `simulate --cycles N` with the same
//! parameters, step for step. (A study that wants finer samples sets those two rates in
//! its `overrides:`; `simulate -p` with the same values then gives the same numbers.)
//!
//! Samples of the last cycle: the femur pose at up to `trajectory_samples` evenly spaced
//! pose instants, contact probes at the contact instant nearest each requested phase
//! (within half a contact period), and with `acceleration` the femur acceleration of
//! every accepted step.

use knee_core::gait::Gait;
use knee_core::parallel::CoreBudget;
use knee_core::sim::{
    cycle_period, run_cycles_until, ContactCache, Driver, Sample, SampleRates, Simulation,
};
use knee_io::gait_source::GaitSource;
use knee_io::{Error, Params, Result};

use crate::case::{
    AccelerationSample, CaseOutput, CaseRequest, CaseRunner, ContactProbe, TrajectorySample,
};

/// Runs study cases on the simulation. The cases it runs share their contact model
/// when their `contact.*`, `geometry.*` and `body.side` are equal
/// ([`ContactCache`]: the implant is built once per study, not once per case; the
/// numbers are the same).
#[derive(Debug, Default)]
pub struct SimCaseRunner {
    contacts: ContactCache,
}

impl SimCaseRunner {
    /// A runner with no contact model built yet.
    pub fn new() -> SimCaseRunner {
        SimCaseRunner::default()
    }
}

/// The case's gait: its file (CSV, OpenSim `.sto`/`.mot` or bag) or the built-in one.
fn load_gait(params: &Params, req: &CaseRequest) -> Result<Gait> {
    let source = match &req.gait {
        None => GaitSource::builtin(),
        Some(p) => GaitSource::file(p),
    };
    source.load(&params.sim.gait)
}

/// What the samples of one cycle collect (only the last cycle's are kept).
struct CycleSamples {
    /// Start of the cycle [s].
    start: f64,
    trajectory: Vec<TrajectorySample>,
    probes: Vec<Option<ContactProbe>>,
    /// Phase distance of each probe from its requested phase.
    best: Vec<f64>,
    /// Pose samples taken so far.
    k: usize,
}

impl CycleSamples {
    fn new(start: f64, probes: usize) -> CycleSamples {
        CycleSamples {
            start,
            trajectory: Vec::new(),
            probes: vec![None; probes],
            best: vec![f64::INFINITY; probes],
            k: 0,
        }
    }

    /// The sample at `drv`'s current instant: every `stride`-th pose sample into the
    /// trajectory (up to `n_traj`), and at contact instants the probe nearest each
    /// requested phase.
    fn take(&mut self, drv: &Driver, contact: bool, req: &CaseRequest, stride: usize, n: usize) {
        let (state, data) = (&drv.sim.state, &drv.sim.data);
        let t = state.t;
        if self.k.is_multiple_of(stride) && self.trajectory.len() < n {
            self.trajectory.push(TrajectorySample {
                t,
                x: state.x().into(),
                q: state.q().into(),
                v: state.xd().into(),
                a: data.acc.x_dd.into(),
            });
        }
        self.k += 1;
        if !contact {
            return;
        }
        let phase = (t - self.start) / drv.cycle();
        for (i, &p) in req.probe_phases.iter().enumerate() {
            let dist = (phase - p).abs();
            if dist < self.best[i] {
                self.best[i] = dist;
                self.probes[i] = Some(ContactProbe {
                    phase: p,
                    t,
                    condyles: data.condyles,
                });
            }
        }
    }
}

impl CaseRunner for SimCaseRunner {
    fn run(
        &self,
        params: &Params,
        request: &CaseRequest,
        progress: &dyn Fn(f64),
    ) -> Result<CaseOutput> {
        self.run_sharing(params, request, progress, &CoreBudget::new(0))
    }

    fn run_sharing(
        &self,
        params: &Params,
        request: &CaseRequest,
        progress: &dyn Fn(f64),
        spare: &CoreBudget,
    ) -> Result<CaseOutput> {
        let gait = load_gait(params, request)?;
        let cycle = cycle_period(Some(&gait), &params.sim.gait);
        let mut sim = Simulation::from_params_cached(&params.sim, &self.contacts)?;
        sim.share_cores(spare.clone());
        let warnings = sim.warnings.clone();
        sim.rest_on_insert(&gait)?;
        let rates = SampleRates {
            pose: params.publish_rate,
            pressure: params.pressure_rate,
        };
        let per_cycle = (rates.pose * cycle).round().max(1.0) as usize;
        let n_traj = request.trajectory_samples.clamp(1, per_cycle);
        let stride = (per_cycle / n_traj).max(1);
        let mut d = Driver::new(sim, cycle);
        if request.acceleration {
            d.step_log = Some(Vec::new());
        }
        let t0 = d.sim.state.t;
        let max = request.cycles.max_cycles().max(1);
        let mut cs = CycleSamples::new(t0, request.probe_phases.len());
        // where the cycle under way starts in the acceleration log
        let mut log_start = 0;
        let done = |cycles: &[knee_core::sim::CycleSummary]| request.cycles.finished(cycles);
        run_cycles_until::<Error>(&mut d, &gait, max, rates, &done, &mut |drv, kind| {
            match kind {
                Sample::Pose => cs.take(drv, false, request, stride, n_traj),
                Sample::PoseAndPressure => cs.take(drv, true, request, stride, n_traj),
                Sample::CycleEnd => {
                    if !request.cycles.finished(drv.cycles()) {
                        // the next cycle starts here; its first samples are the next
                        // publishing instants
                        cs = CycleSamples::new(drv.time(), request.probe_phases.len());
                        log_start = drv.step_log.as_ref().map_or(0, Vec::len);
                    }
                }
            }
            let t = drv.time();
            progress(((t - t0) / (max as f64 * cycle)).clamp(0.0, 1.0));
            Ok(())
        })?;
        let records = d.cycles().to_vec();
        let last = cs;
        let last_cycle = d.last_cycle().expect("at least one cycle");
        let damage = last_cycle.damage.clone();
        let accumulators = last_cycle.wear.clone();
        let acceleration = d
            .step_log
            .take()
            .unwrap_or_default()
            .into_iter()
            .skip(log_start)
            .map(|(t, a)| AccelerationSample { t, a: a.into() })
            .collect();
        let st = d.sim.stats();
        Ok(CaseOutput {
            cycles: records,
            probes: last.probes.into_iter().flatten().collect(),
            wear_nodes: d.sim.wear_nodes.clone(),
            damage,
            accumulators,
            trajectory: last.trajectory,
            acceleration,
            sim_time_s: d.sim.state.t - t0,
            steps_accepted: st.accepted,
            steps_rejected: st.rejected,
            warnings,
        })
    }
}
