//! The real-time node: DDS participant and ROS 2 node, input subscriptions, the
//! physics thread, the publishing thread, diagnostics, run-time parameters.
//!
//! Threads:
//! * **physics** — owns the [`NodePhysics`]; advances it towards the node clock in
//!   increments that end at the next publishing instant (`k / publish_rate`,
//!   `k / pressure_rate`), never beyond the newest input stamp (unless the inputs timed
//!   out, then it holds them and says so); takes snapshots at those instants and sends
//!   them to the publishing thread; writes `/diagnostics` once a second.
//! * **publishing** — turns snapshots into messages, publishes and records them.
//! * **subscriptions** — receives flexion, load and `/clock`, validates and stamps the
//!   samples, wakes the physics thread.
//! * **spinner** — ros2-client's discovery, parameter services and rosout.
//! * **gait feeder** (`--gait`) — delivers the gait's samples at their time.
//! * the caller's thread waits for the stop flag or the duration, then stops the rest.

use std::collections::{BTreeMap, HashMap};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use futures::{FutureExt, StreamExt};
use nalgebra::Vector3;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::log::LogLevel;
use ros2_client::rosout::RosoutRaw;
use ros2_client::{
    Context, Name, Node, NodeLoggingHandle, NodeName, NodeOptions, ParameterValue, Publisher,
    QosProfile, Subscription,
};
use serde_yaml_ng::Value;

use super::clock::NodeClock;
use super::gait_feed::GaitFeed;
use super::input::{InputBuffer, InputCounters, Rejection, Which};
use super::netns;
use super::outputs;
use super::physics::{NodePhysics, Snapshot, WearSnapshot};
use super::ros_args::Names;
use super::ros_types::{self, parameter_to_yaml, type_name, yaml_to_parameter};
use crate::gait::Gait;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use crate::msgs::geometry_msgs::WrenchStamped;
use crate::msgs::rosgraph_msgs::Clock;
use crate::msgs::std_msgs::{Float64, Header};
use crate::msgs::{self, RosMessage};
use crate::params::{OverrunPolicy, Params};
use crate::record::{Channel, Qos, Recorder};
use crate::Error;

/// Default topic names, relative to the node's namespace unless absolute: the names of
/// [`crate::topics`] (as recordings name them) without their leading `/`, except the
/// global `/tf`, `/diagnostics` and `/clock`.
pub mod topics {
    use crate::topics as abs;

    const fn relative(name: &'static str) -> &'static str {
        name.split_at(1).1
    }

    pub const FLEXION: &str = relative(abs::FLEXION_ANGLE);
    pub const LOAD: &str = relative(abs::FEMUR_LOAD);
    pub const POSE: &str = relative(abs::FEMUR_POSE);
    pub const TWIST: &str = relative(abs::FEMUR_TWIST);
    pub const PRESSURE: &str = relative(abs::CONTACT_PRESSURE);
    pub const CONTACT: &str = relative(abs::CONTACT);
    pub const FRICTION: &str = relative(abs::FRICTION);
    pub const WEAR: &str = relative(abs::WEAR);
    pub const WEAR_MAP: &str = relative(abs::WEAR_MAP);
    pub const SURFACES: &str = relative(abs::SURFACES);
    pub const TF: &str = abs::TF;
    pub const DIAGNOSTICS: &str = abs::DIAGNOSTICS;
    pub const CLOCK: &str = abs::CLOCK;
}

/// Parameters the node lets change while it runs (validated by `Params::with`, applied
/// at the next increment). Every other parameter is rejected with a reason.
pub fn runtime_settable(name: &str) -> bool {
    name.starts_with("friction.")
        || matches!(
            name,
            "publish_rate" | "pressure_rate" | "input_timeout" | "overrun_policy"
        )
}

/// Physics backlog above which `/diagnostics` says WARN [s] (at least three pose periods).
pub const LAG_WARN: f64 = 0.1;
/// Physics backlog above which `/diagnostics` says ERROR [s].
pub const LAG_ERROR: f64 = 1.0;
/// How long a divergence keeps `/diagnostics` at ERROR [s of wall time].
const DIVERGENCE_LATCH: Duration = Duration::from_secs(5);
/// Longest single increment [s].
pub const MAX_INCREMENT: f64 = 0.005;

/// Why the node could not run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A real network interface is present and DDS may not use it.
    #[error("{0}")]
    Network(String),
    /// Bad names, arguments or parameters (exit status 2).
    #[error("{0}")]
    Config(String),
    /// DDS or ROS 2 set-up failed.
    #[error("DDS: {0}")]
    Dds(String),
    /// A library error (recording, gait file).
    #[error(transparent)]
    Lib(#[from] Error),
}

/// Everything the node needs besides its physics.
pub struct NodeConfig {
    /// The parameters (every one is declared as a ROS parameter).
    pub params: Params,
    /// Node name (`-r __node:=`), default `knee_sim`.
    pub node_name: String,
    /// Namespace (`-r __ns:=`), default `/`.
    pub namespace: String,
    /// Topic remapping rules `(from, to)`.
    pub remaps: Vec<(String, String)>,
    /// DDS domain (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Feed the inputs from a gait (at its sample times, see [`GaitFeed`]) instead of
    /// subscribing to them.
    pub gait: Option<Gait>,
    /// Repeat the gait (default true).
    pub gait_loop: bool,
    /// Record every input and output topic. Only the publishing and input threads
    /// write to it (never the physics thread), without blocking: a full queue drops
    /// messages, counted and logged at close. Closed (summary, index) when the node
    /// stops.
    pub record: Option<Recorder>,
    /// Stop after this much node-clock time has passed [s] (summed over /clock jumps back).
    pub duration: Option<f64>,
    /// Publish `/clock` with the simulation time (the node is the time source).
    pub publish_clock: bool,
    /// Set to stop the node (signal handlers, tests).
    pub stop: Arc<AtomicBool>,
    /// Log to /rosout (default true).
    pub rosout: bool,
    /// Log to stderr (default true).
    pub stdout_logs: bool,
    /// Lowest level logged (default info).
    pub log_level: LogLevel,
}

impl NodeConfig {
    /// Defaults: node `knee_sim` in `/`, domain 0, no gait, no recording.
    pub fn new(params: Params) -> NodeConfig {
        NodeConfig {
            params,
            node_name: crate::params::ros::NODE_NAME.to_string(),
            namespace: "/".to_string(),
            remaps: Vec::new(),
            domain_id: 0,
            gait: None,
            gait_loop: true,
            record: None,
            duration: None,
            publish_clock: false,
            stop: Arc::new(AtomicBool::new(false)),
            rosout: true,
            stdout_logs: true,
            log_level: LogLevel::Info,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Simulation time reached [s].
    pub sim_time: f64,
    /// Simulation time integrated [s]: `sim_time` less the start, summed over restarts
    /// (a /clock jump back, a divergence).
    pub simulated: f64,
    /// Wall time of the run [s].
    pub wall_time: f64,
    /// Messages published per topic.
    pub published: BTreeMap<String, u64>,
    /// Inputs accepted and dropped.
    pub inputs: InputCounters,
    /// Divergences (each followed by a reset).
    pub divergences: u64,
    /// Increments that took longer (wall time) than the simulation time they covered.
    pub overruns: u64,
    /// Wall time spent inside `advance_to` [s].
    pub compute_time: f64,
    /// The physics' integrator counters at the end.
    pub physics: super::physics::PhysicsStats,
}

// ---------------------------------------------------------------------------------
// Logging: stderr and /rosout.

struct Logger {
    handle: Option<NodeLoggingHandle>,
    name: String,
    clock: Arc<NodeClock>,
    stdout: bool,
    min: u8,
    limited: Mutex<HashMap<String, (Instant, u64)>>,
}

impl Logger {
    fn log(&self, level: LogLevel, msg: &str) {
        if (level as u8) < self.min {
            return;
        }
        let ns = self
            .clock
            .now_ns()
            .unwrap_or_else(super::clock::wall_now_ns);
        if self.stdout {
            let tag = match level {
                LogLevel::Fatal => "FATAL",
                LogLevel::Error => "ERROR",
                LogLevel::Warn => "WARN",
                LogLevel::Info => "INFO",
                LogLevel::Debug => "DEBUG",
            };
            eprintln!("[{tag}] [{:.6}] [{}]: {msg}", ns as f64 * 1e-9, self.name);
        }
        if let Some(h) = &self.handle {
            h.rosout_raw(
                ros2_client::builtin_interfaces::Time::from_nanos(ns),
                level,
                &self.name,
                msg,
                file!(),
                "knee_sim::node",
                line!(),
            );
        }
    }
    fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg)
    }
    fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg)
    }
    fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg)
    }
    /// At most once a second per key; says how many were suppressed.
    fn limited(&self, level: LogLevel, key: &str, msg: &str) {
        let mut map = self.limited.lock().unwrap_or_else(|e| e.into_inner());
        let now = Instant::now();
        let e = map
            .entry(key.to_string())
            .or_insert((now - Duration::from_secs(10), 0));
        if now.duration_since(e.0) >= Duration::from_secs(1) {
            let extra = if e.1 > 0 {
                format!(" ({} more like this in the last second)", e.1)
            } else {
                String::new()
            };
            *e = (now, 0);
            drop(map);
            self.log(level, &format!("{msg}{extra}"));
        } else {
            e.1 += 1;
        }
    }
}

