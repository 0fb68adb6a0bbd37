//! The causal C² flexion curve the real-time node reads its flexion input through.
//!
//! Flexion is interpolated by a piecewise quintic Hermite curve ([`FlexionCurve`]): it
//! passes through every sample and matches, at each, φ̇ and φ̈ estimated when the sample
//! arrived from it and the three samples before (the cubic through them,
//! differentiated: "smoothed finite differences" in docs/conventions.md §2). Knot derivatives
//! never change afterwards, so a new sample extends the curve without touching the
//! interval before it — what a node that integrates up to its newest sample needs. A
//! natural spline through the samples did rewrite its last interval with each sample
//! (its end condition φ̈ = 0 moved with the end), and the jumps in φ̈ it left at every
//! sample made the integrator take ~1.5× the steps it needs for the same motion.
//!
//! Outside the knots nothing is extrapolated: before the first the first is used, after
//! the last the last is held (φ̇ = φ̈ = 0).

pub use super::FlexionState;

/// One flexion knot: a sample with the derivatives estimated when it arrived.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlexionKnot {
    /// Stamp [s].
    pub t: f64,
    /// φ [rad] (the sample).
    pub angle: f64,
    /// φ̇ [rad/s], estimated from this and the (up to) three previous samples.
    pub rate: f64,
    /// φ̈ [rad/s²], estimated likewise.
    pub acceleration: f64,
}

impl FlexionKnot {
    /// The knot for sample `(t, angle)` after the knots `before` (oldest first; only the
    /// last three are used): φ̇ and φ̈ at `t` of the polynomial through the last up to
    /// four samples (cubic through four, quadratic through three, a line through two,
    /// constant for the first sample) — exact for cubics, error O(h³) in φ̇ and O(h²) in
    /// φ̈ for smooth motion sampled every h.
    pub fn new<'a>(
        before: impl DoubleEndedIterator<Item = &'a FlexionKnot>,
        t: f64,
        angle: f64,
    ) -> FlexionKnot {
        let mut pts = [(0.0, 0.0); 4];
        let mut n = 0;
        for k in before.rev().take(3) {
            pts[n] = (k.t, k.angle);
            n += 1;
        }
        pts[..n].reverse();
        pts[n] = (t, angle);
        let (rate, acceleration) = newton_derivatives(&pts[..=n]);
        FlexionKnot {
            t,
            angle,
            rate,
            acceleration,
        }
    }
}

/// P′ and P″ at the last abscissa of the polynomial interpolating `pts` (1 to 4
/// points, increasing abscissae), from Newton's divided differences.
fn newton_derivatives(pts: &[(f64, f64)]) -> (f64, f64) {
    let n = pts.len();
    let mut dd: [f64; 4] = [0.0; 4];
    for (i, p) in pts.iter().enumerate() {
        dd[i] = p.1;
    }
    // dd[j] becomes f[t_0 … t_j]
    for j in 1..n {
        for i in (j..n).rev() {
            dd[i] = (dd[i] - dd[i - 1]) / (pts[i].0 - pts[i - j].0);
        }
    }
    let t = pts[n - 1].0;
    // P = Σ dd[j]·w_j, w_0 = 1, w_j = w_{j−1}·(t − t_{j−1}); derivatives by the
    // product rule, evaluated at t
    let (mut w, mut w1, mut w2) = (1.0, 0.0, 0.0);
    let (mut d1, mut d2) = (0.0, 0.0);
    for j in 1..n {
        let x = t - pts[j - 1].0;
        w2 = w2 * x + 2.0 * w1;
        w1 = w1 * x + w;
        w *= x;
        d1 += dd[j] * w1;
        d2 += dd[j] * w2;
    }
    (d1, d2)
}

/// The flexion interpolant: a piecewise quintic through the knots that matches each
/// knot's φ, φ̇ and φ̈ (quintic Hermite), hence C² everywhere. The derivatives at a knot
/// are fixed when its sample arrives ([`FlexionKnot::new`], from earlier samples only),
/// so a new sample never changes the curve before the previous one: the physics, which
/// integrates up to the newest sample, never sees the past it integrated rewritten
/// (a spline through the samples would change its last interval with every sample and
/// make φ̈ jump there).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlexionCurve {
    knots: Vec<FlexionKnot>,
}

impl FlexionCurve {
    /// Build from knots with strictly increasing `t`.
    pub fn new(knots: Vec<FlexionKnot>) -> FlexionCurve {
        FlexionCurve { knots }
    }

    /// Number of knots.
    pub fn len(&self) -> usize {
        self.knots.len()
    }

    /// True without knots.
    pub fn is_empty(&self) -> bool {
        self.knots.is_empty()
    }

    /// φ, φ̇, φ̈ at `t`: at a knot its own values (also at the first and the last, where
    /// increments start and end exactly); held constant outside the knots (φ̇ = φ̈ = 0).
    ///
    /// On `[t₀, t₁]`, `s = (t − t₀)/h`, `h = t₁ − t₀`: `φ = Σ c_j s^j` (j = 0…5) with
    /// `c₀ = φ₀`, `c₁ = h·φ̇₀`, `c₂ = h²·φ̈₀/2` and, from the residuals
    /// `Y = φ₁ − c₀ − c₁ − c₂`, `V = h·φ̇₁ − c₁ − 2c₂`, `A = h²·φ̈₁ − 2c₂`:
    /// `c₃ = 10Y − 4V + A/2`, `c₄ = −15Y + 7V − A`, `c₅ = 6Y − 3V + A/2`.
    pub fn eval(&self, t: f64) -> FlexionState {
        let k = &self.knots;
        let n = k.len();
        let hold = |y: f64| FlexionState {
            angle: y,
            rate: 0.0,
            acceleration: 0.0,
        };
        if n == 0 {
            return FlexionState::default();
        }
        let at = |x: &FlexionKnot| FlexionState {
            angle: x.angle,
            rate: x.rate,
            acceleration: x.acceleration,
        };
        if t < k[0].t {
            return hold(k[0].angle);
        }
        if t > k[n - 1].t {
            return hold(k[n - 1].angle);
        }
        if t == k[n - 1].t {
            return at(&k[n - 1]);
        }
        let i = k.partition_point(|x| x.t <= t) - 1;
        let (a, b) = (&k[i], &k[i + 1]);
        let h = b.t - a.t;
        let c0 = a.angle;
        let c1 = h * a.rate;
        let c2 = 0.5 * h * h * a.acceleration;
        let y = b.angle - c0 - c1 - c2;
        let v = h * b.rate - c1 - 2.0 * c2;
        let acc = h * h * b.acceleration - 2.0 * c2;
        let c3 = 10.0 * y - 4.0 * v + 0.5 * acc;
        let c4 = -15.0 * y + 7.0 * v - acc;
        let c5 = 6.0 * y - 3.0 * v + 0.5 * acc;
        let s = (t - a.t) / h;
        FlexionState {
            angle: c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5)))),
            rate: (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h,
            acceleration: (2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (h * h),
        }
    }
}
