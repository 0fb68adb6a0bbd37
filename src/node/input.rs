//! The node's input side: validated flexion and load samples by stamp, and the
//! interpolant the physics reads them through.
//!
//! * Flexion is interpolated C² by a natural cubic spline through the recent samples
//!   (second derivatives `M_i` from the tridiagonal system
//!   `h_{i−1}M_{i−1} + 2(h_{i−1}+h_i)M_i + h_iM_{i+1} = 6(Δ_i − Δ_{i−1})`,
//!   `Δ_i = (φ_{i+1} − φ_i)/h_i`, `M_0 = M_{n−1} = 0`), giving φ, φ̇ and φ̈. With two
//!   samples it is linear, with one constant. The spline is rebuilt as samples arrive,
//!   so φ is C² over each interval the physics advances across.
//! * Loads are interpolated linearly, component by component.
//! * Outside the samples nothing is extrapolated: before the first sample the first is
//!   used, after the last the last is held (φ̇ = φ̈ = 0). The node only asks beyond the
//!   newest sample when it reports that it holds the last input (input timeout).
//!
//! Bad samples are dropped and counted ([`Rejection`]): non-finite values, a force
//! above [`MAX_FORCE`] or a moment above [`MAX_MOMENT`], a flexion outside
//! [`FLEXION_RANGE`], or a stamp older than the newest sample already held.

use std::collections::VecDeque;

use nalgebra::Vector3;

use super::physics::{FlexionState, InputSource, LoadState};

/// Largest accepted load force magnitude [N] (≈ 27 body weights of 75 kg).
pub const MAX_FORCE: f64 = 20_000.0;
/// Largest accepted load moment magnitude [N·m].
pub const MAX_MOMENT: f64 = 2_000.0;
/// Accepted flexion angles [rad] (−29° … 143°).
pub const FLEXION_RANGE: (f64, f64) = (-0.5, 2.5);
/// How far back samples are kept [s].
pub const HISTORY: f64 = 2.0;
/// Samples kept per input at most.
pub const MAX_SAMPLES: usize = 4096;
/// Samples before the start of an increment that the spline window includes.
const WINDOW_BEFORE: usize = 6;
/// A sample closer than this to the previous one is skipped (counted as thinned) [s]:
/// a spline through nearly coincident knots has meaningless derivatives. A sample with
/// the same stamp replaces the previous one.
pub const MIN_SPACING: f64 = 1e-3;
/// Samples in a spline window at most.
const WINDOW_MAX: usize = 64;

/// Why an input sample was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// NaN or infinite value or stamp.
    NotFinite,
    /// |F| > [`MAX_FORCE`].
    AbsurdForce,
    /// |M| > [`MAX_MOMENT`].
    AbsurdMoment,
    /// Flexion outside [`FLEXION_RANGE`].
    FlexionOutOfRange,
    /// Stamp older than the newest sample held (out of order).
    Stale,
}

impl Rejection {
    /// Short description for logs and diagnostics.
    pub fn describe(&self) -> &'static str {
        match self {
            Rejection::NotFinite => "NaN or infinite value",
            Rejection::AbsurdForce => "force magnitude above 20 kN",
            Rejection::AbsurdMoment => "moment magnitude above 2 kN·m",
            Rejection::FlexionOutOfRange => "flexion outside -0.5…2.5 rad",
            Rejection::Stale => "stamp older than the newest sample",
        }
    }

    /// Key in the diagnostics values.
    pub fn key(&self) -> &'static str {
        match self {
            Rejection::NotFinite => "dropped_not_finite",
            Rejection::AbsurdForce => "dropped_absurd_force",
            Rejection::AbsurdMoment => "dropped_absurd_moment",
            Rejection::FlexionOutOfRange => "dropped_flexion_range",
            Rejection::Stale => "dropped_stale",
        }
    }

    /// Every rejection kind.
    pub const ALL: [Rejection; 5] = [
        Rejection::NotFinite,
        Rejection::AbsurdForce,
        Rejection::AbsurdMoment,
        Rejection::FlexionOutOfRange,
        Rejection::Stale,
    ];
}