// ---------------------------------------------------------------------------------
// Shared state.

struct Inputs {
    buf: Mutex<InputBuffer>,
    cv: Condvar,
}

impl Inputs {
    fn lock(&self) -> std::sync::MutexGuard<'_, InputBuffer> {
        self.buf.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The recording of a run, shared by the threads that write to it (publishing, input
/// subscriptions, gait feeder). Writing never blocks: a full queue drops the message
/// (counted by the [`Recorder`], warned about at most once a second); a failed writer
/// (disk full, ...) is reported once and recording stops.
struct Recording {
    rec: Recorder,
    log: Arc<Logger>,
    failed: AtomicBool,
}

impl Recording {
    fn channel<M: RosMessage>(&self, topic: &str, qos: Qos) -> Result<Channel<M>, NodeError> {
        Ok(self.rec.channel::<M>(topic, qos)?)
    }

    /// Record `msg` with receive (log) time `log_ns` and publish time `publish_ns`.
    fn write<M: RosMessage>(&self, ch: &Channel<M>, log_ns: i64, publish_ns: i64, msg: &M) {
        if self.failed.load(Ordering::Relaxed) {
            return;
        }
        let (log_ns, publish_ns) = (log_ns.max(0) as u64, publish_ns.max(0) as u64);
        match self
            .rec
            .write_with_publish_time(ch, log_ns, publish_ns, msg)
        {
            Ok(true) => {}
            Ok(false) => {
                let dropped = self.rec.dropped();
                self.log.limited(
                    LogLevel::Warn,
                    "recording-queue",
                    &format!(
                        "recording queue full: {} message not recorded ({dropped} dropped so far)",
                        ch.topic()
                    ),
                );
            }
            Err(e) => {
                if !self.failed.swap(true, Ordering::Relaxed) {
                    self.log.error(&format!("recording stopped: {e}"));
                }
            }
        }
    }

    /// Close the file and log what it holds, with the drops per topic.
    fn close(self) -> Result<(), NodeError> {
        let stats = self.rec.close()?;
        if stats.dropped > 0 {
            self.log.warn(&stats.to_string());
        } else {
            self.log.info(&stats.to_string());
        }
        Ok(())
    }
}

enum Out {
    State {
        snap: Box<Snapshot>,
        stamp: i64,
        pose: bool,
        contact: bool,
    },
    Wear(Box<WearSnapshot>, i64),
    Diagnostics(DiagnosticArray, i64),
}

// ---------------------------------------------------------------------------------
// Publishing thread.

struct Pub<M: RosMessage + ros2_client::Message> {
    publisher: Publisher<M>,
    topic: String,
    /// The topic's channel in the recording, if recording.
    channel: Option<Channel<M>>,
    count: u64,
}

impl<M: RosMessage + ros2_client::Message> Pub<M> {
    /// A publisher offering `qos`, recorded (with that QoS) into `rec` if given.
    fn new(
        node: &mut Node,
        topic: &str,
        qos: Qos,
        rec: Option<&Recording>,
    ) -> Result<Pub<M>, NodeError> {
        let name =
            Name::parse(topic).map_err(|e| NodeError::Config(format!("topic {topic}: {e}")))?;
        let profile = ros_types::profile(qos);
        let t = node
            .create_topic(&name, type_name::<M>(), &profile)
            .map_err(|e| NodeError::Dds(format!("topic {topic}: {e:?}")))?;
        let publisher = node
            .create_publisher::<M>(&t, Some(profile))
            .map_err(|e| NodeError::Dds(format!("publisher {topic}: {e:?}")))?;
        Ok(Pub {
            publisher,
            topic: topic.to_string(),
            channel: rec.map(|r| r.channel(topic, qos)).transpose()?,
            count: 0,
        })
    }
}

struct Publishers {
    pose: Pub<msgs::geometry_msgs::PoseStamped>,
    tf: Pub<msgs::tf2_msgs::TFMessage>,
    twist: Pub<msgs::geometry_msgs::TwistStamped>,
    pressure: Pub<msgs::sensor_msgs::PointCloud2>,
    contact: Pub<msgs::knee_sim_msgs::ContactState>,
    friction: Pub<WrenchStamped>,
    wear: Pub<msgs::knee_sim_msgs::WearState>,
    wear_map: Pub<msgs::sensor_msgs::PointCloud2>,
    diagnostics: Pub<DiagnosticArray>,
    surfaces: Pub<msgs::visualization_msgs::MarkerArray>,
    clock: Option<Pub<Clock>>,
}

struct PublishCtx {
    recording: Option<Arc<Recording>>,
    log: Arc<Logger>,
}

impl PublishCtx {
    /// Publish `msg` stamped `ns` and record it with log and publish time `ns`.
    fn send<M: RosMessage + ros2_client::Message>(&mut self, p: &mut Pub<M>, msg: M, ns: i64) {
        if let (Some(r), Some(ch)) = (&self.recording, &p.channel) {
            r.write(ch, ns, ns, &msg);
        }
        match p.publisher.publish(msg) {
            Ok(()) => p.count += 1,
            Err(e) => self.log.limited(
                LogLevel::Warn,
                &p.topic,
                &format!("publishing {} failed: {e}", p.topic),
            ),
        }
    }
}

fn publishing_thread(
    mut pubs: Publishers,
    mut ctx: PublishCtx,
    rx: mpsc::Receiver<Out>,
) -> BTreeMap<String, u64> {
    let stamp = |ns: i64| Time::from_nanos(ns);
    for out in rx {
        match out {
            Out::State {
                snap,
                stamp: ns,
                pose,
                contact,
            } => {
                let t = stamp(ns);
                if pose {
                    if let Some(c) = pubs.clock.as_mut() {
                        ctx.send(c, Clock { clock: t }, ns);
                    }
                    ctx.send(&mut pubs.pose, outputs::pose(&snap, t), ns);
                    ctx.send(&mut pubs.tf, outputs::tf(&snap, t), ns);
                    ctx.send(&mut pubs.twist, outputs::twist(&snap, t), ns);
                }
                if contact {
                    ctx.send(&mut pubs.contact, outputs::contact(&snap, t), ns);
                    ctx.send(&mut pubs.friction, outputs::friction(&snap, t), ns);
                    ctx.send(&mut pubs.pressure, outputs::pressure_cloud(&snap, t), ns);
                }
            }
            Out::Wear(w, ns) => {
                let t = stamp(ns);
                ctx.send(&mut pubs.wear, outputs::wear(&w, t), ns);
                ctx.send(&mut pubs.wear_map, outputs::wear_map(&w, t), ns);
            }
            Out::Diagnostics(d, ns) => ctx.send(&mut pubs.diagnostics, d, ns),
        }
    }
    let mut counts = BTreeMap::new();
    macro_rules! count {
        ($($p:expr),*) => {$( *counts.entry($p.topic.clone()).or_insert(0) += $p.count; )*};
    }
    count!(
        pubs.pose,
        pubs.tf,
        pubs.twist,
        pubs.pressure,
        pubs.contact,
        pubs.friction,
        pubs.wear,
        pubs.wear_map,
        pubs.diagnostics,
        pubs.surfaces
    );
    if let Some(c) = &pubs.clock {
        counts.insert(c.topic.clone(), c.count);
    }
    counts
}

// ---------------------------------------------------------------------------------
// Run-time parameters.

struct LiveParams {
    current: Mutex<Params>,
    tx: Mutex<mpsc::Sender<(String, Value)>>,
}

impl LiveParams {
    fn validate(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        let yaml = parameter_to_yaml(value);
        let cur = self
            .current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        let new = cur.with(name, yaml).map_err(|e| e.to_string())?;
        if new == cur || runtime_settable(name) {
            Ok(())
        } else {
            Err(format!(
                "`{name}` cannot change while the node runs (run-time settable: friction.*, \
                 publish_rate, pressure_rate, input_timeout, overrun_policy); restart with \
                 -p {name}:=VALUE"
            ))
        }
    }

    fn apply(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        let yaml = parameter_to_yaml(value);
        let mut cur = self.current.lock().unwrap_or_else(|e| e.into_inner());
        let new = cur.with(name, yaml.clone()).map_err(|e| e.to_string())?;
        if new == *cur {
            return Ok(());
        }
        if !runtime_settable(name) {
            return Err(format!("`{name}` cannot change while the node runs"));
        }
        *cur = new;
        let _ = self
            .tx
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .send((name.to_string(), yaml));
        Ok(())
    }
}

// ---------------------------------------------------------------------------------
// Physics thread.

struct PhysicsShared {
    clock: Arc<NodeClock>,
    inputs: Arc<Inputs>,
    log: Arc<Logger>,
    out: mpsc::Sender<Out>,
    stop: Arc<AtomicBool>,
    params_rx: mpsc::Receiver<(String, Value)>,
    node_fqn: String,
    state_topic: String,
}

struct PhysicsResult {
    t: f64,
    simulated: f64,
    divergences: u64,
    overruns: u64,
    compute: f64,
    stats: super::physics::PhysicsStats,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum RunState {
    WaitingForClock,
    WaitingForInputs,
    Running,
    Holding,
}

impl RunState {
    fn text(&self) -> &'static str {
        match self {
            RunState::WaitingForClock => "waiting for /clock",
            RunState::WaitingForInputs => "waiting for the first flexion and load messages",
            RunState::Running => "running",
            RunState::Holding => "input timeout: holding the last input",
        }
    }
}

/// The first publishing instant `k / rate` after `t` [s] (an instant within 1e-6
/// periods of `t` counts as reached).
pub fn grid_next(t: f64, rate: f64) -> f64 {
    ((t * rate + 1e-6).floor() + 1.0) / rate
}

/// The last instant at or before `t` [s] of the grid `k / rate`.
pub fn grid_last(t: f64, rate: f64) -> f64 {
    (t * rate + 1e-6).floor() / rate
}

/// Where the physics' next increment from `t` ends [s]: at the next pose or pressure
/// instant, at `target` (the newest input; never beyond), or after [`MAX_INCREMENT`],
/// whichever comes first.
pub fn increment_end(t: f64, next_pose: f64, next_press: f64, target: f64) -> f64 {
    next_pose.min(next_press).min(target).min(t + MAX_INCREMENT)
}

fn physics_thread(
    mut physics: Box<dyn NodePhysics>,
    sh: PhysicsShared,
    mut params: Params,
) -> PhysicsResult {
    let mut t = physics.time();
    let mut next_pose = grid_next(t, params.publish_rate);
    let mut next_press = grid_next(t, params.pressure_rate);
    let mut divergences = 0u64;
    let mut last_divergence: Option<(Instant, String)> = None;
    let mut overruns = 0u64;
    let mut cycles_completed = 0u64;
    let mut simulated = 0.0;
    let mut overruns_at_diag = 0u64;
    let mut compute = Duration::ZERO;
    let mut coarsened: Vec<String> = Vec::new();
    let mut coarsen_hold_until = Instant::now();
    let mut backlog_since: Option<Instant> = None;
    let mut coarsest_said = false;
    let mut state = RunState::WaitingForClock;
    let mut last_state = state;
    let mut last_dropped = 0u64;
    // Diagnostics period bookkeeping.
    let mut diag_at = Instant::now();
    let mut diag_t = t;
    let mut diag_clock = sh.clock.t();
    let mut diag_compute = Duration::ZERO;
    let mut backlog_max = 0.0f64;
    let mut flexion_moment = 0.0f64;
    let mut started = false;

    loop {
        if sh.stop.load(Ordering::SeqCst) {
            break;
        }
        // Run-time parameter changes, applied between increments.
        while let Ok((name, value)) = sh.params_rx.try_recv() {
            match params.with(&name, value.clone()) {
                Ok(p) => params = p,
                Err(e) => {
                    sh.log.error(&format!("parameter {name}: {e}"));
                    continue;
                }
            }
            if let Err(e) = physics.set_parameter(&name, &value) {
                sh.log.error(&format!("physics refused {name}: {e}"));
            } else {
                sh.log.info(&format!(
                    "parameter {name} := {} applied at t = {t:.4} s",
                    serde_yaml_ng::to_string(&value).unwrap_or_default().trim()
                ));
            }
            next_pose = grid_next(t, params.publish_rate);
            next_press = grid_next(t, params.pressure_rate);
        }
        if sh.clock.take_jump() {
            let t_new = sh.clock.t().unwrap_or(t);
            sh.inputs.lock().clear();
            physics.reset(t_new);
            t = physics.time();
            next_pose = grid_next(t, params.publish_rate);
            next_press = grid_next(t, params.pressure_rate);
            sh.log.warn(&format!(
                "/clock jumped back to t = {t_new:.3} s: inputs cleared, physics restarted"
            ));
        }

        let t_now = sh.clock.t();
        let (known, counters) = {
            let b = sh.inputs.lock();
            (b.known_until(), b.counters())
        };
        let (target, input_limited) = match (t_now, known) {
            (None, _) => {
                state = RunState::WaitingForClock;
                (None, false)
            }
            (Some(_), None) => {
                state = RunState::WaitingForInputs;
                (None, true)
            }
            // Following the clock rather than the inputs, the physics advances to the
            // last publishing instant before `now`, not to `now` itself: chasing a
            // clock that moves on while it computes would make increments as short as
            // their own computation (each an "overrun"), and nothing is published
            // between the instants anyway.
            (Some(now), Some(k)) => {
                let last_instant = grid_last(now, params.publish_rate.max(params.pressure_rate));
                if now - k > params.input_timeout {
                    state = RunState::Holding;
                    (Some(last_instant), false)
                } else {
                    state = RunState::Running;
                    if k < now {
                        (Some(k), true)
                    } else {
                        (Some(last_instant), false)
                    }
                }
            }
        };
        if state != last_state {
            match state {
                RunState::Holding => sh.log.warn(&format!(
                    "no input for more than input_timeout = {} s: holding the last input",
                    params.input_timeout
                )),
                RunState::Running if last_state == RunState::Holding => {
                    sh.log.info("inputs are back: following them again")
                }
                _ => {}
            }
            last_state = state;
        }
        let backlog = match (target, t_now) {
            (Some(tg), _) => (tg - t).max(0.0),
            _ => 0.0,
        };
        backlog_max = backlog_max.max(backlog);

        // Overrun policy: coarsen when behind for more than a second.
        if backlog > LAG_WARN {
            let since = *backlog_since.get_or_insert_with(Instant::now);
            if params.overrun_policy == OverrunPolicy::Coarsen
                && since.elapsed() > Duration::from_secs(1)
                && Instant::now() >= coarsen_hold_until
            {
                if physics.coarsen() {
                    let m = physics.stats().mesh_size;
                    let msg = format!(
                        "physics {backlog:.3} s behind the clock: coarsened the contact mesh to {:.2} mm",
                        m * 1e3
                    );
                    sh.log.warn(&msg);
                    coarsened.push(format!("{:.2} mm at t = {t:.2} s", m * 1e3));
                    coarsen_hold_until = Instant::now() + Duration::from_secs(2);
                    backlog_since = None;
                } else if !coarsest_said {
                    sh.log.warn("physics behind the clock and the contact mesh is already the coarsest: falling behind");
                    coarsest_said = true;
                }
            }
        } else {
            backlog_since = None;
        }

        // Diagnostics, once a second of wall time.
        if diag_at.elapsed() >= Duration::from_secs(1) {
            let wall = diag_at.elapsed().as_secs_f64();
            let now_t = sh.clock.t();
            let stats = physics.stats();
            let rtf = (t - diag_t) / wall;
            let clock_ratio = match (now_t, diag_clock) {
                (Some(a), Some(b)) if a > b => (t - diag_t) / (a - b),
                _ => f64::NAN,
            };
            let capacity = if diag_compute.is_zero() {
                f64::INFINITY
            } else {
                (t - diag_t) / diag_compute.as_secs_f64()
            };
            let dropped_now = counters.dropped_total() - last_dropped;
            last_dropped = counters.dropped_total();
            let lag = now_t.map(|n| n - t).unwrap_or(f64::NAN);
            let input_age = match (now_t, known) {
                (Some(n), Some(k)) => n - k,
                _ => f64::NAN,
            };
            let diverged_recent = last_divergence
                .as_ref()
                .filter(|(at, _)| at.elapsed() < DIVERGENCE_LATCH);
            let new_overruns = overruns - overruns_at_diag;
            overruns_at_diag = overruns;
            let (rt_level, rt_msg) = if diverged_recent.is_some() {
                (
                    DiagnosticStatus::ERROR,
                    "simulation diverged and was reset".to_string(),
                )
            } else if backlog_max > LAG_ERROR {
                (
                    DiagnosticStatus::ERROR,
                    format!(
                        "physics {backlog_max:.2} s behind the clock ({})",
                        policy_text(&params)
                    ),
                )
            } else if backlog_max > LAG_WARN.max(3.0 / params.publish_rate) || new_overruns > 0 {
                (
                    DiagnosticStatus::WARN,
                    format!(
                        "physics behind the clock: backlog {backlog_max:.3} s, {new_overruns} overruns ({})",
                        policy_text(&params)
                    ),
                )
            } else {
                (DiagnosticStatus::OK, "keeping up".to_string())
            };
            let (in_level, in_msg) = match state {
                RunState::Holding => (DiagnosticStatus::WARN, state.text().to_string()),
                RunState::WaitingForInputs | RunState::WaitingForClock => {
                    (DiagnosticStatus::WARN, state.text().to_string())
                }
                _ if dropped_now > 0 => (
                    DiagnosticStatus::WARN,
                    format!("{dropped_now} bad input messages dropped in the last second"),
                ),
                _ => (DiagnosticStatus::OK, "inputs ok".to_string()),
            };
            let mut in_values = vec![
                ("input_age_s", format!("{input_age:.4}")),
                ("input_timeout_s", format!("{}", params.input_timeout)),
                (
                    "holding_last_input",
                    (state == RunState::Holding).to_string(),
                ),
                ("flexion_accepted", counters.flexion_accepted.to_string()),
                ("load_accepted", counters.load_accepted.to_string()),
                ("thinned", counters.thinned.to_string()),
                ("dropped_total", counters.dropped_total().to_string()),
            ];
            for r in Rejection::ALL {
                in_values.push((r.key(), counters.dropped(r).to_string()));
            }
            let name = |s: &str| format!("{}: {s}", sh.node_fqn.trim_start_matches('/'));
            let statuses = vec![
                outputs::status(
                    &name("real-time"),
                    rt_level,
                    rt_msg,
                    vec![
                        ("real_time_factor", format!("{rtf:.4}")),
                        ("clock_ratio", format!("{clock_ratio:.4}")),
                        ("compute_capacity", format!("{capacity:.3}")),
                        ("lag_s", format!("{lag:.4}")),
                        ("physics_backlog_s", format!("{backlog_max:.4}")),
                        ("overruns", overruns.to_string()),
                        ("overrun_policy", policy_text(&params).to_string()),
                        ("coarsened", coarsened.join("; ")),
                        ("sim_time_s", format!("{t:.4}")),
                        ("step_size_s", format!("{:.3e}", stats.last_step)),
                        ("accepted_steps", stats.accepted_steps.to_string()),
                        ("rejected_steps", stats.rejected_steps.to_string()),
                        ("min_step_hits", stats.min_step_hits.to_string()),
                        ("mesh_size_m", format!("{:.6}", stats.mesh_size)),
                        ("flexion_moment_nm", format!("{flexion_moment:.4}")),
                        ("publish_rate_hz", format!("{}", params.publish_rate)),
                        ("pressure_rate_hz", format!("{}", params.pressure_rate)),
                    ],
                ),
                outputs::status(&name("inputs"), in_level, in_msg, in_values),
                outputs::status(
                    &name("state"),
                    if diverged_recent.is_some() {
                        DiagnosticStatus::ERROR
                    } else if state == RunState::Running {
                        DiagnosticStatus::OK
                    } else {
                        DiagnosticStatus::WARN
                    },
                    state.text(),
                    vec![
                        ("state", state.text().to_string()),
                        ("divergences", divergences.to_string()),
                        (
                            "last_divergence",
                            last_divergence
                                .as_ref()
                                .map(|d| d.1.clone())
                                .unwrap_or_default(),
                        ),
                        ("topic_prefix", sh.state_topic.clone()),
                    ],
                ),
            ];
            let ns = sh.clock.now_ns().unwrap_or_else(|| sh.clock.stamp_ns(t));
            let _ = sh.out.send(Out::Diagnostics(
                outputs::diagnostics(Time::from_nanos(ns), statuses),
                ns,
            ));
            diag_at = Instant::now();
            diag_t = t;
            diag_clock = now_t;
            diag_compute = Duration::ZERO;
            backlog_max = 0.0;
        }

        if !started {
            if let Some(k) = known {
                // Start the physics at the first instant both inputs are known
                // instead of integrating the time before them.
                let first = sh.inputs.lock().first_known().unwrap_or(k);
                if first > t {
                    physics.reset(first);
                    t = physics.time();
                    next_pose = grid_next(t, params.publish_rate);
                    next_press = grid_next(t, params.pressure_rate);
                    diag_t = t;
                }
                started = true;
                sh.log.info(&format!(
                    "first inputs received: simulation starts at t = {t:.4} s"
                ));
            }
        }
        // Waits re-check under the lock that no input came since `known` was read: a
        // sample pushed (and notified) in between would otherwise sleep out the timeout.
        let Some(target) = target else {
            let g = sh.inputs.lock();
            if g.known_until() == known {
                let _ = sh.inputs.cv.wait_timeout(g, Duration::from_millis(5));
            }
            continue;
        };
        if target <= t + 1e-9 {
            // Caught up: wait for the next input or the next publishing instant.
            let wait = if input_limited {
                Duration::from_millis(5)
            } else {
                let dt = next_pose.min(next_press) - t;
                Duration::from_secs_f64(dt.clamp(0.0002, 0.005))
            };
            let g = sh.inputs.lock();
            if g.known_until() == known {
                let _ = sh.inputs.cv.wait_timeout(g, wait);
            }
            continue;
        }

        let t_evt = increment_end(t, next_pose, next_press, target);
        let window = sh.inputs.lock().window(t);
        let w0 = Instant::now();
        let result = physics.advance_to(t_evt, &window);
        let spent = w0.elapsed();
        compute += spent;
        diag_compute += spent;
        // An overrun: this increment took longer (wall time) than it simulated.
        if spent.as_secs_f64() > t_evt - t {
            overruns += 1;
        }
        if let Err(e) = result {
            divergences += 1;
            let what = match &e {
                Error::Diverged { .. } => format!("{e}"),
                other => format!("physics error: {other}"),
            };
            sh.log.error(&format!(
                "{what}; resetting the physics to its initial state at t = {t_evt:.4} s (divergence {divergences})"
            ));
            last_divergence = Some((Instant::now(), what));
            physics.reset(t_evt);
            t = physics.time();
            next_pose = grid_next(t, params.publish_rate);
            next_press = grid_next(t, params.pressure_rate);
            // Publish the event now rather than at the next diagnostics period.
            diag_at = Instant::now() - Duration::from_secs(2);
            continue;
        }
        let t_before = t;
        t = physics.time().max(t_evt);
        simulated += t - t_before;
        let pose_due = t >= next_pose - 1e-9;
        let press_due = t >= next_press - 1e-9;
        if pose_due || press_due {
            let snap = physics.snapshot(press_due);
            flexion_moment = snap.flexion_moment;
            let stamp = sh.clock.stamp_ns(t);
            if pose_due {
                next_pose = grid_next(t, params.publish_rate);
            }
            if press_due {
                next_press = grid_next(t, params.pressure_rate);
            }
            let _ = sh.out.send(Out::State {
                snap: Box::new(snap),
                stamp,
                pose: pose_due,
                contact: press_due,
            });
        }
        if let Some(w) = physics.completed_cycle() {
            let stamp = sh.clock.stamp_ns(t);
            cycles_completed += 1;
            let m = &w.methods[2];
            sh.log.info(&format!(
                "gait cycle {cycles_completed} completed at t = {t:.3} s; damage estimated for {} \
                 cycles (wear.cycles): max creep {:.3e} m, max linear wear {:.3e} m medial, \
                 {:.3e} m lateral (method iii)",
                w.cycles, w.max_creep, m.max_linear_medial, m.max_linear_lateral
            ));
            let _ = sh.out.send(Out::Wear(Box::new(w), stamp));
        }
    }
    PhysicsResult {
        t,
        simulated,
        divergences,
        overruns,
        compute: compute.as_secs_f64(),
        stats: physics.stats(),
    }
}

fn policy_text(p: &Params) -> &'static str {
    match p.overrun_policy {
        OverrunPolicy::FallBehind => "fall_behind",
        OverrunPolicy::Coarsen => "coarsen",
    }
}

// ---------------------------------------------------------------------------------
// Input handling (subscriptions and gait feeder).

struct InputSide {
    clock: Arc<NodeClock>,
    inputs: Arc<Inputs>,
    log: Arc<Logger>,
    flexion_topic: String,
    load_topic: String,
    recording: Option<Arc<InputRecording>>,
}

/// The inputs' channels in the recording.
struct InputRecording {
    rec: Arc<Recording>,
    flexion: Channel<Float64>,
    load: Channel<WrenchStamped>,
}

impl InputSide {
    /// A flexion sample stamped `ns` (its sample time), received at `receive_ns`.
    /// Recorded (log time `receive_ns`, publish time `ns`) whether valid or not.
    fn flexion(&self, msg: &Float64, ns: i64, receive_ns: i64) {
        let Some(t) = self.clock.to_t(ns) else {
            self.log.limited(
                LogLevel::Warn,
                "noclock",
                "flexion before the first /clock: dropped",
            );
            return;
        };
        if let Some(r) = &self.recording {
            r.rec.write(&r.flexion, receive_ns, ns, msg);
        }
        if !self.on_the_clock(Which::Flexion, t, ns) {
            return;
        }
        let r = self.inputs.lock().push_flexion(t, msg.data);
        self.outcome(r, &self.flexion_topic, || {
            format!("flexion = {} rad", msg.data)
        });
    }

