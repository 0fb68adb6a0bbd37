//! The input side: flexion, load, the prescribed AP/IE motion (when the node follows
//! one) and `/clock` from their subscriptions (or from the gait feeder), validated,
//! stamped and pushed into the input buffer the physics reads; recorded as received.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use futures::{FutureExt, StreamExt};
use knee_io::msgs::builtin_interfaces::Time;
use knee_io::msgs::geometry_msgs::WrenchStamped;
use knee_io::msgs::rosgraph_msgs::Clock;
use knee_io::msgs::std_msgs::Float64;
use knee_io::outputs;
use knee_io::record::Channel;
use nalgebra::Vector3;
use ros2_client::log::LogLevel;
use ros2_client::Subscription;

use super::log::Logger;
use super::recording::Recording;
use crate::clock::{AtSource, NodeClock, PENDING_TIMEOUT};
use crate::gait_feed::GaitFeed;
use crate::input::{Cleared, InputBuffer, Rejection, Which};

/// The input buffer shared with the physics thread, and the condition it waits on.
pub(crate) struct Inputs {
    pub buf: Mutex<InputBuffer>,
    pub cv: Condvar,
}

impl Inputs {
    /// The inputs; `motion`: the node follows a prescribed AP/IE motion too.
    pub fn new(motion: bool) -> Inputs {
        Inputs {
            buf: Mutex::new(if motion {
                InputBuffer::with_motion()
            } else {
                InputBuffer::new()
            }),
            cv: Condvar::new(),
        }
    }

    pub fn lock(&self) -> std::sync::MutexGuard<'_, InputBuffer> {
        self.buf.lock().unwrap_or_else(|e| e.into_inner())
    }
}

pub(crate) struct InputSide {
    pub clock: Arc<NodeClock>,
    pub inputs: Arc<Inputs>,
    pub log: Arc<Logger>,
    /// The resolved input topic names, in [`Which`] order (flexion, load, prescribed
    /// AP, prescribed IE).
    pub topics: [String; 4],
    pub recording: Option<Arc<InputRecording>>,
}

/// The inputs' channels in the recording.
pub(crate) struct InputRecording {
    pub rec: Arc<Recording>,
    pub flexion: Channel<Float64>,
    pub load: Channel<WrenchStamped>,
    /// The prescribed AP and IE channels, when the node follows a prescribed motion.
    pub motion: Option<[Channel<Float64>; 2]>,
}

impl InputSide {
    fn topic(&self, which: Which) -> &str {
        &self.topics[which as usize]
    }

    /// A scalar sample (flexion, or the prescribed AP or IE: `Float64`, no header)
    /// stamped `ns` (its sample time), received at `receive_ns`. Recorded (log time
    /// `receive_ns`, publish time `ns`) whether valid or not.
    fn scalar(&self, which: Which, msg: &Float64, ns: i64, receive_ns: i64) {
        let (what, unit) = match which {
            Which::Flexion => ("flexion", "rad"),
            Which::Ap => ("prescribed AP", "m"),
            Which::Ie => ("prescribed IE", "rad"),
            Which::Load => unreachable!("loads are WrenchStamped"),
        };
        let Some(t) = self.clock.to_t(ns) else {
            self.log.limited(
                LogLevel::Warn,
                "noclock",
                &format!("{what} before the first /clock: dropped"),
            );
            return;
        };
        if let Some(r) = &self.recording {
            let ch = match (which, &r.motion) {
                (Which::Flexion, _) => Some(&r.flexion),
                (Which::Ap, Some(m)) => Some(&m[0]),
                (Which::Ie, Some(m)) => Some(&m[1]),
                _ => None,
            };
            if let Some(ch) = ch {
                r.rec.write(ch, receive_ns, ns, msg);
            }
        }
        if !self.on_the_clock(which, t, ns) {
            return;
        }
        let r = {
            let mut b = self.inputs.lock();
            match which {
                Which::Ap => b.push_ap(t, msg.data),
                Which::Ie => b.push_ie(t, msg.data),
                _ => b.push_flexion(t, msg.data),
            }
        };
        self.outcome(r, self.topic(which), || {
            format!("{what} = {} {unit}", msg.data)
        });
    }