/// Counts of accepted and dropped samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InputCounters {
    pub flexion_accepted: u64,
    pub load_accepted: u64,
    /// Samples skipped because they came less than [`MIN_SPACING`] after the previous.
    pub thinned: u64,
    /// Dropped samples by [`Rejection`] (index = position in [`Rejection::ALL`]).
    pub dropped: [u64; 5],
}

impl InputCounters {
    /// Dropped samples of one kind.
    pub fn dropped(&self, r: Rejection) -> u64 {
        self.dropped[Rejection::ALL.iter().position(|x| *x == r).unwrap_or(0)]
    }

    /// Every dropped sample.
    pub fn dropped_total(&self) -> u64 {
        self.dropped.iter().sum()
    }
}

/// One load sample: stamp [s], force [N], moment [N·m] (frame `tibia`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadSample {
    pub t: f64,
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
}

/// The recent validated inputs, by simulation-time stamp [s].
#[derive(Debug, Clone, Default)]
pub struct InputBuffer {
    flexion: VecDeque<(f64, f64)>,
    load: VecDeque<LoadSample>,
    counters: InputCounters,
}

impl InputBuffer {
    pub fn new() -> InputBuffer {
        InputBuffer::default()
    }

    fn count(&mut self, r: Rejection) -> Rejection {
        let i = Rejection::ALL.iter().position(|x| *x == r).unwrap_or(0);
        self.counters.dropped[i] += 1;
        r
    }

    /// Add a flexion sample: stamp `t` [s], angle [rad].
    pub fn push_flexion(&mut self, t: f64, angle: f64) -> Result<(), Rejection> {
        if !(t.is_finite() && angle.is_finite()) {
            return Err(self.count(Rejection::NotFinite));
        }
        if !(FLEXION_RANGE.0..=FLEXION_RANGE.1).contains(&angle) {
            return Err(self.count(Rejection::FlexionOutOfRange));
        }
        match self.flexion.back() {
            Some(&(last, _)) if t < last => return Err(self.count(Rejection::Stale)),
            Some(&(last, _)) if t == last => {
                self.flexion.pop_back();
            }
            Some(&(last, _)) if t - last < MIN_SPACING => {
                self.counters.thinned += 1;
                return Ok(());
            }
            _ => {}
        }
        self.flexion.push_back((t, angle));
        self.counters.flexion_accepted += 1;
        prune(&mut self.flexion, |s| s.0);
        Ok(())
    }

    /// Add a load sample: stamp `t` [s], force [N], moment [N·m].
    pub fn push_load(
        &mut self,
        t: f64,
        force: Vector3<f64>,
        moment: Vector3<f64>,
    ) -> Result<(), Rejection> {
        if !(t.is_finite() && force.iter().chain(moment.iter()).all(|v| v.is_finite())) {
            return Err(self.count(Rejection::NotFinite));
        }
        if force.norm() > MAX_FORCE {
            return Err(self.count(Rejection::AbsurdForce));
        }
        if moment.norm() > MAX_MOMENT {
            return Err(self.count(Rejection::AbsurdMoment));
        }
        match self.load.back() {
            Some(last) if t < last.t => return Err(self.count(Rejection::Stale)),
            Some(last) if t == last.t => {
                self.load.pop_back();
            }
            Some(last) if t - last.t < MIN_SPACING => {
                self.counters.thinned += 1;
                return Ok(());
            }
            _ => {}
        }
        self.load.push_back(LoadSample { t, force, moment });
        self.counters.load_accepted += 1;
        prune(&mut self.load, |s| s.t);
        Ok(())
    }

    /// Stamp of the newest flexion sample [s].
    pub fn newest_flexion(&self) -> Option<f64> {
        self.flexion.back().map(|s| s.0)
    }

    /// Stamp of the newest load sample [s].
    pub fn newest_load(&self) -> Option<f64> {
        self.load.back().map(|s| s.t)
    }

    /// The time up to which both inputs are known: the older of the two newest stamps.
    /// `None` until both have arrived.
    pub fn known_until(&self) -> Option<f64> {
        Some(self.newest_flexion()?.min(self.newest_load()?))
    }