    /// Whether a sample stamped `ns` (simulation time `t`) is on the node's time base;
    /// if not ([`super::input::OFF_CLOCK`]), it is counted and dropped, and the log says
    /// what the two clocks read and the likely cause.
    fn on_the_clock(&self, which: Which, t: f64, ns: i64) -> bool {
        let (Some(now), Some(now_ns)) = (self.clock.t(), self.clock.now_ns()) else {
            return true;
        };
        let topic = match which {
            Which::Flexion => &self.flexion_topic,
            Which::Load => &self.load_topic,
        };
        let r = self.inputs.lock().check_stamp(which, t, now);
        match r {
            Ok(false) => return true,
            Ok(true) => {
                self.log.info(&format!(
                    "{topic}: a sample at {t:.3} s with the held ones ahead of the clock \
                     ({now:.3} s): the clock went back; held samples cleared"
                ));
                return true;
            }
            Err(_) => {}
        }
        self.outcome(r.map(|_| ()), topic, || {
            let clock = if self.clock.is_sim() {
                "/clock"
            } else {
                "the node's wall clock"
            };
            let cause = if self.clock.is_sim() {
                "the publisher does not stamp with /clock time"
            } else {
                "replaying a bag? start the node with use_sim_time:=true and replay with \
                 --clock (`knee_sim replay --clock`, `ros2 bag play --clock`)"
            };
            format!(
                "stamp {:.3} s, {clock} {:.3} s ({:+.3e} s); {cause}",
                ns as f64 * 1e-9,
                now_ns as f64 * 1e-9,
                t - now
            )
        });
        false
    }

