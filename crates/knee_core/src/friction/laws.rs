//! The friction formulas of the paper's §2 (eq. 1–14) and Table 1, one pure function each.
//!
//! These are the scalar building blocks; [`super::Friction`] composes them into a
//! velocity law × a coefficient law and applies eq. 15. Every function takes SI inputs
//! (speeds in m/s, pressures in Pa) and converts to the units its empirical law was
//! fitted in (MPa, mm/s) itself (docs/conventions.md §1).
//!
//! Notation: `s = ‖u_t‖ ≥ 0` is the sliding speed [m/s], `σ` the contact pressure [Pa]
//! (σ̂ = σ/10⁶ in MPa inside the empirical laws), μ_c the kinetic (Coulomb) and μ_s the
//! static (peak) coefficient [-].

use std::sync::LazyLock;

/// Pa → MPa.
pub const PA_PER_MPA: f64 = 1.0e6;
/// m/s → mm/s.
pub const MMPS_PER_MPS: f64 = 1.0e3;

// ---------------------------------------------------------------------------------------
// Velocity laws: the speed dependence, as a multiplier of μ_c or as μ(s) itself.
// ---------------------------------------------------------------------------------------

/// Linear saturation (eq. 4) with `k_sat = 1/v0`: the factor `min(s/v0, 1)`, so that
/// `μ(s) = μ_c·min(s/v0, 1)`.
///
/// This is also the modified-Coulomb ramp of Table 1's model A: μ = μ_c for s ≥ v0,
/// μ_c·s/v0 below. `s`, `v0` [m/s]; result in [0, 1].
#[inline]
pub fn saturation_factor(s: f64, v0: f64) -> f64 {
    (s / v0).min(1.0)
}

/// Exponential Stribeck curve (eq. 9):
/// `μ(s) = μ_c + (μ_s − μ_c)·exp(−(s/v_q)^δ_q)`.
///
/// `s`, `v_q` [m/s] (Stribeck velocity, > 0), `δ_q` [-] (shape exponent, > 0). μ(0) = μ_s,
/// μ(∞) = μ_c. Eq. 8 applies it for s > 0 only; at s = 0 the law is stiction.
#[inline]
pub fn stribeck(s: f64, mu_c: f64, mu_s: f64, v_q: f64, delta_q: f64) -> f64 {
    let r = s / v_q;
    let e = if delta_q == 2.0 {
        r * r
    } else if delta_q == 1.0 {
        r
    } else {
        r.powf(delta_q)
    };
    mu_c + (mu_s - mu_c) * (-e).exp()
}

/// Bengisu–Akay Stribeck curve (eq. 10, in the form of docs/conventions.md §4 / Table 1 model B):
///
/// ```text
/// μ(s) = −μ_s/v0²·(s − v0)² + μ_s              s < v0
/// μ(s) = μ_c + (μ_s − μ_c)·exp(−ξ·(s − v0))     s ≥ v0
/// ```
///
/// `s`, `v0` [m/s], `ξ` [s/m]. μ(0) = 0, μ(v0) = μ_s (peak, both branches), μ(∞) = μ_c;
/// continuous everywhere, its slope jumps at v0 (0 from below, −ξ(μ_s−μ_c) above).
/// Below v0 it is evaluated as μ_s·r·(2 − r), r = s/v0, which is the same polynomial.
#[inline]
pub fn bengisu_akay(s: f64, mu_c: f64, mu_s: f64, v0: f64, xi: f64) -> f64 {
    if s < v0 {
        let r = s / v0;
        mu_s * r * (2.0 - r)
    } else {
        mu_c + (mu_s - mu_c) * (-xi * (s - v0)).exp()
    }
}

