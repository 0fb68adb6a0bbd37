//! `knee_sim node`: the ROS 2 node.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context as _;
use clap::Args;
use knee_io::params::ros::NODE_NAME;
use knee_io::record::{RecordOptions, Recorder};
use knee_io::topics;
use knee_ros::input::Rejection;
use knee_ros::ros_args::{self, RosArgs};
use knee_ros::{DriverPhysics, LogLevel, NodeConfig, NodeError};

use super::gait_source::GaitSourceArgs;
use super::{ParamArgs, UsageError};

#[derive(Debug, Clone, Args)]
pub struct NodeArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    // --gait FILE: flexion and load fed at the file's sample times instead of
    // subscribing to them (repeated; a bag's inputs read from the node's remapped input
    // topics), with the gait.* parameters (cyclic, smoothing_cutoff).
    #[command(flatten)]
    pub gait: GaitSourceArgs,
    /// Play the --gait once instead of repeating it.
    #[arg(long)]
    pub gait_once: bool,
    /// Serve a live view in Foxglove's own schemas over the Foxglove WebSocket protocol on
    /// ADDR (default 127.0.0.1:8765), next to the ROS topics: the implant meshes, the
    /// femur transform, the contact pressures and wear map, and plot channels.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = knee_viz::DEFAULT_ADDR)]
    pub foxglove: Option<String>,
    /// Write the same Foxglove view to this MCAP file (Foxglove schemas, protobuf).
    #[arg(long, value_name = "VIEW.mcap")]
    pub foxglove_mcap: Option<PathBuf>,
    /// Record every input and output topic to this MCAP file as rosbag2 writes it (zstd
    /// chunks, QoS metadata; the record.* parameters), or rosbag2 folder with --bag-dir.
    #[arg(long, value_name = "OUT.mcap")]
    pub record: Option<PathBuf>,
    /// With --record: write a rosbag2 folder (metadata.yaml + NAME_0.mcap) instead of
    /// one .mcap file.
    #[arg(long, requires = "record")]
    pub bag_dir: bool,
    /// Stop after this many seconds of node-clock time have passed (under use_sim_time,
    /// /clock time; a /clock that jumps back, as a looping replay's does, does not count
    /// backwards).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Publish /clock (rosgraph_msgs/Clock) with the simulation time: the node is the
    /// time source.
    #[arg(long)]
    pub clock: bool,
    /// Give the physics thread CPU N alone and move every other thread of the node
    /// (publishing, subscriptions, parameter services, DDS) to the other CPUs, so that
    /// publishing and heavy subscribers never slow the physics. Linux; refused if the
    /// process may not run on N or on no other CPU (see `taskset`).
    #[arg(long, value_name = "N")]
    pub physics_cpu: Option<usize>,
    /// Threads for the physics: 1, or 2 to give half of the contact detection and one
    /// condyle's pressures and friction to a second thread (bit-identical results,
    /// ≈ 1.5× the compute capacity at h = 0.4 mm when a core is free for it). Default:
    /// 2 when the node may run on 3 or more CPUs (one each for the physics, its second
    /// thread, and publishing with DDS), else 1. With --physics-cpu the second thread
    /// runs on the other CPUs.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(1..=2))]
    pub physics_threads: Option<u8>,
    /// A ROS 2 argument block, ended by `--` or the end of the line: -p NAME:=VALUE,
    /// --params-file FILE, -r FROM:=TO, -r __node:=NAME, -r __ns:=/NS, --log-level L.
    #[arg(long = "ros-args", num_args = 0.., allow_hyphen_values = true, value_terminator = "--", value_name = "ARG")]
    pub ros_args: Option<Vec<String>>,
}

/// `ROS_DOMAIN_ID` (0 when unset or empty).
pub fn domain_id() -> Result<u16, UsageError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(v) if v.trim().is_empty() => Ok(0),
        Ok(v) => match v.trim().parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => Err(UsageError(format!(
                "ROS_DOMAIN_ID={v}: expected an integer from 0 to 232"
            ))),
        },
    }
}

/// Whether the environment asks ROS 2 to stay on this host.
pub fn env_localhost_only() -> bool {
    std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v.trim() == "1")
        || std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .is_ok_and(|v| v.trim().eq_ignore_ascii_case("localhost"))
}

/// Stop flag set by SIGINT and SIGTERM.
pub fn stop_on_signals() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [libc::SIGINT, libc::SIGTERM] {
        let s = stop.clone();
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        let _ =
            unsafe { signal_hook_registry::register(sig, move || s.store(true, Ordering::SeqCst)) };
    }
    stop
}

