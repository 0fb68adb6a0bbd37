//! `knee_sim replay BAG`: publish a bag's messages with their recorded timing, like
//! `ros2 bag play`.
//!
//! Messages are forwarded as the raw CDR bytes stored in the bag (the encapsulation
//! header says little or big endian; the body goes on the wire unchanged), so any topic
//! replays, whatever its type. Each topic is published with the QoS stored in the bag
//! (`offered_qos_profiles`: reliability, durability; keep-last at least 10), under the
//! DDS type `pkg::msg::dds_::Name_` of its recorded type `pkg/msg/Name`.
//!
//! Timing: message i goes out at `start + (log_i − log_first − start_offset) / rate` of
//! wall time. `--clock` publishes `rosgraph_msgs/msg/Clock` with the bag time at a fixed
//! frequency (and before the first message), so nodes with `use_sim_time` follow the
//! bag; with `--loop` the clock jumps back at each repeat, as `ros2 bag play` does.

use std::collections::{BTreeMap, HashMap};
use std::net::{IpAddr, Ipv4Addr};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::{
    self, bytes::Bytes, no_key, DomainParticipantBuilder, QosPolicies, RepresentationIdentifier,
    Timestamp, TopicKind,
};
use ros2_client::qos::QosProfile;
use ros2_client::{Context, Name, NodeName, NodeOptions};

use super::netns;
use super::ros_args::Names;
use super::ros_types::{self, type_name};
use super::runtime::NodeError;
use knee_io::msgs::builtin_interfaces::Time;
use knee_io::msgs::rosgraph_msgs::Clock;
use knee_io::qos::{History, Qos};
use knee_io::record::{RawMessage, Reader};

/// What to replay and how.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// Speed factor (2 = twice as fast).
    pub rate: f64,
    /// Start again at the end.
    pub repeat: bool,
    /// Publish `/clock` at this frequency [Hz] (None: no clock).
    pub clock_hz: Option<f64>,
    /// Only these topics (empty: all).
    pub topics: Vec<String>,
    /// Skip this much of the bag's beginning [s].
    pub start_offset: f64,
    /// Wait this long before the first message (lets subscribers discover us) [s].
    pub delay: f64,
    /// Before the delay, wait until every replayed topic has a subscriber (discovered
    /// on the DDS graph), at most this long [s]; topics still without one are listed in
    /// [`ReplaySummary::unsubscribed`] and replayed anyway. None: don't wait.
    pub wait_for_subscribers: Option<f64>,
    /// Topic remapping `(from, to)` (bag names are absolute).
    pub remaps: Vec<(String, String)>,
    /// DDS domain.
    pub domain_id: u16,
    /// ROS node name of the player.
    pub node_name: String,
    /// Namespace of the player.
    pub namespace: String,
    /// Restrict DDS to 127.0.0.1 (and allow running next to a real interface).
    pub localhost_only: bool,
    /// Set to stop.
    pub stop: Arc<AtomicBool>,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            rate: 1.0,
            repeat: false,
            clock_hz: None,
            topics: Vec::new(),
            start_offset: 0.0,
            delay: 0.0,
            wait_for_subscribers: None,
            remaps: Vec::new(),
            domain_id: 0,
            node_name: "knee_sim_replay".into(),
            namespace: "/".into(),
            localhost_only: true,
            stop: Arc::new(AtomicBool::new(false)),
        }
    }
}

/// What a replay did.
#[derive(Debug, Clone, Default)]
pub struct ReplaySummary {
    /// Messages published per (remapped) topic.
    pub published: BTreeMap<String, u64>,
    /// `/clock` messages.
    pub clock_messages: u64,
    /// Completed passes through the bag.
    pub passes: u64,
    /// Messages not forwarded (unknown encapsulation, write errors).
    pub skipped: u64,
    /// Topics that had no subscriber when [`ReplayOptions::wait_for_subscribers`] ran
    /// out (empty when it was not asked for).
    pub unsubscribed: Vec<String>,
    /// How long the wait for subscribers took [s].
    pub waited: f64,
    /// Topics whose reliable subscribers had not all acknowledged the last messages when
    /// the replay ended (5 s after the last message): those may have missed them.
    pub unacknowledged: Vec<String>,
}

/// A message body already in CDR.
struct RawBody(Bytes);

/// Serializer adapter that passes the body through; `BE` selects the encapsulation.
struct RawAdapter<const BE: bool>;

#[derive(Debug)]
struct NoError;
impl std::fmt::Display for NoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("raw bytes")
    }
}
impl std::error::Error for NoError {}