/// Viscous friction magnitude (eq. 5 for `δ_v = 1`, eq. 6 otherwise):
/// `‖F‖ = k_v·s^δ_v`, directed against the sliding.
///
/// Here it is a traction: `k_v` in Pa·(s/m)^δ_v (Pa·s/m for the linear law), result in Pa.
/// It does not scale with the contact pressure (a film's shear stress).
#[inline]
pub fn viscous(s: f64, k_v: f64, delta_v: f64) -> f64 {
    if delta_v == 1.0 {
        k_v * s
    } else {
        k_v * s.powf(delta_v)
    }
}

// ---------------------------------------------------------------------------------------
// Coefficient laws: μ_c as a function of pressure (and, for C1, of the kinematics).
// ---------------------------------------------------------------------------------------

/// Wang et al.'s pressure-dependent kinetic coefficient (eq. 12, Table 1 models A2/B2):
///
/// ```text
/// μ_c(σ̂) = 0.18·σ̂^−0.33     σ̂ ≥ 0.37 MPa
/// μ_c(σ̂) = 0.25              σ̂ < 0.37 MPa
/// ```
///
/// `pressure` in Pa, converted to σ̂ in MPa here. The plateau 0.25 is the paper's cap;
/// the power law reaches 0.18·0.37^−0.33 = 0.249900 at the branch, so μ_c steps by
/// 1.0e-4 there (as the paper states it; kept, not smoothed).
#[inline(always)]
pub fn wang(pressure: f64) -> f64 {
    let s = pressure / PA_PER_MPA;
    if s >= 0.37 {
        0.18 * WANG_POW.pow(s)
    } else {
        0.25
    }
}

static WANG_POW: LazyLock<PowTable> = LazyLock::new(|| PowTable::new(-0.33));
static SAIKKO_POW: LazyLock<PowTable> = LazyLock::new(|| PowTable::new(-0.68));

/// `x^a` for one fixed exponent `a`, without libm on the hot path: the friction stage
/// raises every contact node's pressure to a power on every evaluation, and `ln` + `exp`
/// were ~8 % of the whole step's instructions.
///
/// With `x = 2^e·m`, `m ∈ [1, 2)` split as `m = c_j·(1 + y)` (`c_j` the centre of the
/// j-th of 64 equal cells, |y| < 2⁻⁷): `x^a = 2^(a·e) · c_j^a · (1 + y)^a`, the first two
/// factors from tables built once with `powf`, the last from its binomial series to y⁶
/// (truncation below 6e-15 relative for |a| < 1). Zero, subnormal, infinite, NaN and
/// very large or small `x` fall back to `powf`.
#[derive(Debug, Clone)]
pub struct PowTable {
    a: f64,
    /// 2^(a·e) for e = E_MIN … E_MIN + 127.
    by_exponent: Vec<f64>,
    /// (c_j^a, 1/c_j) for the 64 mantissa cells.
    by_cell: Vec<(f64, f64)>,
    /// Binomial coefficients C(a, k), k = 1 … 6.
    series: [f64; 6],
}

const POW_E_MIN: i64 = -64;

impl PowTable {
    /// Tables for exponent `a` (|a| ≤ 1 keeps the series' stated accuracy).
    pub fn new(a: f64) -> PowTable {
        let by_exponent = (0..128)
            .map(|k| 2f64.powf(a * (POW_E_MIN + k) as f64))
            .collect();
        let by_cell = (0..64)
            .map(|j| {
                let c = 1.0 + (j as f64 + 0.5) / 64.0;
                (c.powf(a), 1.0 / c)
            })
            .collect();
        let mut series = [0.0; 6];
        let mut c = 1.0;
        for (k, v) in series.iter_mut().enumerate() {
            c *= (a - k as f64) / (k + 1) as f64;
            *v = c;
        }
        PowTable {
            a,
            by_exponent,
            by_cell,
            series,
        }
    }

