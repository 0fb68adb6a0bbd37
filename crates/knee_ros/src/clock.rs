//! The node's clock: wall time (default) or `/clock` (`use_sim_time: true`), and the
//! mapping between ROS time [ns since the epoch] and simulation time t [s since the
//! node's origin].
//!
//! The origin is the wall time at start, or the first `/clock` value received. ROS
//! stamps of outputs are `origin + round(t·1e9)`. Under sim time the clock holds the
//! latest `/clock` value (as rclcpp does); a backward jump (a looped replay) is flagged
//! so the node can restart the physics.
//!
//! Under sim time the clock also keeps the last [`CLOCK_HISTORY`] `/clock` values with
//! the DDS source timestamps (the publisher's wall clock) they were written at, so that
//! a sample without a header can be stamped with the `/clock` value that stood when
//! it was *published* ([`NodeClock::sim_ns_at_source`]) rather than when it was
//! received: a replayed bag writes `/clock` t and then the samples of t, but a
//! subscriber may take them in either order, or take the samples after the next tick.
//! A sample written after the newest tick taken is held by the input side until a tick
//! written after it is taken ([`NodeClock::at_source`], [`AtSource::Pending`]): a tick
//! written in between may still be on its way.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Mutex;

const UNSET: i64 = i64::MIN;

/// A sample written more than this after the newest `/clock` taken [ns] is not mapped
/// by it ([`NodeClock::sim_ns_at_source`]): a `/clock` tick is usually 10 ms (100 Hz)
/// or 25 ms (`ros2 bag play`'s 40 Hz).
const MAX_TICK_NS: i64 = 50_000_000;

/// `/clock` messages remembered with their source timestamps (2.5 s at 100 Hz).
pub const CLOCK_HISTORY: usize = 256;

/// What [`NodeClock::at_source`] knows of a sample's `/clock` time.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum AtSource {
    /// The `/clock` value [ns] that stood when the sample was written.
    Clock(i64),
    /// Written after the newest `/clock` taken and within [`MAX_TICK_NS`] of it: a tick
    /// written in between may still be on its way, so wait for a later `/clock` (or
    /// give up after [`PENDING_TIMEOUT`] and take [`NodeClock::sim_ns_at_source`]).
    Pending,
    /// Not mapped: a wall clock, no `/clock` remembered yet, written before every
    /// remembered tick, or further after the newest than a tick (another host's
    /// clock); the caller uses the reception time.
    Unmapped,
}

/// How long a [`AtSource::Pending`] sample waits for the `/clock` after it [wall
/// time] before it takes the newest one: two of the longest ticks.
pub const PENDING_TIMEOUT: std::time::Duration = std::time::Duration::from_millis(100);

/// Wall clock or `/clock`.
#[derive(Debug)]
pub struct NodeClock {
    sim: bool,
    origin_ns: AtomicI64,
    sim_now_ns: AtomicI64,
    jumped_back: AtomicBool,
    /// `(source timestamp, /clock value)` [ns] of the latest `/clock` messages, in
    /// arrival order.
    history: Mutex<VecDeque<(i64, i64)>>,
}

/// Wall-clock time now [ns since the Unix epoch].
pub fn wall_now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

impl NodeClock {
    /// A wall clock with its origin now.
    pub fn wall() -> NodeClock {
        NodeClock {
            sim: false,
            origin_ns: AtomicI64::new(wall_now_ns()),
            sim_now_ns: AtomicI64::new(UNSET),
            jumped_back: AtomicBool::new(false),
            history: Mutex::new(VecDeque::new()),
        }
    }

    /// A clock that follows `/clock`; it has no time until the first message.
    pub fn sim() -> NodeClock {
        NodeClock {
            sim: true,
            origin_ns: AtomicI64::new(UNSET),
            sim_now_ns: AtomicI64::new(UNSET),
            jumped_back: AtomicBool::new(false),
            history: Mutex::new(VecDeque::new()),
        }
    }

    /// True when following `/clock`.
    pub fn is_sim(&self) -> bool {
        self.sim
    }