impl<const BE: bool> no_key::SerializerAdapter<RawBody> for RawAdapter<BE> {
    type Error = NoError;
    fn output_encoding() -> RepresentationIdentifier {
        if BE {
            RepresentationIdentifier::CDR_BE
        } else {
            RepresentationIdentifier::CDR_LE
        }
    }
    fn to_bytes(value: &RawBody) -> Result<Bytes, NoError> {
        Ok(value.0.clone())
    }
}

struct RawWriter {
    le: no_key::DataWriter<RawBody, RawAdapter<false>>,
    be: Option<no_key::DataWriter<RawBody, RawAdapter<true>>>,
    topic: rustdds::Topic,
    publisher: rustdds::Publisher,
    qos: QosPolicies,
    name: String,
}

/// The QoS to replay a recorded channel with: its `offered_qos_profiles` (the first
/// profile; integer or string enums), keep-last at least 10 deep. Missing or
/// unreadable metadata gives the ROS default.
pub fn replay_qos(offered_qos_profiles: Option<&str>) -> QosProfile {
    let q = offered_qos_profiles
        .and_then(Qos::parse_offered)
        .unwrap_or_default();
    let history = match q.history {
        History::KeepLast(depth) => History::KeepLast(depth.max(10)),
        History::KeepAll => History::KeepAll,
    };
    ros_types::profile(Qos { history, ..q })
}

/// DDS type name of a ROS type `pkg/msg/Name` (or `pkg/Name`).
pub fn dds_type(ros_type: &str) -> Option<String> {
    let (pkg, name) = knee_io::msgs::split_type_name(ros_type)?;
    Some(format!("{pkg}::msg::dds_::{name}_"))
}