    /// `x^a`.
    #[inline]
    pub fn pow(&self, x: f64) -> f64 {
        let bits = x.to_bits();
        let biased = ((bits >> 52) & 0x7ff) as i64;
        let k = biased - 1023 - POW_E_MIN;
        if bits >> 63 != 0 || biased == 0 || !(0..128).contains(&k) {
            return x.powf(self.a);
        }
        let frac = bits & 0x000f_ffff_ffff_ffff;
        let m = f64::from_bits(frac | 0x3ff0_0000_0000_0000);
        let (ca, inv_c) = self.by_cell[(frac >> 46) as usize];
        let y = m * inv_c - 1.0;
        let [c1, c2, c3, c4, c5, c6] = self.series;
        let p = 1.0 + y * (c1 + y * (c2 + y * (c3 + y * (c4 + y * (c5 + y * c6)))));
        self.by_exponent[k as usize] * ca * p
    }
}

/// Saikko's pressure-dependent kinetic coefficient (eq. 13, Table 1 models A3/B3):
///
/// ```text
/// μ_c(σ̂) = 0.32·(σ̂/1.1)^−0.68          σ̂ ≥ 1.1 MPa  (σ_ref = 1.1 MPa)
/// μ_c(σ̂) = 0.32 − 0.0579·(σ̂ − 1.1)²     σ̂ < 1.1 MPa
/// ```
///
/// `pressure` in Pa, converted to σ̂ in MPa here. Continuous at 1.1 MPa (both 0.32);
/// μ_c(0) = 0.32 − 0.0579·1.21 = 0.249941.
#[inline(always)]
pub fn saikko(pressure: f64) -> f64 {
    let s = pressure / PA_PER_MPA;
    if s >= 1.1 {
        0.32 * SAIKKO_POW.pow(s / 1.1)
    } else {
        let d = s - 1.1;
        0.32 - 0.0579 * d * d
    }
}

/// Montes-Seguedo et al.'s empirical coefficient (eq. 14, Table 1 model C1), raw:
///
/// ```text
/// μ = 0.54·σ̂_max^−0.58·SRR^−0.1·|v̂_m|^−0.1
/// ```
///
/// with σ̂_max the maximum contact pressure of the condyle in MPa, SRR the
/// sliding-to-rolling ratio [-] and v̂_m the entrainment (mean rolling) speed in mm/s.
/// Inputs here are SI: `max_pressure` [Pa], `srr` [-], `entrainment_speed` [m/s].
/// Singular as any input → 0: [`montes_seguedo_limited`] floors them and caps μ.
#[inline]
pub fn montes_seguedo(max_pressure: f64, srr: f64, entrainment_speed: f64) -> f64 {
    let s = max_pressure / PA_PER_MPA;
    let v = entrainment_speed.abs() * MMPS_PER_MPS;
    0.54 * s.powf(-0.58) * srr.abs().powf(-0.1) * v.powf(-0.1)
}