    /// Wake the physics for an accepted sample; say why a rejected one was dropped
    /// (`what`: the offending values), rate-limited per reason.
    fn outcome(&self, r: Result<(), Rejection>, topic: &str, what: impl FnOnce() -> String) {
        match r {
            Ok(()) => self.inputs.cv.notify_all(),
            Err(why) => self.log.limited(
                LogLevel::Warn,
                why.key(),
                &format!(
                    "{topic} message dropped ({}): {}; going on with the last good input",
                    why.describe(),
                    what()
                ),
            ),
        }
    }

    /// A load received at `receive_ns`, published at `publish_ns`. Recorded (with
    /// those times) whether valid or not.
    fn load(&self, msg: &WrenchStamped, receive_ns: i64, publish_ns: i64) {
        // Stamped loads use their stamp; an unset stamp means "now".
        let stamp_ns = match msg.header.stamp.as_nanos() {
            0 => receive_ns,
            s => s,
        };
        let Some(t) = self.clock.to_t(stamp_ns) else {
            self.log.limited(
                LogLevel::Warn,
                "noclock",
                "load before the first /clock: dropped",
            );
            return;
        };
        if let Some(r) = &self.recording {
            r.rec.write(&r.load, receive_ns, publish_ns, msg);
        }
        if !self.on_the_clock(Which::Load, t, stamp_ns) {
            return;
        }
        let f = msg.wrench.force;
        let m = msg.wrench.torque;
        let r = self.inputs.lock().push_load(
            t,
            Vector3::new(f.x, f.y, f.z),
            Vector3::new(m.x, m.y, m.z),
        );
        self.outcome(r, &self.load_topic, || {
            format!(
                "force = ({}, {}, {}) N, moment = ({}, {}, {}) N·m",
                f.x, f.y, f.z, m.x, m.y, m.z
            )
        });
    }
}

/// Deliver the gait's samples when the node clock reaches their time (lap `k` of a
/// repeated feed is shifted by `k · period`).
fn gait_feeder(side: InputSide, feed: GaitFeed, stop: Arc<AtomicBool>) {
    let mut i = 0usize;
    let mut lap = 0u64;
    loop {
        if stop.load(Ordering::SeqCst) {
            return;
        }
        let Some(now) = side.clock.t() else {
            thread::sleep(Duration::from_millis(2));
            continue;
        };
        let off = lap as f64 * feed.period;
        while let Some(s) = feed.samples.get(i).filter(|s| s.t + off <= now) {
            let ns = side.clock.stamp_ns(s.t + off);
            side.flexion(&Float64 { data: s.flexion }, ns, ns);
            let msg = WrenchStamped {
                header: Header::new(Time::from_nanos(ns), outputs::TIBIA),
                wrench: msgs::geometry_msgs::Wrench {
                    force: s.force.into(),
                    torque: s.moment.into(),
                },
            };
            side.load(&msg, ns, ns);
            i += 1;
        }
        let Some(next) = feed.samples.get(i) else {
            if !feed.looped {
                return;
            }
            lap += 1;
            i = 0;
            continue;
        };
        let dt = (next.t + off - now).clamp(0.0, 0.002);
        thread::sleep(Duration::from_secs_f64(dt));
    }
}

type Flex = Subscription<Float64>;
type Load = Subscription<WrenchStamped>;

fn subscription_thread(
    side: InputSide,
    flex: Option<Flex>,
    load: Option<Load>,
    clock: Option<Subscription<Clock>>,
    stop: futures::channel::oneshot::Receiver<()>,
) {
    futures::executor::block_on(async move {
        let mut flex_s = match &flex {
            Some(s) => s.async_stream().boxed_local().fuse(),
            None => futures::stream::pending().boxed_local().fuse(),
        };
        let mut load_s = match &load {
            Some(s) => s.async_stream().boxed_local().fuse(),
            None => futures::stream::pending().boxed_local().fuse(),
        };
        let mut clock_s = match &clock {
            Some(s) => s.async_stream().boxed_local().fuse(),
            None => futures::stream::pending().boxed_local().fuse(),
        };
        let mut stop = stop.fuse();
        loop {
            futures::select! {
                m = flex_s.select_next_some() => match m {
                    Ok((msg, info)) => {
                        // Float64 has no header: its stamp is the writer's source
                        // timestamp on a wall clock, the reception time under sim time.
                        let source = info.source_timestamp().map(|t| t.to_nanos());
                        let received = side.clock.now_ns();
                        let ns = match (side.clock.is_sim(), source) {
                            (false, Some(s)) if s > 0 => Some(s),
                            _ => received,
                        };
                        match (ns, received) {
                            (Some(ns), Some(rx)) => side.flexion(&msg, ns, rx),
                            _ => side.log.limited(LogLevel::Warn, "noclock", "flexion before the first /clock: dropped"),
                        }
                    }
                    Err(e) => side.log.limited(LogLevel::Warn, "flexread", &format!("flexion read error: {e:?}")),
                },
                m = load_s.select_next_some() => match m {
                    Ok((msg, info)) => {
                        let ns = side.clock.now_ns().unwrap_or(0);
                        let sent = info.source_timestamp().map_or(ns, |t| t.to_nanos());
                        side.load(&msg, ns, sent);
                    }
                    Err(e) => side.log.limited(LogLevel::Warn, "loadread", &format!("load read error: {e:?}")),
                },
                m = clock_s.select_next_some() => match m {
                    Ok((c, _info)) => {
                        side.clock.on_clock(c.clock.as_nanos());
                        side.inputs.cv.notify_all();
                    }
                    Err(e) => side.log.limited(LogLevel::Warn, "clockread", &format!("/clock read error: {e:?}")),
                },
                _ = stop => break,
            }
        }
    });
}

// ---------------------------------------------------------------------------------
// Set-up.

/// The DDS participant: refuses to start next to a real interface unless
/// `localhost_only` is true, in which case discovery and traffic are restricted to
/// 127.0.0.1.
fn participant(
    domain: u16,
    localhost_only: bool,
) -> Result<(ros2_client::dds::rustdds::DomainParticipant, Option<String>), NodeError> {
    let mut note = None;
    let mut b = DomainParticipantBuilder::new(domain);
    match netns::ensure_loopback_only() {
        Ok(()) => {
            if localhost_only {
                b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
            }
        }
        Err(e) => {
            if !localhost_only {
                return Err(NodeError::Network(format!(
                    "refusing to start: {e}; or set localhost_only:=true to restrict DDS to 127.0.0.1"
                )));
            }
            b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
            note = Some(format!(
                "{} present: DDS restricted to 127.0.0.1 (localhost_only)",
                e.interfaces.join(", ")
            ));
        }
    }
    let dp = b
        .build()
        .map_err(|e| NodeError::Dds(format!("cannot create the participant: {e:?}")))?;
    Ok((dp, note))
}

fn subscription<M: RosMessage + ros2_client::Message>(
    node: &mut Node,
    topic: &str,
    qos: QosProfile,
) -> Result<Subscription<M>, NodeError> {
    let name = Name::parse(topic).map_err(|e| NodeError::Config(format!("topic {topic}: {e}")))?;
    let t = node
        .create_topic(&name, type_name::<M>(), &qos)
        .map_err(|e| NodeError::Dds(format!("topic {topic}: {e:?}")))?;
    node.create_subscription::<M>(&t, Some(qos))
        .map_err(|e| NodeError::Dds(format!("subscription {topic}: {e:?}")))
}

/// Run the node until `config.stop` is set or `config.duration` has passed.
pub fn run(mut config: NodeConfig, physics: Box<dyn NodePhysics>) -> Result<RunSummary, NodeError> {
    let wall0 = Instant::now();
    let params = config.params.clone();
    params
        .validate()
        .map_err(|e| NodeError::Config(e.to_string()))?;
    if params.use_sim_time && config.publish_clock {
        return Err(NodeError::Config(
            "use_sim_time:=true follows /clock; it cannot also publish /clock".into(),
        ));
    }
    let names = Names::new(&config.namespace, &config.node_name, &config.remaps)
        .map_err(NodeError::Config)?;
    let node_name = NodeName::new(&names.namespace, &names.node)
        .map_err(|e| NodeError::Config(format!("node name: {e}")))?;

    let (dp, net_note) = participant(config.domain_id, params.localhost_only)?;
    let context =
        Context::from_domain_participant(dp).map_err(|e| NodeError::Dds(format!("{e:?}")))?;

    // Parameters: every one declared; run-time changes validated and forwarded.
    let (ptx, prx) = mpsc::channel();
    let live = Arc::new(LiveParams {
        current: Mutex::new(params.clone()),
        tx: Mutex::new(ptx),
    });
    let mut opts = NodeOptions::new()
        .enable_rosout(config.rosout)
        .start_parameter_services(true);
    for (name, value) in params.to_flat() {
        opts = opts.declare_parameter(&name, yaml_to_parameter(&value));
    }
    let lv = live.clone();
    let la = live.clone();
    opts = opts
        .parameter_validator(Box::new(move |n, v| lv.validate(n, v)))
        .parameter_set_action(Box::new(move |n, v| la.apply(n, v)));
    let mut node = context
        .new_node(node_name, opts)
        .map_err(|e| NodeError::Dds(format!("node: {e}")))?;

    let clock = Arc::new(if params.use_sim_time {
        NodeClock::sim()
    } else {
        NodeClock::wall()
    });
    let log = Arc::new(Logger {
        handle: config.rosout.then(|| node.logging_handle()),
        name: names.node.clone(),
        clock: clock.clone(),
        stdout: config.stdout_logs,
        min: config.log_level as u8,
        limited: Mutex::new(HashMap::new()),
    });

    let recording = config.record.take().map(|rec| {
        Arc::new(Recording {
            rec,
            log: log.clone(),
            failed: AtomicBool::new(false),
        })
    });
    let rec = recording.as_deref();

    // Topics. /clock first (rosgraph_msgs/Clock), before the spinner makes its own.
    let qd = crate::topics::QOS;
    let clock_sub = if params.use_sim_time {
        Some(subscription::<Clock>(
            &mut node,
            &names.topic(topics::CLOCK),
            ros_types::clock_subscription(),
        )?)
    } else {
        None
    };
    let clock_pub = if config.publish_clock {
        Some(Pub::<Clock>::new(
            &mut node,
            &names.topic(topics::CLOCK),
            ros_types::CLOCK,
            rec,
        )?)
    } else {
        None
    };
    macro_rules! publisher {
        ($topic:expr, $qos:expr) => {
            Pub::new(&mut node, &names.topic($topic), $qos, rec)?
        };
    }
    let mut pubs = Publishers {
        pose: publisher!(topics::POSE, qd),
        tf: publisher!(topics::TF, qd),
        twist: publisher!(topics::TWIST, qd),
        pressure: publisher!(topics::PRESSURE, qd),
        contact: publisher!(topics::CONTACT, qd),
        friction: publisher!(topics::FRICTION, qd),
        wear: publisher!(topics::WEAR, qd),
        wear_map: publisher!(topics::WEAR_MAP, ros_types::LATCHED),
        diagnostics: publisher!(topics::DIAGNOSTICS, qd),
        surfaces: publisher!(topics::SURFACES, ros_types::LATCHED),
        clock: clock_pub,
    };
    let flexion_topic = names.topic(topics::FLEXION);
    let load_topic = names.topic(topics::LOAD);
    let (flex_sub, load_sub) = if config.gait.is_none() {
        (
            Some(subscription::<Float64>(
                &mut node,
                &flexion_topic,
                ros_types::profile(qd),
            )?),
            Some(subscription::<WrenchStamped>(
                &mut node,
                &load_topic,
                ros_types::profile(qd),
            )?),
        )
    } else {
        (None, None)
    };

    let spinner = node
        .spinner()
        .map_err(|e| NodeError::Dds(format!("spinner: {e:?}")))?;
    let spin_thread = thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            let _ = futures::executor::block_on(spinner.spin());
        })
        .map_err(|e| NodeError::Dds(format!("thread: {e}")))?;

    if let Some(n) = &net_note {
        log.warn(n);
    }
    log.info(&format!(
        "node {} on ROS_DOMAIN_ID {}: {} parameters declared; inputs {} and {}{}; clock: {}",
        names.fully_qualified_node(),
        config.domain_id,
        params.to_flat().len(),
        flexion_topic,
        load_topic,
        if config.gait.is_some() {
            " fed from the gait file"
        } else {
            ""
        },
        if params.use_sim_time {
            "/clock"
        } else if config.publish_clock {
            "wall, publishing /clock"
        } else {
            "wall"
        }
    ));

    // Surfaces, once, latched.
    let surfaces = physics.surfaces();
    let (tx, rx) = mpsc::channel::<Out>();
    let mut ctx = PublishCtx {
        recording: recording.clone(),
        log: log.clone(),
    };
    if !surfaces.is_empty() {
        let ns = clock.now_ns().unwrap_or(0);
        let m = outputs::surfaces(&surfaces, Time::from_nanos(ns));
        ctx.send(&mut pubs.surfaces, m, ns);
    }
    let pub_thread = thread::Builder::new()
        .name("publish".into())
        .spawn(move || publishing_thread(pubs, ctx, rx))
        .map_err(|e| NodeError::Dds(format!("thread: {e}")))?;

    let inputs = Arc::new(Inputs {
        buf: Mutex::new(InputBuffer::new()),
        cv: Condvar::new(),
    });
    let stop_internal = Arc::new(AtomicBool::new(false));
    let input_recording = match &recording {
        Some(r) => Some(Arc::new(InputRecording {
            rec: r.clone(),
            flexion: r.channel(&flexion_topic, qd)?,
            load: r.channel(&load_topic, qd)?,
        })),
        None => None,
    };
    let side = || InputSide {
        clock: clock.clone(),
        inputs: inputs.clone(),
        log: log.clone(),
        flexion_topic: flexion_topic.clone(),
        load_topic: load_topic.clone(),
        recording: input_recording.clone(),
    };
    let (stop_tx, stop_rx) = futures::channel::oneshot::channel::<()>();
    let sub_side = side();
    let sub_thread = thread::Builder::new()
        .name("subscriptions".into())
        .spawn(move || subscription_thread(sub_side, flex_sub, load_sub, clock_sub, stop_rx))
        .map_err(|e| NodeError::Dds(format!("thread: {e}")))?;
    let feeder = match config.gait.take() {
        Some(g) => {
            let s = side();
            let st = stop_internal.clone();
            let feed = GaitFeed::new(&g, config.gait_loop);
            Some(
                thread::Builder::new()
                    .name("gait-feeder".into())
                    .spawn(move || gait_feeder(s, feed, st))
                    .map_err(|e| NodeError::Dds(format!("thread: {e}")))?,
            )
        }
        None => None,
    };
    // The threads hold the only other references (closed at shutdown, see below).
    drop(input_recording);
    let shared = PhysicsShared {
        clock: clock.clone(),
        inputs: inputs.clone(),
        log: log.clone(),
        out: tx.clone(),
        stop: stop_internal.clone(),
        params_rx: prx,
        node_fqn: names.fully_qualified_node(),
        state_topic: names.topic("knee"),
    };
    drop(tx);
    let p = params.clone();
    let phys_thread = thread::Builder::new()
        .name("physics".into())
        .spawn(move || physics_thread(physics, shared, p))
        .map_err(|e| NodeError::Dds(format!("thread: {e}")))?;

    // Wait for the stop flag or the duration; keep use_sim_time as started.
    let sim_time_param = ParameterValue::Boolean(params.use_sim_time);
    // The duration is node-clock time that passed: a /clock that jumps back (a looping
    // replay) restarts the simulation but does not count backwards.
    let mut elapsed = 0.0;
    let mut last_t: Option<f64> = None;
    let mut clock_moved = Instant::now();
    let mut still_said = false;
    let mut inputs_said = false;
    // How long the node waits for /clock or its first inputs before it says so.
    const SILENCE: Duration = Duration::from_secs(5);
    loop {
        if config.stop.load(Ordering::SeqCst) {
            log.info("stop requested");
            break;
        }
        if let Some(now) = clock.t() {
            if last_t.is_none_or(|l| now != l) {
                clock_moved = Instant::now();
                still_said = false;
            }
            elapsed += last_t.map_or(0.0, |l| (now - l).max(0.0));
            last_t = Some(now);
        }
        if let Some(d) = config.duration {
            if elapsed >= d {
                log.info(&format!("duration of {d} s reached"));
                break;
            }
        }
        if clock.is_sim() && !still_said && clock_moved.elapsed() > SILENCE {
            let what = if last_t.is_none() {
                "no /clock yet"
            } else {
                "/clock has stood still"
            };
            let of_duration = config.duration.map_or(String::new(), |d| {
                format!(" ({elapsed:.3} s of the {d} s duration passed)")
            });
            log.warn(&format!(
                "{what} for {} s{of_duration}: under use_sim_time the simulation follows \
                 /clock (`knee_sim replay --clock`, `ros2 bag play --clock`)",
                SILENCE.as_secs()
            ));
            still_said = true;
        }
        if !inputs_said && wall0.elapsed() > SILENCE {
            inputs_said = true;
            let c = inputs.lock().counters();
            let missing: Vec<&str> = [
                (c.flexion_accepted, flexion_topic.as_str()),
                (c.load_accepted, load_topic.as_str()),
            ]
            .iter()
            .filter(|(n, _)| *n == 0)
            .map(|(_, topic)| *topic)
            .collect();
            if !missing.is_empty() {
                log.warn(&format!(
                    "no valid sample on {} after {} s: the simulation starts when both \
                     inputs have one (publish them, replay a bag, or run with --gait BAG)",
                    missing.join(" or "),
                    SILENCE.as_secs()
                ));
            }
        }
        if node.get_parameter("use_sim_time").as_ref() != Some(&sim_time_param) {
            log.error("use_sim_time cannot change while the node runs; restart the node to change it (value restored)");
            let _ = node.set_parameter("use_sim_time", sim_time_param.clone());
        }
        thread::sleep(Duration::from_millis(10));
    }

    // Shut down: physics and feeder first, then inputs, then publishing (drains its
    // queue), then the recording (summary and index), then the node.
    stop_internal.store(true, Ordering::SeqCst);
    inputs.cv.notify_all();
    let pr = phys_thread
        .join()
        .map_err(|_| NodeError::Dds("physics thread panicked".into()))?;
    if let Some(f) = feeder {
        let _ = f.join();
    }
    let _ = stop_tx.send(());
    let _ = sub_thread.join();
    let published = pub_thread
        .join()
        .map_err(|_| NodeError::Dds("publishing thread panicked".into()))?;
    // Every thread that wrote to the recording has ended: close it.
    if let Some(r) = recording {
        match Arc::try_unwrap(r) {
            Ok(r) => r.close()?,
            Err(_) => log.error("recording still in use at shutdown: closed when released"),
        }
    }
    let counters = inputs.lock().counters();
    log.info(&format!(
        "stopped at t = {:.3} s after {:.3} s of wall time",
        pr.t,
        wall0.elapsed().as_secs_f64()
    ));
    drop(node);
    let _ = spin_thread.join();
    Ok(RunSummary {
        sim_time: pr.t,
        simulated: pr.simulated,
        wall_time: wall0.elapsed().as_secs_f64(),
        published,
        inputs: counters,
        divergences: pr.divergences,
        overruns: pr.overruns,
        compute_time: pr.compute,
        physics: pr.stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_instants_bracket_a_time() {
        for &(t, rate) in &[
            (0.0123, 200.0),
            (0.01, 200.0),
            (7.3, 50.0),
            (1e4 + 0.0049, 200.0),
        ] {
            let (last, next) = (grid_last(t, rate), grid_next(t, rate));
            assert!(last <= t + 1e-9 && t < next, "{t} {rate}: {last} {next}");
            assert!(
                (next - last - 1.0 / rate).abs() < 1e-9,
                "{t} {rate}: {last} {next}"
            );
            assert!(((last * rate).round() - last * rate).abs() < 1e-6);
        }
        // On a grid instant, the instant itself is the last one.
        assert_eq!(grid_last(0.01, 200.0), 0.01);
    }

    #[test]
    fn increments_stop_at_instants_targets_and_the_maximum() {
        assert_eq!(increment_end(0.0, 0.005, 0.02, 1.0), 0.005);
        assert_eq!(increment_end(0.0, 0.005, 0.02, 0.003), 0.003);
        assert_eq!(increment_end(0.0, 0.05, 0.02, 1.0), MAX_INCREMENT);
    }
}