/// Replay `path` (an `.mcap` or a rosbag2 folder) until its end (or forever with
/// `repeat`), or until `opts.stop` is set.
pub fn replay(path: &Path, opts: &ReplayOptions) -> Result<ReplaySummary, NodeError> {
    if !(opts.rate > 0.0 && opts.rate.is_finite()) {
        return Err(NodeError::Config(format!(
            "--rate {}: must be > 0",
            opts.rate
        )));
    }
    let mut msgs: Vec<RawMessage> = Vec::new();
    for m in Reader::open(path)? {
        let m = m?;
        if opts.topics.is_empty() || opts.topics.iter().any(|t| t == m.topic()) {
            msgs.push(m);
        }
    }
    // In log-time order (stable: file order for equal times).
    msgs.sort_by_key(|m| m.log_time);
    if msgs.is_empty() {
        return Err(NodeError::Config(format!(
            "{}: no message to replay{}",
            path.display(),
            if opts.topics.is_empty() {
                String::new()
            } else {
                format!(" on {}", opts.topics.join(", "))
            }
        )));
    }
    let span = (msgs[msgs.len() - 1].log_time - msgs[0].log_time) as f64 * 1e-9;
    if !(opts.start_offset >= 0.0 && opts.start_offset <= span) {
        return Err(NodeError::Config(format!(
            "--start-offset {} s: allowed 0 to {span:.3} s, the span of the messages to replay \
             in {}",
            opts.start_offset,
            path.display()
        )));
    }
    let names =
        Names::new(&opts.namespace, &opts.node_name, &opts.remaps).map_err(NodeError::Config)?;

    let mut b = DomainParticipantBuilder::new(opts.domain_id);
    match netns::ensure_loopback_only() {
        Ok(()) => {}
        Err(e) if !opts.localhost_only => {
            return Err(NodeError::Network(format!("refusing to start: {e}")))
        }
        Err(_) => {}
    }
    if opts.localhost_only {
        b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let dp = b
        .build()
        .map_err(|e| NodeError::Dds(format!("participant: {e:?}")))?;
    let context = Context::from_domain_participant(dp.clone())
        .map_err(|e| NodeError::Dds(format!("{e:?}")))?;
    let node_name = NodeName::new(&names.namespace, &names.node)
        .map_err(|e| NodeError::Config(format!("node name: {e}")))?;
    let mut node = context
        .new_node(node_name, NodeOptions::new().enable_rosout(true))
        .map_err(|e| NodeError::Dds(format!("node: {e}")))?;

    // One writer per topic, with the bag's QoS.
    let mut writers: HashMap<&str, RawWriter> = HashMap::new();
    for m in &msgs {
        if writers.contains_key(m.topic()) {
            continue;
        }
        let out = names.topic(m.topic());
        if m.channel.message_encoding != "cdr" {
            return Err(NodeError::Config(format!(
                "{}: topic {}: message encoding `{}` (only cdr is replayed)",
                path.display(),
                m.topic(),
                m.channel.message_encoding
            )));
        }
        let ty = dds_type(m.type_name()).ok_or_else(|| {
            NodeError::Config(format!(
                "topic {}: type `{}` is not pkg/msg/Name",
                m.topic(),
                m.type_name()
            ))
        })?;
        let recorded = m.channel.metadata.get("offered_qos_profiles");
        let qos: QosPolicies = (&replay_qos(recorded.map(String::as_str))).into();
        let dds_name = Name::parse(&out)
            .map_err(|e| NodeError::Config(format!("topic {out}: {e}")))?
            .to_dds_name("rt", &NodeName::new("/", "x").unwrap(), "");
        let topic = dp
            .create_topic(dds_name, ty, &qos, TopicKind::NoKey)
            .map_err(|e| NodeError::Dds(format!("topic {out}: {e:?}")))?;
        let publisher = dp
            .create_publisher(&qos)
            .map_err(|e| NodeError::Dds(format!("publisher {out}: {e:?}")))?;
        let le = publisher
            .create_datawriter_no_key::<RawBody, RawAdapter<false>>(&topic, Some(qos.clone()))
            .map_err(|e| NodeError::Dds(format!("writer {out}: {e:?}")))?;
        writers.insert(
            m.topic(),
            RawWriter {
                le,
                be: None,
                topic,
                publisher,
                qos,
                name: out,
            },
        );
    }
    let clock_pub = match opts.clock_hz {
        Some(_) => {
            let q = ros_types::clock_publisher();
            let t = node
                .create_topic(
                    &Name::parse(&names.topic("/clock")).unwrap(),
                    type_name::<Clock>(),
                    &q,
                )
                .map_err(|e| NodeError::Dds(format!("/clock: {e:?}")))?;
            Some(
                node.create_publisher::<Clock>(&t, Some(q))
                    .map_err(|e| NodeError::Dds(format!("/clock: {e:?}")))?,
            )
        }
        None => None,
    };
    let spinner = node
        .spinner()
        .map_err(|e| NodeError::Dds(format!("spinner: {e:?}")))?;
    let spin = std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    if opts.localhost_only {
        // as the node does: rustdds binds 0.0.0.0; its sockets exist by now
        if let Err(e) = crate::netns::restrict_udp_sockets_to_loopback() {
            eprintln!(
                "warning: localhost_only: the DDS sockets could not be restricted to the \
                 loopback device ({e}); keep others out with a firewall or a network namespace"
            );
        }
    }

    let first = msgs[0].log_time as i64 + (opts.start_offset * 1e9) as i64;
    let last = msgs[msgs.len() - 1].log_time as i64;
    let mut summary = ReplaySummary::default();
    let sleep_until = |at: Instant, stop: &AtomicBool| {
        while !stop.load(Ordering::SeqCst) {
            let now = Instant::now();
            if now >= at {
                return;
            }
            std::thread::sleep((at - now).min(Duration::from_millis(5)));
        }
    };
    if let Some(limit) = opts.wait_for_subscribers {
        // a subscriber discovered on the graph is matched by our writer in the same
        // discovery round; `delay` then covers the reliable handshake
        let t0 = Instant::now();
        let until = t0 + Duration::from_secs_f64(limit.max(0.0));
        let clock_topic = names.topic("/clock");
        let topics: Vec<&str> = writers
            .values()
            .map(|w| w.name.as_str())
            .chain(clock_pub.as_ref().map(|_| clock_topic.as_str()))
            .collect();
        let missing = |node: &ros2_client::Node| -> Vec<String> {
            topics
                .iter()
                .filter(|n| node.subscription_count(n) == 0)
                .map(|n| n.to_string())
                .collect()
        };
        let mut left = missing(&node);
        while !left.is_empty() && Instant::now() < until && !opts.stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(10));
            left = missing(&node);
        }
        left.sort();
        summary.unsubscribed = left;
        summary.waited = t0.elapsed().as_secs_f64();
    }
    let delay_until = Instant::now() + Duration::from_secs_f64(opts.delay.max(0.0));
    sleep_until(delay_until, &opts.stop);
    let clock_period = opts
        .clock_hz
        .map(|hz| Duration::from_secs_f64(1.0 / hz.max(0.1)));
    'passes: loop {
        let start = Instant::now();
        let bag_time_at =
            |wall: Instant| first + ((wall - start).as_secs_f64() * opts.rate * 1e9) as i64;
        let mut next_clock = start;
        // `cap`: the bag time of the message to be published next (plus 1 µs for the
        // rounding of the tick times): a tick later than it waits until the message is
        // out, so that a reader never sees a /clock ahead of a message written for an
        // earlier time (which a busy replay, woken late, would otherwise publish first,
        // and a headerless sample would take that later tick)
        let publish_clock =
            |now: Instant, next_clock: &mut Instant, summary: &mut ReplaySummary, cap: i64| {
                if let (Some(p), Some(period)) = (&clock_pub, clock_period) {
                    while *next_clock <= now && bag_time_at(*next_clock).min(last) <= cap {
                        let bt = bag_time_at(*next_clock).min(last);
                        if p.publish(Clock {
                            clock: Time::from_nanos(bt),
                        })
                        .is_ok()
                        {
                            summary.clock_messages += 1;
                        }
                        *next_clock += period;
                    }
                }
            };
        publish_clock(start, &mut next_clock, &mut summary, first);
        for m in msgs.iter().filter(|m| m.log_time as i64 >= first) {
            let cap = m.log_time as i64 + 1_000;
            let due = start
                + Duration::from_secs_f64(
                    ((m.log_time as i64 - first) as f64 * 1e-9 / opts.rate).max(0.0),
                );
            // Publish the clock on time while waiting for the message.
            loop {
                if opts.stop.load(Ordering::SeqCst) {
                    break 'passes;
                }
                let now = Instant::now();
                if now >= due {
                    break;
                }
                let wake = clock_period.map(|_| next_clock.min(due)).unwrap_or(due);
                sleep_until(wake.max(now), &opts.stop);
                publish_clock(Instant::now(), &mut next_clock, &mut summary, cap);
            }
            publish_clock(Instant::now(), &mut next_clock, &mut summary, cap);
            let w = writers.get_mut(m.topic()).expect("writer per topic");
            let ok = forward(w, &m.data);
            if ok {
                *summary.published.entry(w.name.clone()).or_insert(0) += 1;
            } else {
                summary.skipped += 1;
            }
        }
        summary.passes += 1;
        if !opts.repeat || opts.stop.load(Ordering::SeqCst) {
            break;
        }
    }
    // Reliable readers must have acknowledged the last samples before the writers go
    // (a fixed linger of 200 ms, later 1 s, lost the last pose now and then on a busy
    // machine). Best-effort writers return at once; a reader that never acknowledges
    // costs at most ACK_WAIT in all.
    const ACK_WAIT: Duration = Duration::from_secs(5);
    let ack_deadline = Instant::now() + ACK_WAIT;
    for w in writers.values() {
        let left = ack_deadline.saturating_duration_since(Instant::now());
        let mut acked = matches!(w.le.wait_for_acknowledgments(left), Ok(true));
        if let Some(be) = &w.be {
            let left = ack_deadline.saturating_duration_since(Instant::now());
            acked &= matches!(be.wait_for_acknowledgments(left), Ok(true));
        }
        if !acked {
            summary.unacknowledged.push(w.name.clone());
        }
    }
    drop(writers);
    drop(clock_pub);
    drop(node);
    let _ = spin.join();
    Ok(summary)
}