/// [`montes_seguedo`] with its singularities removed: σ_max, |SRR| and |v_m| are floored
/// at `sigma_max_min` [Pa], `srr_min` [-] and `v_m_min` [m/s], and the result is capped at
/// `mu_max`.
#[inline]
pub fn montes_seguedo_limited(
    max_pressure: f64,
    srr: f64,
    entrainment_speed: f64,
    sigma_max_min: f64,
    srr_min: f64,
    v_m_min: f64,
    mu_max: f64,
) -> f64 {
    montes_seguedo(
        max_pressure.max(sigma_max_min),
        srr.abs().max(srr_min),
        entrainment_speed.abs().max(v_m_min),
    )
    .min(mu_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    #[test]
    fn saturation_by_hand() {
        // min(0.002/0.005, 1) = 0.4; min(0.02/0.005, 1) = 1.
        assert!(close(saturation_factor(0.002, 0.005), 0.4, 1e-12));
        assert_eq!(saturation_factor(0.02, 0.005), 1.0);
    }

    #[test]
    fn stribeck_by_hand() {
        // μ_c = 0.065, μ_s = 0.1, v_q = 0.005, δ_q = 2, s = 0.005:
        // 0.065 + 0.035·exp(−1) = 0.065 + 0.035·0.367879441 = 0.077875780.
        assert!(close(
            stribeck(0.005, 0.065, 0.1, 0.005, 2.0),
            0.077875780,
            1e-8
        ));
        // δ_q = 1, s = 0.01: 0.065 + 0.035·exp(−2) = 0.065 + 0.035·0.135335283 = 0.069736735.
        assert!(close(
            stribeck(0.01, 0.065, 0.1, 0.005, 1.0),
            0.069736735,
            1e-8
        ));
        // δ_q = 1.5, s = 0.01: (2)^1.5 = 2.828427125; exp(−2.828427125) = 0.059105747;
        // 0.065 + 0.035·0.059105747 = 0.067068701.
        assert!(close(
            stribeck(0.01, 0.065, 0.1, 0.005, 1.5),
            0.067068701,
            1e-8
        ));
        assert_eq!(stribeck(0.0, 0.065, 0.1, 0.005, 2.0), 0.1);
    }

    #[test]
    fn bengisu_akay_by_hand_and_continuous_at_v0() {
        let (mc, ms, v0, xi) = (0.065, 0.1, 0.005, 10.0);
        // s = 0.0025: −0.1/0.005²·(0.0025 − 0.005)² + 0.1 = −0.1·0.25 + 0.1 = 0.075.
        assert!(close(bengisu_akay(0.0025, mc, ms, v0, xi), 0.075, 1e-12));
        // s = 0.001: −0.1·(0.004/0.005)² + 0.1 = −0.1·0.64 + 0.1 = 0.036.
        assert!(close(bengisu_akay(0.001, mc, ms, v0, xi), 0.036, 1e-12));
        // s = 0.105: 0.065 + 0.035·exp(−10·0.1) = 0.065 + 0.035·0.367879441 = 0.077875780.
        assert!(close(
            bengisu_akay(0.105, mc, ms, v0, xi),
            0.077875780,
            1e-8
        ));
        assert_eq!(bengisu_akay(0.0, mc, ms, v0, xi), 0.0);
        // Continuity at v0: both branches give μ_s.
        let below = bengisu_akay(v0 * (1.0 - 1e-12), mc, ms, v0, xi);
        let at = bengisu_akay(v0, mc, ms, v0, xi);
        assert!(close(at, ms, 1e-15));
        assert!((below - at).abs() < 1e-12);
    }

    #[test]
    fn viscous_by_hand() {
        // 1e5 Pa·s/m × 0.02 m/s = 2000 Pa.
        assert!(close(viscous(0.02, 1e5, 1.0), 2000.0, 1e-12));
        // 1e4 × 0.04^0.5 = 1e4 × 0.2 = 2000 Pa.
        assert!(close(viscous(0.04, 1e4, 0.5), 2000.0, 1e-12));
        assert_eq!(viscous(0.0, 1e4, 0.5), 0.0);
    }

    #[test]
    fn pow_table_matches_powf() {
        // log-spaced over 40 decades and every mantissa cell, both exponents in use
        for a in [-0.33, -0.68, 0.5, -1.0] {
            let t = PowTable::new(a);
            let mut worst: f64 = 0.0;
            for i in 0..200_000 {
                let x = 10f64.powf(-20.0 + 40.0 * i as f64 / 200_000.0);
                let (f, e) = (t.pow(x), x.powf(a));
                worst = worst.max(((f - e) / e).abs());
            }
            assert!(worst < 1e-14, "a = {a}: relative error {worst:e}");
            // fallbacks agree with powf exactly
            for x in [0.0, 1e-310, 1e300, f64::INFINITY] {
                assert_eq!(t.pow(x).to_bits(), x.powf(a).to_bits(), "a = {a}, x = {x}");
            }
            assert!(t.pow(f64::NAN).is_nan());
            let (f, e) = (t.pow(-2.0), (-2.0f64).powf(a));
            assert!(f == e || (f.is_nan() && e.is_nan()), "a = {a}: {f} vs {e}");
        }
    }

    #[test]
    fn wang_by_hand_and_branch() {
        // σ = 5 MPa: ln 5 = 1.609437912; ×(−0.33) = −0.531114511; exp = 0.587949;
        // 0.18 × 0.58794925 = 0.10583087.
        assert!(close(wang(5e6), 0.10583087, 1e-6));
        // σ = 1 MPa: 0.18·1 = 0.18.
        assert!(close(wang(1e6), 0.18, 1e-12));
        assert_eq!(wang(0.0), 0.25);
        assert_eq!(wang(0.2e6), 0.25);
        // Branch at 0.37 MPa: ln 0.37 = −0.994252273; ×(−0.33) = 0.328103250;
        // exp = 1.388332; ×0.18 = 0.249900. The paper's plateau is 0.25: step 1.02e-4.
        let above = wang(0.37e6);
        let below = wang(0.37e6 * (1.0 - 1e-12));
        assert!(close(above, 0.249900, 1e-5));
        assert!((below - above).abs() < 1.1e-4, "step {}", below - above);
    }

    #[test]
    fn saikko_by_hand_and_continuous() {
        // σ = 5 MPa: 5/1.1 = 4.545454545; ln = 1.514127733; ×(−0.68) = −1.029606858;
        // exp = 0.357147; ×0.32 = 0.1142871.
        assert!(close(saikko(5e6), 0.1142871, 1e-5));
        // σ = 2.2 MPa: 0.32·2^−0.68 = 0.32·exp(−0.68·0.693147181) = 0.32·0.624165 = 0.199733.
        assert!(close(saikko(2.2e6), 0.199733, 1e-5));
        // σ = 0.5 MPa: 0.32 − 0.0579·(0.5 − 1.1)² = 0.32 − 0.0579·0.36 = 0.299156.
        assert!(close(saikko(0.5e6), 0.299156, 1e-12));
        // σ = 0: 0.32 − 0.0579·1.21 = 0.249941.
        assert!(close(saikko(0.0), 0.249941, 1e-12));
        // Continuity at 1.1 MPa.
        let below = saikko(1.1e6 * (1.0 - 1e-12));
        let at = saikko(1.1e6);
        assert!(close(at, 0.32, 1e-12));
        assert!((below - at).abs() < 1e-12);
    }

    #[test]
    fn montes_seguedo_by_hand_and_limits() {
        // σ_max = 5 MPa, SRR = 1, v_m = 10 mm/s:
        // 5^−0.58 = exp(−0.58·1.609437912) = exp(−0.933473989) = 0.393185;
        // 10^−0.1 = exp(−0.230258509) = 0.794328; 0.54·0.393185·1·0.794328 = 0.168652.
        assert!(close(montes_seguedo(5e6, 1.0, 0.01), 0.168652, 1e-5));
        // σ_max = 20 MPa, SRR = 0.5, v_m = 100 mm/s:
        // 20^−0.58 = exp(−0.58·2.995732274) = exp(−1.737524719) = 0.175958;
        // 0.5^−0.1 = exp(0.069314718) = 1.071773; 100^−0.1 = 0.630957;
        // 0.54·0.175958·1.071773·0.630957 = 0.064254.
        assert!(close(montes_seguedo(20e6, 0.5, 0.1), 0.064254, 1e-4));
        // Floors: SRR 0 → 0.1, v_m 0 → 1 mm/s, σ_max 0 → 1 MPa: 0.54·1·0.1^−0.1·1 =
        // 0.54·1.258925 = 0.679820, capped at 0.25.
        assert_eq!(
            montes_seguedo_limited(0.0, 0.0, 0.0, 1e6, 0.1, 1e-3, 0.25),
            0.25
        );
        // Floors without the cap: 0.679820.
        assert!(close(
            montes_seguedo_limited(0.0, 0.0, 0.0, 1e6, 0.1, 1e-3, 2.0),
            0.679820,
            1e-5
        ));
        // Negative SRR / v_m count by magnitude.
        assert_eq!(
            montes_seguedo(5e6, -1.0, -0.01),
            montes_seguedo(5e6, 1.0, 0.01)
        );
    }
}