    /// A `/clock` message arrived with time `ns`. Ignored by a wall clock.
    pub fn on_clock(&self, ns: i64) {
        if !self.sim {
            return;
        }
        let _ = self
            .origin_ns
            .compare_exchange(UNSET, ns, Ordering::SeqCst, Ordering::SeqCst);
        let prev = self.sim_now_ns.swap(ns, Ordering::SeqCst);
        if prev != UNSET && ns < prev {
            self.jumped_back.store(true, Ordering::SeqCst);
        }
    }

    /// A `/clock` message with time `ns` arrived, written at DDS source timestamp
    /// `source_ns` (the publisher's wall clock, when it sent one): as
    /// [`NodeClock::on_clock`], and remembered for [`NodeClock::sim_ns_at_source`].
    pub fn on_clock_from(&self, ns: i64, source_ns: Option<i64>) {
        self.remember(ns, source_ns);
        self.on_clock(ns);
    }

    /// Remember a `/clock` message (time `ns`, written at `source_ns`) for
    /// [`NodeClock::at_source`] without moving the clock yet ([`NodeClock::on_clock`]
    /// does): the samples it resolves can then be delivered before the clock passes
    /// them. Ignored by a wall clock.
    pub fn remember(&self, ns: i64, source_ns: Option<i64>) {
        if !self.sim {
            return;
        }
        if let Some(s) = source_ns.filter(|&s| s > 0) {
            let mut h = self.history.lock().unwrap_or_else(|e| e.into_inner());
            h.push_back((s, ns));
            if h.len() > CLOCK_HISTORY {
                h.pop_front();
            }
        }
    }

    /// How a sample without a header, written at DDS source timestamp `source_ns`,
    /// maps to `/clock` now ([`AtSource`]).
    ///
    /// The `/clock` messages of one writer arrive in the order written (one reliable
    /// or best-effort DDS writer), but not in order with another writer's samples. So a
    /// sample written at or before the newest `/clock` taken maps exactly (every tick
    /// written before it has been taken), whereas one written after it may have a
    /// tick still on its way that was written between the two ([`AtSource::Pending`])
    /// — it is known once a `/clock` written after the sample is taken.
    pub fn at_source(&self, source_ns: i64) -> AtSource {
        if !self.sim {
            return AtSource::Unmapped;
        }
        let h = self.history.lock().unwrap_or_else(|e| e.into_inner());
        let (Some(first), Some(last)) = (h.front(), h.back()) else {
            return AtSource::Unmapped;
        };
        if source_ns < first.0 || source_ns > last.0 + MAX_TICK_NS {
            AtSource::Unmapped
        } else if source_ns > last.0 {
            AtSource::Pending
        } else {
            h.iter()
                .rev()
                .find(|(s, _)| *s <= source_ns)
                .map_or(AtSource::Unmapped, |&(_, v)| AtSource::Clock(v))
        }
    }

    /// The `/clock` value [ns] that stood when a message was written at source
    /// timestamp `source_ns`, as far as is known now: [`NodeClock::at_source`]'s, and
    /// for a [`AtSource::Pending`] sample the newest tick taken (what a sample held
    /// past [`PENDING_TIMEOUT`] takes). `None` when unmapped: the caller then uses the
    /// reception time.
    pub fn sim_ns_at_source(&self, source_ns: i64) -> Option<i64> {
        match self.at_source(source_ns) {
            AtSource::Clock(v) => Some(v),
            AtSource::Pending => {
                let h = self.history.lock().unwrap_or_else(|e| e.into_inner());
                h.back().map(|&(_, v)| v)
            }
            AtSource::Unmapped => None,
        }
    }

    /// True once after `/clock` went backwards.
    pub fn take_jump(&self) -> bool {
        self.jumped_back.swap(false, Ordering::SeqCst)
    }

    /// ROS time now [ns]; `None` under sim time before the first `/clock`.
    pub fn now_ns(&self) -> Option<i64> {
        if self.sim {
            let v = self.sim_now_ns.load(Ordering::SeqCst);
            (v != UNSET).then_some(v)
        } else {
            Some(wall_now_ns())
        }
    }

    /// The origin [ns], once known.
    pub fn origin_ns(&self) -> Option<i64> {
        let v = self.origin_ns.load(Ordering::SeqCst);
        (v != UNSET).then_some(v)
    }

    /// Simulation time of ROS time `ns` [s].
    pub fn to_t(&self, ns: i64) -> Option<f64> {
        Some((ns - self.origin_ns()?) as f64 * 1e-9)
    }

