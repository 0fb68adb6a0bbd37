//! The real [`CaseRunner`]: one [`Simulation`] per case on the calling thread, driven
//! cycle by cycle by the [`Runner`] until the case's [`CycleSpec`](super::case::CycleSpec) is met.
//!
//! Samples of the last cycle: the femur pose at `trajectory_samples` even times (the
//! runner's pose rate is set to give them), contact probes at the sample nearest each
//! requested phase (the pose rate is at least 2 kHz, so within 0.25 ms), and with
//! `acceleration` the femur acceleration of every accepted step.

use nalgebra::Vector3;

use super::case::{
    AccelerationSample, CaseOutput, CaseRequest, CaseRunner, ContactProbe, CycleRecord,
    TrajectorySample,
};
use crate::error::Result;
use crate::gait::{Gait, GaitOptions};
use crate::record::gait_bag;
use crate::sim::{Runner, Sample, SampleRates, Simulation};
use crate::{topics, Params};

/// Runs study cases on the simulation.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimCaseRunner;

fn load_gait(params: &Params, req: &CaseRequest) -> Result<Gait> {
    let opts = GaitOptions::from_params(&params.gait);
    match &req.gait {
        None => Gait::builtin(&params.gait),
        Some(p) => match p.extension().and_then(|e| e.to_str()) {
            Some("csv") => Gait::read_csv(p, &opts),
            _ => gait_bag::read_gait(p, topics::FLEXION_ANGLE, topics::FEMUR_LOAD, &opts),
        },
    }
}

impl CaseRunner for SimCaseRunner {
    fn run(
        &self,
        params: &Params,
        request: &CaseRequest,
        progress: &dyn Fn(f64),
    ) -> Result<CaseOutput> {
        let gait = load_gait(params, request)?;
        let cycle = gait.period().unwrap_or(params.gait.cycle_duration);
        let mut sim = Simulation::from_params(params)?;
        sim.rest_on_insert(&gait)?;
        let n_traj = request.trajectory_samples.max(1);
        let pose_rate = (n_traj as f64 / cycle).max(2000.0);
        let mut runner = Runner::new(
            cycle,
            SampleRates {
                pose: pose_rate,
                pressure: pose_rate,
            },
        );
        if request.acceleration {
            runner.step_log = Some(Vec::new());
        }
        let t0 = sim.state.t;
        let max = request.cycles.max_cycles().max(1) as f64;
        let mut records: Vec<CycleRecord> = Vec::new();
        let mut trajectory = Vec::new();
        let mut probes: Vec<Option<ContactProbe>>;
        loop {
            let start = sim.state.t;
            trajectory.clear();
            probes = vec![None; request.probe_phases.len()];
            let mut best = vec![f64::INFINITY; request.probe_phases.len()];
            if let Some(l) = &mut runner.step_log {
                l.clear();
            }
            let stride = (pose_rate * cycle / n_traj as f64).round().max(1.0) as usize;
            let mut k = 0usize;
            runner.run(&mut sim, &gait, 1, &mut |s, kind, _| {
                if kind == Sample::CycleEnd {
                    return Ok(());
                }
                let t = s.state.t;
                if k % stride == 0 && trajectory.len() < n_traj {
                    let (x, q, v) = (s.state.x(), s.state.q(), s.state.xd());
                    trajectory.push(TrajectorySample {
                        t,
                        x: x.into(),
                        q: q.into(),
                        v: v.into(),
                        a: s.data.acc.x_dd.into(),
                    });
                }
                k += 1;
                let phase = (t - start) / cycle;
                for (i, &p) in request.probe_phases.iter().enumerate() {
                    let d = (phase - p).abs();
                    if d < best[i] {
                        best[i] = d;
                        probes[i] = Some(ContactProbe {
                            phase: p,
                            t,
                            condyles: [(&s.data.condyles[0]).into(), (&s.data.condyles[1]).into()],
                        });
                    }
                }
                progress(((t - t0) / (max * cycle)).clamp(0.0, 1.0));
                Ok(())
            })?;
            records.push(runner.cycles.last().expect("one cycle ran").into());
            if request.cycles.finished(&records) {
                break;
            }
        }
        let last = runner.cycles.last().expect("at least one cycle");
        let acceleration = runner
            .step_log
            .take()
            .unwrap_or_default()
            .into_iter()
            .map(|(t, a): (f64, Vector3<f64>)| AccelerationSample { t, a: a.into() })
            .collect();
        let st = sim.stats();
        Ok(CaseOutput {
            cycles: records,
            probes: probes.into_iter().flatten().collect(),
            wear_nodes: sim.wear_nodes.clone(),
            damage: last.damage.clone(),
            trajectory,
            acceleration,
            sim_time_s: sim.state.t - t0,
            steps_accepted: st.accepted,
            steps_rejected: st.rejected,
        })
    }
}