    /// The first instant both inputs are known: the later of the two oldest stamps.
    pub fn first_known(&self) -> Option<f64> {
        Some(self.flexion.front()?.0.max(self.load.front()?.t))
    }

    /// Accepted and dropped counts.
    pub fn counters(&self) -> InputCounters {
        self.counters
    }

    /// Forget every sample (counters stay).
    pub fn clear(&mut self) {
        self.flexion.clear();
        self.load.clear();
    }

    /// An interpolant over the samples relevant from time `from` [s] on.
    pub fn window(&self, from: f64) -> InputWindow {
        let fi = start_index(self.flexion.iter().map(|s| s.0), from);
        let li = start_index(self.load.iter().map(|s| s.t), from);
        let flex: Vec<(f64, f64)> = self
            .flexion
            .iter()
            .skip(fi)
            .take(WINDOW_MAX)
            .copied()
            .collect();
        let load: Vec<LoadSample> = self.load.iter().skip(li).copied().collect();
        InputWindow {
            flexion: FlexionSpline::new(&flex),
            load,
        }
    }
}

/// Index of the first sample to include for an increment starting at `from`.
fn start_index(stamps: impl Iterator<Item = f64>, from: f64) -> usize {
    let stamps: Vec<f64> = stamps.collect();
    let before = stamps.partition_point(|&t| t <= from);
    before.saturating_sub(WINDOW_BEFORE)
}

fn prune<T>(q: &mut VecDeque<T>, stamp: impl Fn(&T) -> f64) {
    let newest = q.back().map(&stamp).unwrap_or(0.0);
    while q.len() > MAX_SAMPLES || (q.len() > 2 * WINDOW_BEFORE && stamp(&q[0]) < newest - HISTORY)
    {
        q.pop_front();
    }
}

/// A natural cubic spline through `(t_i, φ_i)`, evaluated with its first two
/// derivatives. Fewer than three points: linear (two) or constant (one).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlexionSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl FlexionSpline {
    /// Build from points with strictly increasing `t`.
    pub fn new(points: &[(f64, f64)]) -> FlexionSpline {
        let t: Vec<f64> = points.iter().map(|p| p.0).collect();
        let y: Vec<f64> = points.iter().map(|p| p.1).collect();
        let n = t.len();
        let mut m = vec![0.0; n];
        if n >= 3 {
            // Thomas algorithm on the interior unknowns M_1 … M_{n−2}.
            let k = n - 2;
            let h: Vec<f64> = (0..n - 1).map(|i| t[i + 1] - t[i]).collect();
            let mut diag = vec![0.0; k];
            let mut upper = vec![0.0; k];
            let mut rhs = vec![0.0; k];
            for j in 0..k {
                let i = j + 1;
                diag[j] = 2.0 * (h[i - 1] + h[i]);
                upper[j] = h[i];
                rhs[j] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
            }
            for j in 1..k {
                let lower = h[j]; // coefficient of M_j in row j+1 (h_{i−1} with i = j+1)
                let w = lower / diag[j - 1];
                diag[j] -= w * upper[j - 1];
                rhs[j] -= w * rhs[j - 1];
            }
            let mut x = vec![0.0; k];
            x[k - 1] = rhs[k - 1] / diag[k - 1];
            for j in (0..k - 1).rev() {
                x[j] = (rhs[j] - upper[j] * x[j + 1]) / diag[j];
            }
            m[1..n - 1].copy_from_slice(&x);
        }
        FlexionSpline { t, y, m }
    }

    /// Number of knots.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True without knots.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// φ, φ̇, φ̈ at `t`; held constant outside the knots.
    pub fn eval(&self, t: f64) -> FlexionState {
        let n = self.t.len();
        if n == 0 {
            return FlexionState::default();
        }
        let hold = |y: f64| FlexionState {
            angle: y,
            rate: 0.0,
            acceleration: 0.0,
        };
        if t <= self.t[0] {
            return hold(self.y[0]);
        }
        if t >= self.t[n - 1] {
            return hold(self.y[n - 1]);
        }
        let i = self.t.partition_point(|&k| k <= t) - 1;
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let (y0, y1) = (self.y[i], self.y[i + 1]);
        let h = t1 - t0;
        if n == 2 {
            let rate = (y1 - y0) / h;
            return FlexionState {
                angle: y0 + rate * (t - t0),
                rate,
                acceleration: 0.0,
            };
        }
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let a = t1 - t;
        let b = t - t0;
        let c0 = y0 / h - m0 * h / 6.0;
        let c1 = y1 / h - m1 * h / 6.0;
        FlexionState {
            angle: m0 * a * a * a / (6.0 * h) + m1 * b * b * b / (6.0 * h) + c0 * a + c1 * b,
            rate: -m0 * a * a / (2.0 * h) + m1 * b * b / (2.0 * h) - c0 + c1,
            acceleration: m0 * a / h + m1 * b / h,
        }
    }
}

