//! `knee_sim simulate`: the physics offline, as fast as the machine allows.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use knee_sim::gait::Gait;
use knee_sim::msgs::builtin_interfaces::Time;
use knee_sim::msgs::geometry_msgs::{PoseStamped, TwistStamped, WrenchStamped};
use knee_sim::msgs::knee_sim_msgs::{ContactState, WearState};
use knee_sim::msgs::sensor_msgs::PointCloud2;
use knee_sim::msgs::std_msgs::{Float64, Header};
use knee_sim::msgs::tf2_msgs::TFMessage;
use knee_sim::node::{outputs, sim_physics};
use knee_sim::record::{record_wear_cycle, Channel, RecordOptions, Recorder};
use knee_sim::sim::{Runner, Sample, SampleRates, Simulation};
use knee_sim::{topics, Params};
use serde_json::json;

use super::gait_source::GaitSource;
use super::{ParamArgs, UsageError};

/// Run the forward dynamics over whole gait cycles, as fast as the machine allows, and
/// write what the node would publish (MCAP, sim-time stamps) and a JSON summary.
#[derive(Debug, Clone, Args)]
#[command(after_help = "Examples:
  knee_sim simulate --cycles 3 --out run.mcap --summary run.json
  knee_sim simulate --gait bags/walking.mcap -p friction.model:=A1 -p friction.mu_c:=0.1
  knee_sim simulate --params-file params/friction/C1.yaml --summary c1.json

The summary holds real_time_factor, sim_time_s, wall_time_s, nodes, mesh_size_m,
steps.accepted/rejected, peak.* (N, Pa), wear.<i|ii|iii>.* (mm/Mc, mm³/Mc) of the last
cycle, and per cycle the peaks and the trajectory change from the previous cycle (m, rad)
that shows whether the motion reached steady state.")]
pub struct SimulateArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    #[command(flatten)]
    pub source: GaitSource,
    /// Gait cycles to simulate.
    #[arg(long, default_value_t = 3)]
    pub cycles: usize,
    /// Record the node's topics to this MCAP file (or rosbag2 folder with --bag-dir).
    #[arg(long, value_name = "RUN.mcap")]
    pub out: Option<PathBuf>,
    /// Write a rosbag2 folder instead of a single .mcap file.
    #[arg(long)]
    pub bag_dir: bool,
    /// Write the JSON summary here.
    #[arg(long, value_name = "RUN.json")]
    pub summary: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

struct Channels {
    pose: Channel<PoseStamped>,
    tf: Channel<TFMessage>,
    twist: Channel<TwistStamped>,
    contact: Channel<ContactState>,
    pressure: Channel<PointCloud2>,
    friction: Channel<WrenchStamped>,
    flexion: Channel<Float64>,
    load: Channel<WrenchStamped>,
    wear: Channel<WearState>,
    wear_map: Channel<PointCloud2>,
}

impl Channels {
    fn new(r: &Recorder) -> knee_sim::Result<Channels> {
        Ok(Channels {
            pose: r.channel(topics::FEMUR_POSE, topics::QOS)?,
            tf: r.channel(topics::TF, topics::QOS)?,
            twist: r.channel(topics::FEMUR_TWIST, topics::QOS)?,
            contact: r.channel(topics::CONTACT, topics::QOS)?,
            pressure: r.channel(topics::CONTACT_PRESSURE, topics::QOS)?,
            friction: r.channel(topics::FRICTION, topics::QOS)?,
            flexion: r.channel(topics::FLEXION_ANGLE, topics::QOS)?,
            load: r.channel(topics::FEMUR_LOAD, topics::QOS)?,
            wear: r.channel(topics::WEAR, topics::QOS)?,
            wear_map: r.channel(topics::WEAR_MAP, topics::QOS_LATCHED)?,
        })
    }
}

fn record_sample(
    r: &Recorder,
    ch: &Channels,
    sim: &Simulation,
    gait: &Gait,
    kind: Sample,
    runner: &Runner,
) -> knee_sim::Result<()> {
    let t = sim.state.t;
    let ns = (t * 1e9).round() as u64;
    let stamp = Time::from_secs_f64(t);
    match kind {
        Sample::Pose | Sample::PoseAndPressure => {
            let snap = sim_physics::snapshot(sim, kind == Sample::PoseAndPressure);
            r.write(&ch.pose, ns, &outputs::pose(&snap, stamp))?;
            r.write(&ch.tf, ns, &outputs::tf(&snap, stamp))?;
            r.write(&ch.twist, ns, &outputs::twist(&snap, stamp))?;
            let flexion = Float64 {
                data: gait.at(t).flexion,
            };
            r.write(&ch.flexion, ns, &flexion)?;
            r.write(&ch.load, ns, &wrench_msg(&sim.data.external, stamp))?;
            if kind == Sample::PoseAndPressure {
                r.write(&ch.contact, ns, &outputs::contact(&snap, stamp))?;
                r.write(&ch.pressure, ns, &outputs::pressure_cloud(&snap, stamp))?;
                r.write(&ch.friction, ns, &outputs::friction(&snap, stamp))?;
            }
        }
        Sample::CycleEnd => {
            if let Some(c) = runner.cycles.last() {
                let w = sim_physics::wear_snapshot(
                    sim.model.params.wear.cycles,
                    &sim.wear_nodes,
                    &c.damage,
                );
                r.write(&ch.wear, ns, &outputs::wear(&w, stamp))?;
                r.write(&ch.wear_map, ns, &outputs::wear_map(&w, stamp))?;
                let (t0, t1) = runner.last_cycle_span;
                record_wear_cycle(r, c.index, t0, t1, &sim.wear_nodes, &runner.last_wear)?;
            }
        }
    }
    Ok(())
}