fn forward(w: &mut RawWriter, payload: &[u8]) -> bool {
    if payload.len() < 4 {
        return false;
    }
    let body = RawBody(Bytes::copy_from_slice(&payload[4..]));
    match (payload[0], payload[1]) {
        (0x00, 0x01) => w.le.write(body, Some(Timestamp::now())).is_ok(),
        (0x00, 0x00) => {
            if w.be.is_none() {
                // The big-endian writer is made on demand (rare).
                w.be = w
                    .publisher
                    .create_datawriter_no_key::<RawBody, RawAdapter<true>>(
                        &w.topic,
                        Some(w.qos.clone()),
                    )
                    .ok();
            }
            match &w.be {
                Some(be) => be.write(body, Some(Timestamp::now())).is_ok(),
                None => false,
            }
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use ros2_client::qos::{Durability, History, Reliability};

    #[test]
    fn replay_qos_is_the_recorded_one_at_least_ten_deep() {
        let latched = super::Qos::ros_default().transient_local().keep_last(1);
        let q = super::replay_qos(Some(&latched.offered_qos_profiles()));
        assert_eq!(q.durability, Durability::TransientLocal);
        assert!(matches!(q.reliability, Reliability::Reliable { .. }));
        assert_eq!(q.history, History::KeepLast { depth: 10 });
        // Jazzy writes strings.
        let jazzy = "- history: keep_last\n  depth: 50\n  reliability: best_effort\n  durability: volatile\n";
        let q = super::replay_qos(Some(jazzy));
        assert_eq!(q.reliability, Reliability::BestEffort);
        assert_eq!(q.durability, Durability::Volatile);
        assert_eq!(q.history, History::KeepLast { depth: 50 });
        assert_eq!(super::replay_qos(None), super::ros_types::ros_default());
        assert_eq!(
            super::replay_qos(Some("not: [yaml")),
            super::ros_types::ros_default()
        );
    }

    #[test]
    fn dds_type_names() {
        assert_eq!(
            super::dds_type("geometry_msgs/msg/PoseStamped").as_deref(),
            Some("geometry_msgs::msg::dds_::PoseStamped_")
        );
        assert_eq!(super::dds_type("a/B").as_deref(), Some("a::msg::dds_::B_"));
        assert_eq!(super::dds_type("bad"), None);
    }
}