    /// Whether a sample stamped `ns` (simulation time `t`) is on the node's time base;
    /// if not ([`crate::input::OFF_CLOCK`]), it is counted and dropped, and the log says
    /// what the two clocks read and the likely cause.
    fn on_the_clock(&self, which: Which, t: f64, ns: i64) -> bool {
        let (Some(now), Some(now_ns)) = (self.clock.t(), self.clock.now_ns()) else {
            return true;
        };
        let topic = self.topic(which);
        let r = self.inputs.lock().check_stamp(which, t, now);
        match r {
            Ok(None) => return true,
            Ok(Some(Cleared::ClockWentBack)) => {
                self.log.info(&format!(
                    "{topic}: a sample at {t:.3} s with the held ones ahead of the clock \
                     ({now:.3} s): the clock went back; held samples cleared"
                ));
                return true;
            }
            Ok(Some(Cleared::HeldAhead { ahead })) => {
                self.log.limited(
                    LogLevel::Warn,
                    "held_ahead",
                    &format!(
                        "{topic}: held samples were stamped up to {ahead:.3} s ahead of the clock \
                     ({now:.3} s) and this one ({t:.3} s) is on it: the publisher's stamps \
                     jumped ahead; those held samples cleared"
                    ),
                );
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
        let frame = msg.header.frame_id.trim_start_matches('/');
        if !(frame.is_empty() || frame == knee_io::outputs::TIBIA) {
            self.inputs.lock().reject(Rejection::WrongFrame);
            self.outcome(Err(Rejection::WrongFrame), self.topic(Which::Load), || {
                format!(
                    "frame_id `{}`; loads are the force and moment on the femur in the tibia frame about the femur origin, and the node does not transform them: publish them with frame_id `tibia` (or empty)",
                    msg.header.frame_id
                )
            });
            return;
        }
        let f = msg.wrench.force;
        let m = msg.wrench.torque;
        let r = self.inputs.lock().push_load(
            t,
            Vector3::new(f.x, f.y, f.z),
            Vector3::new(m.x, m.y, m.z),
        );
        self.outcome(r, self.topic(Which::Load), || {
            format!(
                "force = ({}, {}, {}) N, moment = ({}, {}, {}) N·m",
                f.x, f.y, f.z, m.x, m.y, m.z
            )
        });
    }
}

/// Deliver the gait's samples when the node clock reaches their time (lap `k` of a
/// repeated feed is shifted by `k · period`).
pub(crate) fn gait_feeder(side: InputSide, feed: GaitFeed, stop: Arc<AtomicBool>) {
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
            let (f, l) =
                outputs::input_messages(s.flexion, s.force, s.moment, Time::from_nanos(ns));
            side.scalar(Which::Flexion, &f, ns, ns);
            side.load(&l, ns, ns);
            if let Some([ap, ie]) = s.motion {
                side.scalar(Which::Ap, &Float64 { data: ap }, ns, ns);
                side.scalar(Which::Ie, &Float64 { data: ie }, ns, ns);
            }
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

pub(crate) type Flex = Subscription<Float64>;
pub(crate) type Load = Subscription<WrenchStamped>;

/// A headerless sample written after the newest `/clock` taken
/// ([`AtSource::Pending`]): held until the `/clock` written after it is taken, or for
/// [`PENDING_TIMEOUT`].
struct Held {
    which: Which,
    msg: Float64,
    /// DDS source timestamp [ns].
    source: i64,
    /// The node's clock when it arrived [ns] (its recorded log time).
    received: Option<i64>,
    arrived: Instant,
}

/// Stamp and push a `Float64` input: its sample time `ns` and reception time `rx`
/// (both `None` before the first `/clock`).
fn deliver(side: &InputSide, which: Which, msg: &Float64, ns: Option<i64>, rx: Option<i64>) {
    match (ns, rx) {
        (Some(ns), Some(rx)) => side.scalar(which, msg, ns, rx),
        _ => side.log.limited(
            LogLevel::Warn,
            "noclock",
            &format!(
                "{}: sample before the first /clock: dropped",
                side.topic(which)
            ),
        ),
    }
}

/// A `Float64` input message as it came off its subscription: stamped at once, or
/// held in `held`.
///
/// Its sample time: on a wall clock the writer's source timestamp; under sim time the
/// `/clock` value that stood when it was written (by its source timestamp,
/// [`NodeClock::at_source`]), held while a tick written before it may still be on its
/// way, else (no source timestamp, another host's clock) the one at reception.
fn on_float(
    side: &InputSide,
    which: Which,
    m: Result<(Float64, ros2_client::MessageInfo), impl std::fmt::Debug>,
    held: &mut VecDeque<Held>,
) {
    match m {
        Ok((msg, info)) => {
            let source = info
                .source_timestamp()
                .map(|t| t.to_nanos())
                .filter(|&s| s > 0);
            let received = side.clock.now_ns();
            let ns = match (side.clock.is_sim(), source) {
                (false, Some(s)) => Some(s),
                (true, Some(s)) => {
                    let at = side.clock.at_source(s);
                    // behind a held sample of its own input it waits too (in order)
                    if at == AtSource::Pending || held.iter().any(|h| h.which == which) {
                        held.push_back(Held {
                            which,
                            msg,
                            source: s,
                            received,
                            arrived: Instant::now(),
                        });
                        return;
                    }
                    match at {
                        AtSource::Clock(v) => Some(v),
                        _ => received,
                    }
                }
                _ => received,
            };
            deliver(side, which, &msg, ns, received);
        }
        Err(e) => {
            side.inputs.lock().reject(Rejection::Undecodable);
            side.log.limited(
                LogLevel::Warn,
                "floatread",
                &format!(
                    "{}: sample dropped, its payload does not decode: {e:?}",
                    side.topic(which)
                ),
            );
        }
    }
}

/// Deliver the held samples whose `/clock` is now known, in their order, and (with
/// `timeout`) those held longer than it, with the newest `/clock` taken.
fn release(side: &InputSide, held: &mut VecDeque<Held>, timeout: Option<Duration>) {
    let mut i = 0;
    while i < held.len() {
        let h = &held[i];
        let ns = match side.clock.at_source(h.source) {
            AtSource::Clock(v) => Some(v),
            AtSource::Unmapped => h.received,
            AtSource::Pending if timeout.is_some_and(|d| h.arrived.elapsed() >= d) => {
                side.clock.sim_ns_at_source(h.source).or(h.received)
            }
            AtSource::Pending => {
                i += 1;
                continue;
            }
        };
        // an earlier sample of the same input still waits: keep the order
        if held.iter().take(i).any(|e| e.which == h.which) {
            i += 1;
            continue;
        }
        if let Some(h) = held.remove(i) {
            deliver(side, h.which, &h.msg, ns, h.received);
        }
    }
}

/// The input subscriptions the node reads (none of flexion, load and motion when fed
/// from a gait file).
pub(crate) struct InputSubscriptions {
    pub flexion: Option<Flex>,
    pub load: Option<Load>,
    /// The prescribed AP and IE subscriptions, when the node follows a prescribed
    /// motion from topics.
    pub motion: Option<[Flex; 2]>,
    pub clock: Option<Subscription<Clock>>,
}

pub(crate) fn subscription_thread(
    side: InputSide,
    subs: InputSubscriptions,
    stop: futures::channel::oneshot::Receiver<()>,
) {
    let InputSubscriptions {
        flexion: flex,
        load,
        motion,
        clock,
    } = subs;
    let (ap, ie) = match motion {
        Some([a, i]) => (Some(a), Some(i)),
        None => (None, None),
    };
    futures::executor::block_on(async move {
        let mut flex_s = match &flex {
            Some(s) => s.async_stream().boxed_local().fuse(),
            None => futures::stream::pending().boxed_local().fuse(),
        };
        let mut ap_s = match &ap {
            Some(s) => s.async_stream().boxed_local().fuse(),
            None => futures::stream::pending().boxed_local().fuse(),
        };
        let mut ie_s = match &ie {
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
        // under sim time: a wake every 20 ms, for the held samples' timeout
        let mut wake_s = if clock.is_some() {
            let (tx, rx) = futures::channel::mpsc::unbounded::<()>();
            let spawned = thread::Builder::new()
                .name("knee_sim-held-inputs".into())
                .spawn(move || {
                    while tx.unbounded_send(()).is_ok() {
                        thread::sleep(Duration::from_millis(20));
                    }
                });
            match spawned {
                Ok(_) => rx.boxed_local().fuse(),
                Err(_) => futures::stream::pending().boxed_local().fuse(),
            }
        } else {
            futures::stream::pending().boxed_local().fuse()
        };
        let mut held: VecDeque<Held> = VecDeque::new();
        loop {
            // biased, /clock first: a tick and the samples written after it, taken
            // in one wake, are handled in that order
            futures::select_biased! {
                m = clock_s.select_next_some() => match m {
                    Ok((c, info)) => {
                        let source = info.source_timestamp().map(|t| t.to_nanos());
                        // the held samples written before this tick are known now:
                        // pushed before the clock passes them
                        side.clock.remember(c.clock.as_nanos(), source);
                        release(&side, &mut held, None);
                        side.clock.on_clock(c.clock.as_nanos());
                        side.inputs.cv.notify_all();
                    }
                    Err(e) => side.log.limited(LogLevel::Warn, "clockread", &format!("/clock read error: {e:?}")),
                },
                m = flex_s.select_next_some() => on_float(&side, Which::Flexion, m, &mut held),
                m = ap_s.select_next_some() => on_float(&side, Which::Ap, m, &mut held),
                m = ie_s.select_next_some() => on_float(&side, Which::Ie, m, &mut held),
                m = load_s.select_next_some() => match m {
                    Ok((msg, info)) => {
                        let ns = side.clock.now_ns().unwrap_or(0);
                        let sent = info.source_timestamp().map_or(ns, |t| t.to_nanos());
                        side.load(&msg, ns, sent);
                    }
                    Err(e) => {
                        side.inputs.lock().reject(Rejection::Undecodable);
                        side.log.limited(LogLevel::Warn, "loadread", &format!("load dropped, its payload does not decode: {e:?}"));
                    }
                },
                _ = wake_s.select_next_some() => {
                    if !held.is_empty() {
                        release(&side, &mut held, Some(PENDING_TIMEOUT));
                        side.inputs.cv.notify_all();
                    }
                }
                _ = stop => break,
            }
        }
    });
}