/// The interpolant handed to [`super::physics::NodePhysics::advance_to`].
#[derive(Debug, Clone, Default)]
pub struct InputWindow {
    flexion: FlexionSpline,
    load: Vec<LoadSample>,
}

impl InputSource for InputWindow {
    fn flexion(&self, t: f64) -> FlexionState {
        self.flexion.eval(t)
    }

    fn load(&self, t: f64) -> LoadState {
        let s = &self.load;
        if s.is_empty() {
            return LoadState::default();
        }
        let at = |x: &LoadSample| LoadState {
            force: x.force,
            moment: x.moment,
        };
        if t <= s[0].t {
            return at(&s[0]);
        }
        if t >= s[s.len() - 1].t {
            return at(&s[s.len() - 1]);
        }
        let i = s.partition_point(|x| x.t <= t) - 1;
        let w = (t - s[i].t) / (s[i + 1].t - s[i].t);
        LoadState {
            force: s[i].force.lerp(&s[i + 1].force, w),
            moment: s[i].moment.lerp(&s[i + 1].moment, w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_interpolates_knots_and_is_c2() {
        let pts: Vec<(f64, f64)> = [0.0f64, 0.01, 0.025, 0.03, 0.05, 0.07]
            .iter()
            .map(|&t| (t, (10.0 * t).sin() + 3.0 * t * t))
            .collect();
        let s = FlexionSpline::new(&pts);
        let eps = 1e-9;
        for (i, &(t, y)) in pts.iter().enumerate() {
            assert!((s.eval(t + if i == 0 { 1e-12 } else { 0.0 }).angle - y).abs() < 1e-9);
            if i > 0 && i + 1 < pts.len() {
                let l = s.eval(t - eps);
                let r = s.eval(t + eps);
                assert!((l.angle - r.angle).abs() < 1e-7, "C0 at knot {i}");
                assert!((l.rate - r.rate).abs() < 1e-6, "C1 at knot {i}");
                assert!(
                    (l.acceleration - r.acceleration).abs() < 1e-4,
                    "C2 at knot {i}: {} vs {}",
                    l.acceleration,
                    r.acceleration
                );
            }
        }
        // Natural end conditions.
        assert!(s.eval(1e-12).acceleration.abs() < 1e-6);
        assert!(s.eval(0.07 - 1e-12).acceleration.abs() < 1e-6);
    }

    #[test]
    fn spline_derivatives_match_finite_differences_and_closed_form() {
        // φ = 0.5 + 0.6 sin(2π t), sampled at 100 Hz: interior derivatives against the
        // closed form, and φ̇ against a central difference of the spline itself.
        let w = 2.0 * std::f64::consts::PI;
        let pts: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let t = i as f64 * 0.01;
                (t, 0.5 + 0.6 * (w * t).sin())
            })
            .collect();
        let s = FlexionSpline::new(&pts);
        for k in 0..50 {
            let t = 0.3 + k as f64 * 0.00831;
            let e = s.eval(t);
            assert!((e.angle - (0.5 + 0.6 * (w * t).sin())).abs() < 2e-6);
            assert!(
                (e.rate - 0.6 * w * (w * t).cos()).abs() < 2e-3,
                "rate at {t}"
            );
            assert!(
                (e.acceleration + 0.6 * w * w * (w * t).sin()).abs() < 0.1,
                "acceleration at {t}: {} vs {}",
                e.acceleration,
                -0.6 * w * w * (w * t).sin()
            );
            let h = 1e-6;
            let fd = (s.eval(t + h).angle - s.eval(t - h).angle) / (2.0 * h);
            assert!((fd - e.rate).abs() < 1e-6);
            let fd2 = (s.eval(t + h).rate - s.eval(t - h).rate) / (2.0 * h);
            assert!((fd2 - e.acceleration).abs() < 1e-4);
        }
    }

    #[test]
    fn linear_data_gives_a_straight_line() {
        let pts: Vec<(f64, f64)> = (0..6)
            .map(|i| (i as f64 * 0.1, 0.2 + 0.4 * i as f64 * 0.1))
            .collect();
        let s = FlexionSpline::new(&pts);
        let e = s.eval(0.23);
        assert!((e.angle - (0.2 + 0.4 * 0.23)).abs() < 1e-12);
        assert!((e.rate - 0.4).abs() < 1e-12);
        assert!(e.acceleration.abs() < 1e-9);
        // Held after the last knot, never extrapolated.
        let e = s.eval(0.9);
        assert_eq!((e.angle, e.rate), (0.2 + 0.4 * 0.5, 0.0));
    }

    #[test]
    fn bad_samples_are_dropped_and_counted() {
        let mut b = InputBuffer::new();
        let z = Vector3::zeros();
        assert_eq!(b.push_flexion(0.0, f64::NAN), Err(Rejection::NotFinite));
        assert_eq!(b.push_flexion(0.0, 2.6), Err(Rejection::FlexionOutOfRange));
        assert_eq!(b.push_flexion(0.0, -0.6), Err(Rejection::FlexionOutOfRange));
        assert!(b.push_flexion(0.1, 0.3).is_ok());
        assert_eq!(b.push_flexion(0.05, 0.3), Err(Rejection::Stale));
        let big = Vector3::new(0.0, -20_001.0, 0.0);
        assert_eq!(b.push_load(0.1, big, z), Err(Rejection::AbsurdForce));
        assert_eq!(
            b.push_load(0.1, z, Vector3::new(0.0, 0.0, f64::INFINITY)),
            Err(Rejection::NotFinite)
        );
        assert_eq!(
            b.push_load(0.1, z, Vector3::new(2001.0, 0.0, 0.0)),
            Err(Rejection::AbsurdMoment)
        );
        assert_eq!(b.known_until(), None);
        assert!(b
            .push_load(0.1, Vector3::new(0.0, -19_999.0, 0.0), z)
            .is_ok());
        assert_eq!(b.known_until(), Some(0.1));
        let c = b.counters();
        assert_eq!((c.flexion_accepted, c.load_accepted), (1, 1));
        assert_eq!(c.dropped(Rejection::NotFinite), 2);
        assert_eq!(c.dropped(Rejection::FlexionOutOfRange), 2);
        assert_eq!(c.dropped(Rejection::Stale), 1);
        assert_eq!(c.dropped(Rejection::AbsurdForce), 1);
        assert_eq!(c.dropped(Rejection::AbsurdMoment), 1);
        assert_eq!(c.dropped_total(), 7);
    }

    #[test]
    fn loads_interpolate_linearly_and_hold() {
        let mut b = InputBuffer::new();
        let z = Vector3::zeros();
        b.push_load(1.0, Vector3::new(0.0, -100.0, 0.0), z).unwrap();
        b.push_load(
            1.1,
            Vector3::new(0.0, -300.0, 10.0),
            Vector3::new(1.0, 0.0, 0.0),
        )
        .unwrap();
        b.push_flexion(1.0, 0.1).unwrap();
        let w = b.window(1.0);
        let l = w.load(1.025);
        assert!((l.force.y + 150.0).abs() < 1e-9);
        assert!((l.force.z - 2.5).abs() < 1e-9);
        assert!((l.moment.x - 0.25).abs() < 1e-12);
        assert_eq!(w.load(5.0).force.y, -300.0);
        assert_eq!(w.flexion(1.05).angle, 0.1);
    }
}