    /// Simulation time now [s].
    pub fn t(&self) -> Option<f64> {
        self.to_t(self.now_ns()?)
    }

    /// ROS time [ns] of simulation time `t` [s].
    pub fn stamp_ns(&self, t: f64) -> i64 {
        self.origin_ns().unwrap_or(0) + (t * 1e9).round() as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_maps_and_flags_jumps() {
        let c = NodeClock::sim();
        assert_eq!(c.t(), None);
        c.on_clock(1_000_000_000_000);
        c.on_clock(1_000_500_000_000);
        assert_eq!(c.t(), Some(0.5));
        assert_eq!(c.stamp_ns(0.25), 1_000_250_000_000);
        assert!(!c.take_jump());
        c.on_clock(1_000_100_000_000);
        assert!(c.take_jump());
        assert!(!c.take_jump());
        let w = NodeClock::wall();
        assert!(w.t().unwrap() >= 0.0 && w.t().unwrap() < 1.0);
    }

    #[test]
    fn a_sample_is_stamped_with_the_clock_that_stood_when_it_was_written() {
        let c = NodeClock::sim();
        // /clock t = 0, 10, 20 ms written at wall 5.000, 5.010, 5.020 s
        for k in 0..3i64 {
            c.on_clock_from(k * 10_000_000, Some(5_000_000_000 + k * 10_000_000));
        }
        // written 1 ms after the second tick, taken after the third: the second's value
        assert_eq!(c.sim_ns_at_source(5_011_000_000), Some(10_000_000));
        assert_eq!(c.sim_ns_at_source(5_010_000_000), Some(10_000_000));
        assert_eq!(c.sim_ns_at_source(5_025_000_000), Some(20_000_000));
        // before every remembered tick, or far after the newest: not known
        assert_eq!(c.sim_ns_at_source(4_999_000_000), None);
        assert_eq!(c.sim_ns_at_source(5_100_000_000), None);
        // a looped replay: the clock goes back, later writes map to the new pass
        c.on_clock_from(0, Some(5_030_000_000));
        assert_eq!(c.sim_ns_at_source(5_031_000_000), Some(0));
        assert_eq!(c.sim_ns_at_source(5_021_000_000), Some(20_000_000));
        assert_eq!(NodeClock::wall().sim_ns_at_source(5_011_000_000), None);
    }

    #[test]
    fn a_sample_written_after_the_newest_clock_waits_for_the_next_one() {
        let c = NodeClock::sim();
        assert_eq!(c.at_source(5_000_000_000), AtSource::Unmapped);
        // ticks t = 0 and 10 ms written at wall 5.000 and 5.010 s; the tick of 20 ms,
        // written at 5.020 s, is still on its way
        for k in 0..2i64 {
            c.on_clock_from(k * 10_000_000, Some(5_000_000_000 + k * 10_000_000));
        }
        // written before the newest tick: known exactly
        assert_eq!(c.at_source(5_009_000_000), AtSource::Clock(0));
        assert_eq!(c.at_source(5_010_000_000), AtSource::Clock(10_000_000));
        // written after it (within a tick): the 20 ms tick may have come before it
        assert_eq!(c.at_source(5_020_500_000), AtSource::Pending);
        assert_eq!(c.at_source(5_011_000_000), AtSource::Pending);
        // remembered, not yet on the clock: the samples resolve before the clock moves
        c.remember(20_000_000, Some(5_020_000_000));
        assert_eq!(c.now_ns(), Some(10_000_000));
        assert_eq!(c.at_source(5_011_000_000), AtSource::Clock(10_000_000));
        // the one written after the 20 ms tick waits for the next
        assert_eq!(c.at_source(5_020_500_000), AtSource::Pending);
        c.remember(30_000_000, Some(5_030_000_000));
        assert_eq!(c.at_source(5_020_500_000), AtSource::Clock(20_000_000));
        // far after the newest, or before every tick: another clock, not mapped
        assert_eq!(c.at_source(5_100_000_000), AtSource::Unmapped);
        assert_eq!(c.at_source(4_000_000_000), AtSource::Unmapped);
        assert_eq!(
            NodeClock::wall().at_source(5_011_000_000),
            AtSource::Unmapped
        );
    }
}
