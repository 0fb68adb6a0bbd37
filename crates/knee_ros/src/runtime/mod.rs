//! The real-time node: DDS participant and ROS 2 node, input subscriptions, the
//! physics thread, the publishing thread, diagnostics, run-time parameters.
//!
//! Threads:
//! * **physics** ([`physics_thread`]) — owns the [`NodePhysics`]; advances it towards
//!   the node clock as the [`scheduler`] says, observes it at the publishing instants
//!   and sends the observations to the publishing thread; writes `/diagnostics`
//!   ([`diagnostics`]) once a second; applies run-time parameter changes
//!   ([`live_params`]) between increments.
//! * **publishing** ([`publish`]) — turns observations into the messages of the topic
//!   table, publishes and records them.
//! * **subscriptions** ([`inputs`]) — receives flexion, load and `/clock`, validates and
//!   stamps the samples, wakes the physics thread.
//! * the caller's thread answers the parameter services ([`param_services`], served by
//!   knee_sim itself: ros2-client's spinner, which would also subscribe `/clock` as
//!   `builtin_interfaces/msg/Time`, is not run) and waits for the stop flag or the
//!   duration, then stops the rest.
//! * **gait feeder** (`--gait`) — delivers the gait's samples at their time.

mod affinity;
mod diagnostics;
mod inputs;
mod live_params;
mod log;
mod param_services;
mod physics_thread;
mod publish;
mod recording;
pub mod scheduler;

use std::collections::{BTreeMap, HashMap};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use knee_core::gait::Gait;
use knee_io::msgs::geometry_msgs::WrenchStamped;
use knee_io::msgs::rosgraph_msgs::Clock;
use knee_io::msgs::std_msgs::Float64;
use knee_io::msgs::RosMessage;
use knee_io::outputs::Event;
use knee_io::record::Recorder;
use knee_io::topics;
use knee_io::Params;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::log::LogLevel;
use ros2_client::{
    Context, Name, Node, NodeName, NodeOptions, ParameterValue, QosProfile, Subscription,
};

pub use diagnostics::{LAG_ERROR, LAG_WARN};
pub use live_params::{runtime_settable, ParamChange};
pub use scheduler::{grid_last, grid_next, increment_end, MAX_INCREMENT};

use crate::clock::NodeClock;
use crate::gait_feed::GaitFeed;
use crate::input::{InputCounters, Which};
use crate::netns;
use crate::physics::NodePhysics;
use crate::ros_args::Names;
use crate::ros_types::{self, type_name, yaml_to_parameter};
use inputs::{InputRecording, InputSide, InputSubscriptions, Inputs};
use live_params::LiveParams;
use log::Logger;
use param_services::ParamServices;
use physics_thread::{physics_thread, PhysicsShared};
use publish::{publishing_thread, PublishCtx, Publishers};
use recording::Recording;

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
    Lib(#[from] knee_io::Error),
}

impl From<knee_core::Error> for NodeError {
    fn from(e: knee_core::Error) -> Self {
        NodeError::Lib(e.into())
    }
}

/// QoS of the input subscriptions: best-effort, volatile, keep-last 100 (see
/// `subscriptions`).
pub const INPUT_QOS: knee_io::qos::Qos = topics::QOS.best_effort().keep_last(100);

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
    /// Give the physics thread this CPU alone and move every other thread of the process
    /// (publishing, subscriptions, services, DDS) to the remaining ones, so that
    /// publishing and subscribers never take time from the physics (default none: the
    /// scheduler places every thread). Linux only; the process must be allowed on this
    /// CPU and at least one other.
    pub physics_cpu: Option<usize>,
    /// Shown every event the node publishes, on the publishing thread (a Foxglove
    /// view); default none.
    pub viewers: Vec<Arc<dyn knee_io::outputs::EventSink>>,
}

impl NodeConfig {
    /// Whether the node follows a prescribed AP/IE motion (ISO 14243-3): the gait file
    /// it is fed from carries one, or, subscribing to its inputs, `gait.profile` is
    /// `iso14243_3`. It then also takes [`topics::PRESCRIBED_AP`] and
    /// [`topics::PRESCRIBED_IE`], and simulates only where all four inputs are known.
    pub fn follows_motion(&self) -> bool {
        match &self.gait {
            Some(g) => g.has_motion(),
            None => self.params.sim.gait.profile == knee_core::gait::GaitProfile::Iso14243_3,
        }
    }