/// The `--ros-args` block: from clap, or re-split from the raw command line (so that a
/// block in the middle, ended by `--`, is found too).
pub fn ros_block(given: &Option<Vec<String>>, node: &str) -> Result<RosArgs, UsageError> {
    let raw: Vec<String> = std::env::args().collect();
    let (_, block) = ros_args::split_command_line(&raw);
    let block = if block.is_empty() {
        given.clone().unwrap_or_default()
    } else {
        block
    };
    let ros = ros_args::parse(&block, node).map_err(UsageError)?;
    // DDS Security: refused under Enforce (knee_sim cannot secure its traffic), said
    // aloud under Permissive; see knee_ros::security.
    match knee_ros::security::check_env(ros.enclave.as_deref()).map_err(UsageError)? {
        knee_ros::security::Security::Off => {}
        knee_ros::security::Security::Unsecured(w) => eprintln!("warning: {w}"),
    }
    Ok(ros)
}

impl NodeArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let ros = ros_block(&self.ros_args, NODE_NAME)?;
        let node_name = ros
            .node_name
            .clone()
            .unwrap_or_else(|| NODE_NAME.to_string());
        let mut files = self.params.params_file.clone();
        files.extend(ros.params_files.iter().cloned());
        let mut overrides = self.params.param.clone();
        overrides.extend(ros.params.iter().cloned());
        let mut params = knee_io::params::ros::load(&files, &overrides, &node_name)?;
        if env_localhost_only() {
            params.localhost_only = true;
        }
        if let Some(d) = self.duration {
            if !(d > 0.0 && d.is_finite()) {
                return Err(UsageError(format!("--duration {d}: must be > 0")).into());
            }
        }
        let mut config = NodeConfig::new(params.clone());
        config.node_name = node_name;
        config.namespace = ros.namespace.clone().unwrap_or_else(|| "/".into());
        config.remaps = ros.remaps.clone();
        config.domain_id = domain_id()?;
        config.duration = self.duration;
        config.publish_clock = self.clock;
        config.physics_cpu = self.physics_cpu;
        config.gait_loop = !self.gait_once;
        config.rosout = ros.rosout.unwrap_or(true);
        config.stdout_logs = ros.stdout.unwrap_or(true);
        config.log_level = match ros.log_level.as_deref() {
            Some("debug") => LogLevel::Debug,
            Some("warn") => LogLevel::Warn,
            Some("error") => LogLevel::Error,
            Some("fatal") => LogLevel::Fatal,
            _ => LogLevel::Info,
        };
        let names = ros_args::Names::new(&config.namespace, &config.node_name, &config.remaps)
            .map_err(UsageError)?;
        if self.gait.gait.is_some() {
            config.gait = Some(self.gait.source()?.load_from_topics(
                &params.sim.gait,
                &names.topic(topics::FLEXION_ANGLE.node_name()),
                &names.topic(topics::FEMUR_LOAD.node_name()),
            )?);
        }
        let mut physics = Box::new(DriverPhysics::new(&params.sim, config.gait.as_ref())?);
        let threads = match self.physics_threads {
            Some(n) => n as usize,
            // a core for each of the physics' two threads and one for the rest
            None if std::thread::available_parallelism().is_ok_and(|n| n.get() >= 3) => 2,
            None => 1,
        };
        physics.set_threads(threads)?;
        if let Some(r) = &self.record {
            let opts = RecordOptions::from(&params.record).bag_dir(self.bag_dir);
            config.record = Some(Recorder::create(r, opts)?);
        }
        config.stop = stop_on_signals();
        let views: Vec<Arc<knee_viz::View>> =
            super::foxglove_views(self.foxglove.as_deref(), self.foxglove_mcap.as_deref())?
                .into_iter()
                .map(Arc::new)
                .collect();
        config.viewers = views
            .iter()
            .map(|v| v.clone() as Arc<dyn knee_io::outputs::EventSink>)
            .collect();
        let summary = knee_ros::run(config, physics);
        // the node has let go of its viewers: finish them
        for v in views {
            if let Ok(v) = Arc::try_unwrap(v) {
                v.close()?;
            }
        }
        let summary = match summary {
            Ok(s) => s,
            Err(NodeError::Config(m)) | Err(NodeError::Network(m)) => {
                return Err(UsageError(m).into())
            }
            Err(e) => return Err(e).context("knee_sim node"),
        };
        let dropped: Vec<String> = Rejection::ALL
            .iter()
            .filter_map(|&r| {
                let n = summary.inputs.dropped(r);
                (n > 0).then(|| format!("{n} {}", r.key().trim_start_matches("dropped_")))
            })
            .collect();
        eprintln!(
            "knee_sim node: {:.3} s simulated in {:.3} s ({:.3}x real time), {} divergences, {} overruns, {} inputs dropped{}",
            summary.simulated,
            summary.wall_time,
            summary.simulated / summary.wall_time.max(1e-9),
            summary.divergences,
            summary.overruns,
            summary.inputs.dropped_total(),
            if dropped.is_empty() {
                String::new()
            } else {
                format!(" ({})", dropped.join(", "))
            }
        );
        Ok(())
    }
}