/// The external load as the node receives it (frame `tibia`).
fn wrench_msg(w: &knee_sim::dynamics::Wrench, stamp: Time) -> WrenchStamped {
    WrenchStamped {
        header: Header::new(stamp, outputs::TIBIA),
        wrench: knee_sim::msgs::geometry_msgs::Wrench {
            force: w.force.into(),
            torque: w.moment.into(),
        },
    }
}

impl SimulateArgs {
    pub fn run(self) -> anyhow::Result<()> {
        if self.cycles == 0 || self.cycles > 10_000 {
            return Err(UsageError(format!("--cycles {}: allowed 1 to 10000", self.cycles)).into());
        }
        let params = self.params.load()?;
        let gait = self.source.load(&params)?;
        let cycle = gait.period().unwrap_or(params.gait.cycle_duration);
        let mut sim = Simulation::from_params(&params)?;
        sim.rest_on_insert(&gait)?;
        let recorder = match &self.out {
            Some(p) => Some(Recorder::create(
                p,
                RecordOptions::from(&params.record).bag_dir(self.bag_dir),
            )?),
            None => None,
        };
        let channels = recorder.as_ref().map(Channels::new).transpose()?;
        let show = !self.quiet && std::io::stderr().is_terminal();
        let bar = if show {
            let b = ProgressBar::new((self.cycles as f64 * cycle * 1000.0) as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{spinner} simulate [{bar:30}] {pos}/{len} ms sim time, {msg} eta {eta}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            b
        } else {
            ProgressBar::hidden()
        };
        let t_start = sim.state.t;
        let rates = SampleRates {
            pose: params.publish_rate,
            pressure: params.pressure_rate,
        };
        let mut runner = Runner::new(cycle, rates);
        let wall = Instant::now();
        let result = runner.run(&mut sim, &gait, self.cycles, &mut |s, kind, r| {
            if let (Some(rec), Some(ch)) = (&recorder, &channels) {
                record_sample(rec, ch, s, &gait, kind, r)?;
            }
            let done = s.state.t - t_start;
            bar.set_position((done * 1000.0) as u64);
            if kind == Sample::CycleEnd {
                bar.set_message(format!("cycle {} done", r.cycles.len()));
            }
            Ok(())
        });
        bar.finish_and_clear();
        let wall_s = wall.elapsed().as_secs_f64();
        let sim_s = sim.state.t - t_start;
        let mut stats = None;
        if let Some(rec) = recorder {
            stats = Some(rec.close()?);
        }
        let summary = summary_json(&params, &sim, &runner, &gait, sim_s, wall_s, &result);
        if let Some(p) = &self.summary {
            std::fs::write(p, serde_json::to_string_pretty(&summary)? + "\n")
                .map_err(|e| knee_sim::Error::io(p, e))?;
        }
        let st = sim.stats();
        eprintln!(
            "simulated {:.3} s in {:.2} s wall (real-time factor {:.2}), {} steps ({} rejected), {:.0} evaluations per simulated s, {:.1} µs per evaluation{}",
            sim_s,
            wall_s,
            sim_s / wall_s.max(1e-9),
            st.accepted,
            st.rejected,
            st.evaluations as f64 / sim_s.max(1e-12),
            wall_s / (st.evaluations.max(1) as f64) * 1e6,
            stats
                .map(|s| format!(", {} messages recorded", s.messages))
                .unwrap_or_default()
        );
        result?;
        Ok(())
    }
}

fn summary_json(
    params: &Params,
    sim: &Simulation,
    runner: &Runner,
    gait: &Gait,
    sim_s: f64,
    wall_s: f64,
    result: &knee_sim::Result<()>,
) -> serde_json::Value {
    let st = sim.stats();
    let last = runner.cycles.last();
    let peak = |f: fn(&knee_sim::sim::CycleSummary) -> f64| {
        runner.cycles.iter().map(f).fold(0.0, f64::max)
    };
    let mut wear = serde_json::Map::new();
    if let Some(c) = last {
        for (name, m) in ["i", "ii", "iii"].iter().zip(&c.damage.methods) {
            wear.insert(
                name.to_string(),
                json!({
                    "medial_linear_mm_per_mc": m.medial_mm_per_mc(),
                    "lateral_linear_mm_per_mc": m.lateral_mm_per_mc(),
                    "volumetric_mm3_per_mc": m.volumetric_mm3_per_mc(),
                    "medial_damage_mm": m.medial_damage * 1e3,
                    "lateral_damage_mm": m.lateral_damage * 1e3,
                }),
            );
        }
    }
    json!({
        "real_time_factor": sim_s / wall_s.max(1e-9),
        "sim_time_s": sim_s,
        "wall_time_s": wall_s,
        "nodes": sim.wear_nodes.len(),
        "mesh_size_m": params.contact.mesh_size,
        "friction_model": params.friction.model,
        "gait": gait.description(),
        "steps": {
            "accepted": st.accepted,
            "rejected": st.rejected,
            "min_step_hits": st.min_step_hits,
            "evaluations": st.evaluations,
        },
        "detection": sim.contact.as_ref().and_then(|c| c.detection_stats()),
        "peak": {
            "medial_force_n": peak(|c| c.peak_medial_force_n),
            "lateral_force_n": peak(|c| c.peak_lateral_force_n),
            "max_pressure_pa": peak(|c| c.peak_max_pressure_pa),
        },
        "wear": wear,
        "wear_cycles": params.wear.cycles,
        "cycles": runner.cycles,
        "error": result.as_ref().err().map(|e| e.to_string()),
    })
}