    /// Defaults: node `knee_sim` in `/`, domain 0, no gait, no recording.
    pub fn new(params: Params) -> NodeConfig {
        NodeConfig {
            params,
            node_name: knee_io::params::ros::NODE_NAME.to_string(),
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
            physics_cpu: None,
            viewers: Vec::new(),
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
    /// The physics' counters at the end (integrator steps, detection work).
    pub physics: knee_core::sim::Counters,
}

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

fn subscription<M: RosMessage>(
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

/// The DDS node with every parameter declared, and its parameter services; run-time
/// changes arrive on the returned receiver.
fn ros_node(
    context: &Context,
    names: &Names,
    params: &Params,
    rosout: bool,
) -> Result<(Node, ParamServices, mpsc::Receiver<ParamChange>), NodeError> {
    let node_name = NodeName::new(&names.namespace, &names.node)
        .map_err(|e| NodeError::Config(format!("node name: {e}")))?;
    let (ptx, prx) = mpsc::channel();
    let live = Arc::new(LiveParams::new(params.clone(), ptx));
    // ros2-client's own store keeps the declared values (and publishes
    // /parameter_events); the services are knee_sim's (param_services)
    let mut opts = NodeOptions::new()
        .enable_rosout(rosout)
        .start_parameter_services(false);
    for (name, value) in params.to_flat() {
        opts = opts.declare_parameter(&name, yaml_to_parameter(&value));
    }
    let (lv, la) = (live.clone(), live.clone());
    opts = opts
        .parameter_validator(Box::new(move |n, v| lv.validate(n, v)))
        .parameter_set_action(Box::new(move |n, v| la.apply(n, v)));
    let mut node = context
        .new_node(node_name, opts)
        .map_err(|e| NodeError::Dds(format!("node: {e}")))?;
    let services = ParamServices::new(&mut node, context.domain_participant(), live)?;
    Ok((node, services, prx))
}

fn spawn<T: Send + 'static>(
    name: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<thread::JoinHandle<T>, NodeError> {
    thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(|e| NodeError::Dds(format!("thread: {e}")))
}

/// How long the node waits for /clock or its first inputs before it says so.
const SILENCE: Duration = Duration::from_secs(5);

/// What the waiting thread watches: the duration in node-clock time that passed (a
/// /clock that jumps back, a looping replay's, restarts the simulation but does not
/// count backwards) and the silences it reports once.
struct Watch {
    started: Instant,
    elapsed: f64,
    last_t: Option<f64>,
    clock_moved: Instant,
    still_said: bool,
    inputs_said: bool,
}

impl Watch {
    fn new() -> Watch {
        Watch {
            started: Instant::now(),
            elapsed: 0.0,
            last_t: None,
            clock_moved: Instant::now(),
            still_said: false,
            inputs_said: false,
        }
    }

    /// Count the node clock's progress; true once `duration` has passed.
    fn tick(&mut self, clock: &NodeClock, duration: Option<f64>) -> bool {
        if let Some(now) = clock.t() {
            if self.last_t.is_none_or(|l| now != l) {
                self.clock_moved = Instant::now();
                self.still_said = false;
            }
            self.elapsed += self.last_t.map_or(0.0, |l| (now - l).max(0.0));
            self.last_t = Some(now);
        }
        duration.is_some_and(|d| self.elapsed >= d)
    }

    /// Say once when /clock has not come or stands still under use_sim_time, and when
    /// an input has had no valid sample after [`SILENCE`].
    fn report_silences(
        &mut self,
        clock: &NodeClock,
        duration: Option<f64>,
        counters: &InputCounters,
        topics: &[String; 4],
        log: &Logger,
    ) {
        if clock.is_sim() && !self.still_said && self.clock_moved.elapsed() > SILENCE {
            let what = if self.last_t.is_none() {
                "no /clock yet"
            } else {
                "/clock has stood still"
            };
            let of_duration = duration.map_or(String::new(), |d| {
                format!(" ({:.3} s of the {d} s duration passed)", self.elapsed)
            });
            log.warn(&format!(
                "{what} for {} s{of_duration}: under use_sim_time the simulation follows \
                 /clock (`knee_sim replay --clock`, `ros2 bag play --clock`)",
                SILENCE.as_secs()
            ));
            self.still_said = true;
        }
        if !self.inputs_said && self.started.elapsed() > SILENCE {
            self.inputs_said = true;
            // the motion topics are named only when the node follows them
            let missing: Vec<&str> = Which::ALL
                .iter()
                .zip(topics)
                .filter(|(w, topic)| !topic.is_empty() && counters.accepted(**w) == 0)
                .map(|(_, topic)| topic.as_str())
                .collect();
            if !missing.is_empty() {
                log.warn(&format!(
                    "no valid sample on {} after {} s: the simulation starts when every \
                     input has one (publish them, replay a bag, or run with --gait BAG)",
                    missing.join(" or "),
                    SILENCE.as_secs()
                ));
            }
        }
    }
}

/// The input side's threads: the subscriptions, and the gait feeder with `--gait`.
struct InputThreads {
    inputs: Arc<Inputs>,
    subscriptions: thread::JoinHandle<()>,
    stop_subscriptions: futures::channel::oneshot::Sender<()>,
    feeder: Option<thread::JoinHandle<()>>,
}

/// Start the input side: every sample, from the subscriptions or the gait feeder, is
/// validated, recorded as received and pushed into the buffer the physics reads.
///
/// `topics_in`: the input topics in [`Which`] order; the motion topics are empty when
/// the node does not follow a prescribed motion.
fn start_inputs(
    subs: InputSubscriptions,
    gait: Option<(Gait, bool)>,
    topics_in: [String; 4],
    clock: &Arc<NodeClock>,
    log: &Arc<Logger>,
    recording: Option<&Arc<Recording>>,
    stop: &Arc<AtomicBool>,
) -> Result<InputThreads, NodeError> {
    let motion = !topics_in[Which::Ap as usize].is_empty();
    let inputs = Arc::new(Inputs::new(motion));
    let input_recording = match recording {
        Some(r) => Some(Arc::new(InputRecording {
            rec: r.clone(),
            flexion: r.channel(&topics_in[0], topics::FLEXION_ANGLE.qos)?,
            load: r.channel(&topics_in[1], topics::FEMUR_LOAD.qos)?,
            motion: if motion {
                Some([
                    r.channel(&topics_in[2], topics::PRESCRIBED_AP.qos)?,
                    r.channel(&topics_in[3], topics::PRESCRIBED_IE.qos)?,
                ])
            } else {
                None
            },
        })),
        None => None,
    };
    let side = || InputSide {
        clock: clock.clone(),
        inputs: inputs.clone(),
        log: log.clone(),
        topics: topics_in.clone(),
        recording: input_recording.clone(),
    };
    let (stop_tx, stop_rx) = futures::channel::oneshot::channel::<()>();
    let sub_side = side();
    let subscriptions = spawn("subscriptions", move || {
        inputs::subscription_thread(sub_side, subs, stop_rx)
    })?;
    let feeder = match gait {
        Some((g, looped)) => {
            let (s, st) = (side(), stop.clone());
            let feed = GaitFeed::new(&g, looped);
            Some(spawn("gait-feeder", move || {
                inputs::gait_feeder(s, feed, st)
            })?)
        }
        None => None,
    };
    Ok(InputThreads {
        inputs,
        subscriptions,
        stop_subscriptions: stop_tx,
        feeder,
    })
}

/// Wait for the stop flag or the duration; keep use_sim_time as started; say what the
/// node is waiting for when it waits long.
fn wait_for_stop(
    config: &NodeConfig,
    node: &mut Node,
    services: &ParamServices,
    clock: &NodeClock,
    inputs: &Inputs,
    topics_in: &[String; 4],
    log: &Logger,
) {
    let sim_time_param = ParameterValue::Boolean(config.params.use_sim_time);
    let mut watch = Watch::new();
    loop {
        if config.stop.load(Ordering::SeqCst) {
            log.info("stop requested");
            return;
        }
        if watch.tick(clock, config.duration) {
            log.info(&format!(
                "duration of {} s reached",
                config.duration.unwrap_or_default()
            ));
            return;
        }
        let counters = inputs.lock().counters();
        watch.report_silences(clock, config.duration, &counters, topics_in, log);
        if node.get_parameter("use_sim_time").as_ref() != Some(&sim_time_param) {
            log.error("use_sim_time cannot change while the node runs; restart the node to change it (value restored)");
            let _ = node.set_parameter("use_sim_time", sim_time_param.clone());
        }
        // parameter requests wait at most this long: a reply within ~10 ms, and the
        // main thread wakes no more often than it did before it served them
        services.poll(node);
        thread::sleep(Duration::from_millis(10));
    }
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
    if let Some(c) = config.physics_cpu {
        affinity::check(c).map_err(NodeError::Config)?;
    }
    let names = Names::new(&config.namespace, &config.node_name, &config.remaps)
        .map_err(NodeError::Config)?;
    let (dp, net_note) = participant(config.domain_id, params.localhost_only)?;
    let context =
        Context::from_domain_participant(dp).map_err(|e| NodeError::Dds(format!("{e:?}")))?;
    let (mut node, services, params_rx) = ros_node(&context, &names, &params, config.rosout)?;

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

    // Topics: /clock (rosgraph_msgs/Clock) under use_sim_time, then the inputs.
    let flexion_topic = names.topic(topics::FLEXION_ANGLE.node_name());
    let load_topic = names.topic(topics::FEMUR_LOAD.node_name());
    let follows_motion = config.follows_motion();
    let motion_topics = if follows_motion {
        [
            names.topic(topics::PRESCRIBED_AP.node_name()),
            names.topic(topics::PRESCRIBED_IE.node_name()),
        ]
    } else {
        Default::default()
    };
    let topics_in = [
        flexion_topic.clone(),
        load_topic.clone(),
        motion_topics[0].clone(),
        motion_topics[1].clone(),
    ];
    let gait = config.gait.take().map(|g| (g, config.gait_loop));
    let subs = subscriptions(&mut node, &names, &params, gait.is_some(), &topics_in)?;
    let mut pubs = Publishers::new(
        &mut node,
        &names,
        recording.as_deref(),
        config.publish_clock,
    )?;

    if let Some(n) = &net_note {
        log.warn(n);
    }
    if params.localhost_only {
        // rustdds binds to 0.0.0.0 whatever the allowed networks: restrict its sockets
        // (all made by now: participant, discovery, readers, writers) to `lo`
        match netns::restrict_udp_sockets_to_loopback() {
            Ok(r) => log.info(&format!(
                "localhost_only: {} UDP sockets restricted to the loopback device",
                r.restricted + r.already
            )),
            Err(e) => log.warn(&format!(
                "localhost_only: the DDS sockets could not be restricted to the loopback \
                 device ({e}); they listen on every interface (the advertised locators are \
                 127.0.0.1 only): keep others out with a firewall or a network namespace"
            )),
        }
    }
    for w in physics.warnings() {
        log.warn(&w);
    }
    log.info(&format!(
        "physics: h = {} mm on {} thread{}",
        physics.mesh_size() * 1e3,
        physics.threads(),
        if physics.threads() == 1 { "" } else { "s" }
    ));
    log.info(&format!(
        "node {} on ROS_DOMAIN_ID {}: {} parameters declared; inputs {} and {}{}{}; clock: {}",
        names.fully_qualified_node(),
        config.domain_id,
        params.to_flat().len(),
        flexion_topic,
        load_topic,
        if follows_motion {
            format!(
                ", with the prescribed motion (ISO 14243-3) on {} and {}",
                motion_topics[0], motion_topics[1]
            )
        } else {
            String::new()
        },
        if gait.is_some() {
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
    let ctx = PublishCtx {
        recording: recording.clone(),
        log: log.clone(),
        viewers: std::mem::take(&mut config.viewers),
    };
    let surfaces = physics.surfaces();
    if !surfaces.is_empty() {
        let ns = clock.now_ns().unwrap_or(0);
        pubs.emit(&Event::Surfaces(&surfaces), ns, &ctx);
    }
    let (tx, rx) = mpsc::channel();
    let pub_thread = spawn("publish", move || publishing_thread(pubs, ctx, rx))?;

    let stop_internal = Arc::new(AtomicBool::new(false));
    let input_threads = start_inputs(
        subs,
        gait,
        topics_in.clone(),
        &clock,
        &log,
        recording.as_ref(),
        &stop_internal,
    )?;
    let inputs = input_threads.inputs.clone();
    let shared = PhysicsShared {
        clock: clock.clone(),
        inputs: inputs.clone(),
        log: log.clone(),
        out: tx,
        stop: stop_internal.clone(),
        params_rx,
        node_fqn: names.fully_qualified_node(),
        state_topic: names.topic("knee"),
    };
    let p = params.clone();
    let (cpu, plog) = (config.physics_cpu, log.clone());
    let phys_thread = spawn("physics", move || {
        if let Some(c) = cpu {
            match affinity::isolate_calling_thread(c) {
                Ok(rest) => plog.info(&format!(
                    "physics thread on CPU {c} alone; the node's other threads on CPUs {rest:?}"
                )),
                Err(e) => plog.warn(&format!(
                    "physics_cpu {c}: {e}; the physics shares the CPUs"
                )),
            }
        }
        physics_thread(physics, shared, p)
    })?;

    wait_for_stop(
        &config, &mut node, &services, &clock, &inputs, &topics_in, &log,
    );

    // Shut down: physics and feeder first, then inputs, then publishing (drains its
    // queue), then the recording (summary and index), then the node.
    stop_internal.store(true, Ordering::SeqCst);
    inputs.cv.notify_all();
    let pr = phys_thread
        .join()
        .map_err(|_| NodeError::Dds("physics thread panicked".into()))?;
    if let Some(f) = input_threads.feeder {
        let _ = f.join();
    }
    let _ = input_threads.stop_subscriptions.send(());
    let _ = input_threads.subscriptions.join();
    let published: BTreeMap<String, u64> = pub_thread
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
    drop(services);
    drop(node);
    Ok(RunSummary {
        sim_time: pr.t,
        simulated: pr.simulated,
        wall_time: wall0.elapsed().as_secs_f64(),
        published,
        inputs: counters,
        divergences: pr.divergences,
        overruns: pr.overruns,
        compute_time: pr.compute,
        physics: pr.counters,
    })
}

/// The `/clock` subscription under `use_sim_time`, and the input subscriptions unless a
/// gait file feeds the node.
///
/// `topics_in`: the input topics in [`Which`] order (empty motion topics: no prescribed
/// motion).
fn subscriptions(
    node: &mut Node,
    names: &Names,
    params: &Params,
    fed: bool,
    topics_in: &[String; 4],
) -> Result<InputSubscriptions, NodeError> {
    let clock = if params.use_sim_time {
        Some(subscription::<Clock>(
            node,
            &names.topic(topics::CLOCK.node_name()),
            ros_types::clock_subscription(),
        )?)
    } else {
        None
    };
    if fed {
        return Ok(InputSubscriptions {
            flexion: None,
            load: None,
            motion: None,
            clock,
        });
    }
    let motion = if topics_in[Which::Ap as usize].is_empty() {
        None
    } else {
        Some([
            subscription::<Float64>(node, &topics_in[2], ros_types::profile(INPUT_QOS))?,
            subscription::<Float64>(node, &topics_in[3], ros_types::profile(INPUT_QOS))?,
        ])
    };
    Ok(InputSubscriptions {
        motion,
        // best-effort readers: they match reliable publishers and best-effort ones
        // (`qos_profile_sensor_data`, the usual choice for 100 Hz streams) alike; a
        // reliable reader matches no best-effort writer
        flexion: Some(subscription::<Float64>(
            node,
            &names.topic(topics::FLEXION_ANGLE.node_name()),
            ros_types::profile(INPUT_QOS),
        )?),
        load: Some(subscription::<WrenchStamped>(
            node,
            &names.topic(topics::FEMUR_LOAD.node_name()),
            ros_types::profile(INPUT_QOS),
        )?),
        clock,
    })
}
