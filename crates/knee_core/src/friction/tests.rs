//! Tests of the composed friction laws against hand calculations from the formulas.

use super::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1e-300)
}

fn law(model: ModelName) -> Friction {
    let p = FrictionParams {
        model,
        ..FrictionParams::default()
    };
    Friction::from_params(&p).unwrap()
}

fn ctx() -> FrictionContext {
    FrictionContext::default()
}

// Hand values used below (defaults μ_c = 0.065, μ_s = 0.1, v0 = 0.005 m/s, ξ = 10 s/m,
// χ = 0.1/0.065 = 1.538461538):
// Wang(5 MPa)   = 0.18·5^−0.33 = 0.18·exp(−0.33·1.609437912) = 0.18·0.587949 = 0.1058309
// Saikko(5 MPa) = 0.32·(5/1.1)^−0.68 = 0.32·exp(−0.68·1.514127733) = 0.32·0.357147
//               = 0.1142871
// exp(−ξ(s − v0)) at s = 0.01: exp(−10·0.005) = exp(−0.05) = 0.951229425
const WANG5: f64 = 0.1058309;
const SAIKKO5: f64 = 0.1142871;
const E05: f64 = 0.951229425;
const CHI: f64 = 0.1 / 0.065;

#[test]
fn table1_presets_at_5mpa_10mmps_by_hand() {
    let (s, p) = (0.01, 5e6);
    // C1 context: σ_max = 5 MPa, SRR = 1, v_m = 10 mm/s:
    // 0.54·5^−0.58·1^−0.1·10^−0.1 = 0.54·0.393185·0.794328 = 0.168652 (< cap 0.25);
    // s ≥ v0 so the ramp is 1.
    let c1 = law(ModelName::C1);
    let c1_ctx = c1.context(5e6, 1.0, 0.01);
    let cases = [
        // A1: s ≥ v0 → μ_c = 0.065.
        (ModelName::A1, 0.065, ctx()),
        // A2: s ≥ v0 → Wang(5 MPa).
        (ModelName::A2, WANG5, ctx()),
        // A3: Saikko(5 MPa).
        (ModelName::A3, SAIKKO5, ctx()),
        // B1: 0.065 + 0.035·0.951229425 = 0.098293030.
        (ModelName::B1, 0.065 + 0.035 * E05, ctx()),
        // B2: μ_c + (χ − 1)·μ_c·exp(−0.05) = 0.1058309·(1 + 0.538461538·0.951229425)
        //   = 0.1058309·1.512200 = 0.160037.
        (ModelName::B2, WANG5 * (1.0 + (CHI - 1.0) * E05), ctx()),
        // B3: 0.1142871·1.512200 = 0.172825.
        (ModelName::B3, SAIKKO5 * (1.0 + (CHI - 1.0) * E05), ctx()),
        (ModelName::C1, 0.168652, c1_ctx),
    ];
    for (m, want, c) in cases {
        let got = law(m).mu(s, p, &c);
        assert!(close(got, want, 2e-5), "{m}: {got} vs {want}");
    }
    // The on-demand C1 path equals the precomputed one.
    let plain = FrictionContext::new(5e6, 1.0, 0.01);
    assert_eq!(c1.mu(s, p, &plain), c1.mu(s, p, &c1_ctx));
}

#[test]
fn ramps_and_stribeck_below_v0_by_hand() {
    let p = 5e6;
    // A1 at s = 2.5 mm/s: 0.065·0.0025/0.005 = 0.0325.
    assert!(close(
        law(ModelName::A1).mu(0.0025, p, &ctx()),
        0.0325,
        1e-12
    ));
    // A2 at 1 mm/s: Wang(5)·0.2 = 0.02116618.
    assert!(close(
        law(ModelName::A2).mu(0.001, p, &ctx()),
        WANG5 * 0.2,
        1e-6
    ));
    // B1 at 2.5 mm/s: −0.1/0.005²·(0.0025−0.005)² + 0.1 = −0.025 + 0.1 = 0.075.
    assert!(close(
        law(ModelName::B1).mu(0.0025, p, &ctx()),
        0.075,
        1e-12
    ));
    // B2 at 2.5 mm/s: μ_s = χ·Wang(5) = 0.162817; ×(1 − 0.25) = 0.122113.
    assert!(close(
        law(ModelName::B2).mu(0.0025, p, &ctx()),
        CHI * WANG5 * 0.75,
        1e-6
    ));
    // C1 at 2.5 mm/s (ctx as above): 0.168652·0.5 = 0.084326.
    let c1 = law(ModelName::C1);
    let c = c1.context(5e6, 1.0, 0.01);
    assert!(close(c1.mu(0.0025, p, &c), 0.084326, 2e-5));
    // tanh at 2.5 mm/s: 0.065·tanh(0.5) = 0.065·0.462117157 = 0.030037615.
    assert!(close(
        law(ModelName::Tanh).mu(0.0025, p, &ctx()),
        0.030037615,
        1e-8
    ));
    // Stribeck (v_q = 0.005, δ_q = 2) at 5 mm/s: 0.065 + 0.035·exp(−1) = 0.077875780.
    assert!(close(
        law(ModelName::Stribeck).mu(0.005, p, &ctx()),
        0.077875780,
        1e-8
    ));
}

#[test]
fn viscous_laws_by_hand() {
    let (s, p) = (0.02, 5e6);
    let u = Vector3::new(s, 0.0, 0.0);
    // Viscous: ‖t‖ = k_v·s = 1e5·0.02 = 2000 Pa; μ = 2000/5e6 = 4e-4.
    let v = law(ModelName::Viscous);
    assert!(close(v.traction(&u, p, &ctx()).x, -2000.0, 1e-12));
    assert!(close(v.mu(s, p, &ctx()), 4e-4, 1e-12));
    // Coulomb + viscous: 0.065·5e6 + 2000 = 325000 + 2000 = 327000 Pa.
    let cv = law(ModelName::CoulombViscous);
    assert!(close(cv.traction(&u, p, &ctx()).x, -327000.0, 1e-12));
    // Nonlinear viscous, δ_v = 0.5, k_v = 1e4: 1e4·sqrt(0.04) = 2000 Pa at s = 0.04.
    let nl = Friction::from_params(&FrictionParams {
        model: ModelName::NonlinearViscous,
        k_v: 1e4,
        delta_v: 0.5,
        ..FrictionParams::default()
    })
    .unwrap();
    let u4 = Vector3::new(0.0, 0.0, -0.04);
    assert!(close(nl.traction(&u4, p, &ctx()).z, 2000.0, 1e-12));
}

#[test]
fn continuity_at_every_branch_boundary() {
    let below = |x: f64| x * (1.0 - 1e-12);
    let c = ctx();
    // Model A's ramp at v0 (A1, A2, A3).
    for m in [ModelName::A1, ModelName::A2, ModelName::A3, ModelName::C1] {
        let f = law(m);
        let c = f.context(5e6, 1.0, 0.05);
        let (a, b) = (f.mu(below(0.005), 5e6, &c), f.mu(0.005, 5e6, &c));
        assert!((a - b).abs() < 1e-12, "{m}: {a} vs {b}");
    }
    // Bengisu–Akay at v0 (B1, B2, B3): both sides give μ_s.
    for m in [ModelName::B1, ModelName::B2, ModelName::B3] {
        let f = law(m);
        let (a, b) = (f.mu(below(0.005), 5e6, &c), f.mu(0.005, 5e6, &c));
        assert!((a - b).abs() < 1e-12, "{m}: {a} vs {b}");
    }
    // Wang at 0.37 MPa (A2, B2): the paper's plateau 0.25 vs 0.18·0.37^−0.33 = 0.249900,
    // a documented step of 1.0e-4 in μ_c (×1.512 for B2 at 10 mm/s).
    for (m, tol) in [(ModelName::A2, 1.1e-4), (ModelName::B2, 1.7e-4)] {
        let f = law(m);
        let (a, b) = (f.mu(0.01, below(0.37e6), &c), f.mu(0.01, 0.37e6, &c));
        assert!((a - b).abs() < tol, "{m}: {a} vs {b}");
    }
    // Saikko at 1.1 MPa (A3, B3): both branches give 0.32.
    for m in [ModelName::A3, ModelName::B3] {
        let f = law(m);
        let (a, b) = (f.mu(0.01, below(1.1e6), &c), f.mu(0.01, 1.1e6, &c));
        assert!((a - b).abs() < 1e-9, "{m}: {a} vs {b}");
    }
    // C1 cap: continuous where the cap takes over (σ_max where raw μ = 0.25).
    let f = law(ModelName::C1);
    // 0.54·σ̂^−0.58·10^−0.1 = 0.25 → σ̂ = (0.25/(0.54·0.794328))^(−1/0.58).
    let s_cap = (0.25_f64 / (0.54 * 0.794328)).powf(-1.0 / 0.58) * 1e6;
    let a = f.mu(0.01, 1e6, &f.context(below(s_cap), 1.0, 0.01));
    let b = f.mu(0.01, 1e6, &f.context(s_cap * (1.0 + 1e-9), 1.0, 0.01));
    assert!((a - b).abs() < 1e-6, "C1 cap: {a} vs {b}");
}

#[test]
fn traction_opposes_sliding_with_magnitude_mu_sigma() {
    let dirs = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(-0.3, 0.2, 0.9),
        Vector3::new(0.0, -1.0, 0.5),
    ];
    for m in ModelName::ALL {
        if m == ModelName::None {
            continue;
        }
        let f = law(m);
        let c = f.context(8e6, 0.7, 0.03);
        for d in dirs {
            for s in [1e-5, 0.003, 0.02, 0.3] {
                let u = d.normalize() * s;
                let t = f.traction(&u, 8e6, &c);
                let mag = f.mu(s, 8e6, &c) * 8e6;
                assert!(t.dot(&u) < 0.0, "{m} s={s}: t·u = {}", t.dot(&u));
                assert!(
                    t.cross(&u).norm() <= 1e-12 * t.norm() * s,
                    "{m}: not parallel"
                );
                assert!(
                    close(t.norm(), mag, 1e-12),
                    "{m}: |t| {} vs μσ {mag}",
                    t.norm()
                );
            }
        }
    }
    // Frictionless.
    let t = law(ModelName::None).traction(&Vector3::new(0.1, 0.0, 0.0), 8e6, &ctx());
    assert_eq!(t, Vector3::zeros());
}

#[test]
fn zero_sliding_gives_zero_for_smoothed_laws() {
    let zero = Vector3::zeros();
    for m in [
        ModelName::A1,
        ModelName::A2,
        ModelName::A3,
        ModelName::B1,
        ModelName::B2,
        ModelName::B3,
        ModelName::C1,
        ModelName::Tanh,
        ModelName::LinearSaturation,
        ModelName::BengisuAkay,
        ModelName::Viscous,
        ModelName::NonlinearViscous,
        ModelName::Karnopp,
        ModelName::Wang,
        ModelName::Saikko,
        ModelName::MontesSeguedo,
    ] {
        let f = law(m);
        let c = f.context(5e6, 1.0, 0.01);
        assert_eq!(f.traction(&zero, 5e6, &c), zero, "{m}");
        assert_eq!(f.mu(0.0, 5e6, &c), 0.0, "{m}");
        // ... and tends to zero continuously: |t| ≤ 10 Pa at s = 1e-9 m/s (Karnopp: 0.1·1e-5·5e6 = 5 Pa).
        let t = f.traction(&Vector3::new(1e-9, 0.0, 0.0), 5e6, &c);
        assert!(t.norm() <= 10.0, "{m}: {}", t.norm());
    }
    // No contact, no friction.
    let t = law(ModelName::B2).traction(&Vector3::new(0.1, 0.0, 0.0), 0.0, &ctx());
    assert_eq!(t, zero);
}

#[test]
fn sticking_laws_balance_the_external_traction() {
    let p = 5e6;
    let zero = Vector3::zeros();
    // Coulomb at s = 0: limit 0.065·5e6 = 325000 Pa.
    let f = law(ModelName::Coulomb);
    let small = Vector3::new(1e5, 0.0, 0.0);
    let big = Vector3::new(0.0, 3e5, 4e5); // |t_e| = 5e5 Pa
    assert_eq!(
        f.traction(&zero, p, &ctx().with_external_traction(small)),
        -small
    );
    let t = f.traction(&zero, p, &ctx().with_external_traction(big));
    assert!(close(t.norm(), 325000.0, 1e-12));
    assert!(t.dot(&big) < 0.0);
    // Unknown external traction: zero.
    assert_eq!(f.traction(&zero, p, &ctx()), zero);
    // Coulomb with stiction: limit μ_s·σ = 0.1·5e6 = 5e5 → −t_e exactly for |t_e| = 5e5.
    let t = law(ModelName::CoulombStiction).traction(&zero, p, &ctx().with_external_traction(big));
    assert!((t + big).norm() < 1e-6);
    // μ reported: ‖t‖/σ = 1e5/5e6 = 0.02.
    assert!(close(
        f.mu(0.0, p, &ctx().with_external_traction(small)),
        0.02,
        1e-12
    ));
    // Stribeck at s = 0 sticks up to μ_s.
    let t = law(ModelName::Stribeck).traction(&zero, p, &ctx().with_external_traction(big * 2.0));
    assert!(close(t.norm(), 5e5, 1e-12));
}

#[test]
fn karnopp_dead_band() {
    let p = 5e6;
    let f = law(ModelName::Karnopp);
    // Inside the band (v_d = 1e-4 m/s), t_e known: stick, t = −t_e.
    let u = Vector3::new(5e-5, 0.0, 0.0);
    let te = Vector3::new(0.0, 0.0, 2e5);
    assert_eq!(f.traction(&u, p, &ctx().with_external_traction(te)), -te);
    // ... bounded by μ_s·σ = 5e5 Pa.
    let t = f.traction(&u, p, &ctx().with_external_traction(te * 10.0));
    assert!(close(t.norm(), 5e5, 1e-12));
    // t_e unknown: ramp μ_s·s/v_d = 0.1·0.5 = 0.05.
    assert!(close(f.mu(5e-5, p, &ctx()), 0.05, 1e-12));
    // Outside: Coulomb μ_c = 0.065, also with t_e known.
    assert_eq!(f.mu(1e-4, p, &ctx()), 0.065);
    let t = f.traction(
        &Vector3::new(0.01, 0.0, 0.0),
        p,
        &ctx().with_external_traction(te),
    );
    assert!(close(t.x, -0.065 * p, 1e-12));
}

#[test]
fn c1_floors_and_cap() {
    let f = law(ModelName::C1);
    // Floors: σ_max 0 → 1 MPa, SRR 0 → 0.1, v_m 0 → 1 mm/s: 0.54·10^0.1 = 0.679820 → cap 0.25.
    assert_eq!(f.mu(0.01, 1e6, &f.context(0.0, 0.0, 0.0)), 0.25);
    // Raising the cap shows the floored value.
    let g = Friction::from_params(&FrictionParams {
        model: ModelName::C1,
        c1: C1Params {
            mu_max: 1.0,
            ..C1Params::default()
        },
        ..FrictionParams::default()
    })
    .unwrap();
    assert!(close(
        g.mu(0.01, 1e6, &g.context(0.0, 0.0, 0.0)),
        0.679820,
        1e-5
    ));
    // The node's own pressure does not enter C1 (σ_max does).
    let c = f.context(5e6, 1.0, 0.01);
    assert_eq!(f.mu(0.01, 1e6, &c), f.mu(0.01, 9e6, &c));
}

#[test]
fn coefficient_law_override_composes() {
    // Coulomb × Wang at 5 MPa: μ = Wang(5) for any s > 0.
    let f = Friction::from_params(&FrictionParams {
        model: ModelName::Coulomb,
        coefficient_law: CoefficientName::Wang,
        ..FrictionParams::default()
    })
    .unwrap();
    assert_eq!(f.velocity_law(), VelocityLaw::Coulomb);
    assert_eq!(f.coefficient_law(), CoefficientLaw::Wang);
    assert!(close(f.mu(1e-6, 5e6, &ctx()), WANG5, 1e-6));
    // Bare names.
    assert_eq!(ModelName::Wang.laws(), ModelName::A2.laws());
    assert_eq!(ModelName::Saikko.laws(), ModelName::A3.laws());
    assert_eq!(ModelName::MontesSeguedo.laws(), ModelName::C1.laws());
    assert_eq!(ModelName::LinearSaturation.laws(), ModelName::A1.laws());
    assert_eq!(ModelName::BengisuAkay.laws(), ModelName::B1.laws());
}

#[test]
fn nan_propagates() {
    let f = law(ModelName::B2);
    let t = f.traction(&Vector3::new(f64::NAN, 0.0, 0.0), 5e6, &ctx());
    assert!(t.x.is_nan());
    let t = f.traction(&Vector3::new(0.01, 0.0, 0.0), f64::NAN, &ctx());
    assert!(t.x.is_nan());
}

/// Integrate ż = f(z) with classical RK4 at constant u_t and σ.
fn integrate_bristle(f: &Friction, u: Vector3<f64>, p: f64, dt: f64, steps: usize) -> Vector3<f64> {
    let c = ctx();
    let mut z = Vector3::zeros();
    for _ in 0..steps {
        let k1 = f.bristle_rate(&z, &u, p, &c);
        let k2 = f.bristle_rate(&(z + k1 * (dt / 2.0)), &u, p, &c);
        let k3 = f.bristle_rate(&(z + k2 * (dt / 2.0)), &u, p, &c);
        let k4 = f.bristle_rate(&(z + k3 * dt), &u, p, &c);
        z += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
    }
    z
}

#[test]
fn lugre_steady_state_is_its_stribeck_curve() {
    let p = 5e6;
    for sigma2 in [0.0, 3e4] {
        let f = Friction::from_params(&FrictionParams {
            model: ModelName::LuGre,
            lugre: LuGreParams {
                sigma2,
                ..LuGreParams::default()
            },
            ..FrictionParams::default()
        })
        .unwrap();
        for (s, dir) in [
            (0.002, Vector3::new(1.0, 0.0, 0.0)),
            (0.005, Vector3::new(0.6, 0.0, -0.8)),
            (0.05, Vector3::new(0.0, 1.0, 0.0)),
        ] {
            let u = dir * s;
            // Stribeck curve (eq. 9) by hand: g = 0.065 + 0.035·exp(−(s/0.005)²).
            let g = 0.065 + 0.035 * (-(s / 0.005_f64).powi(2)).exp();
            let want = -dir * (g * p) - u * sigma2;
            // Closed-form steady state z = g·û/σ0 has ż = 0 …
            let zss = dir * (g / 1e4);
            let (zdot, t) = f.bristle(&zss, &u, p, &ctx());
            assert!(zdot.norm() < 1e-12 * s, "ż = {zdot}");
            assert!((t - want).norm() < 1e-9 * want.norm(), "{t} vs {want}");
            // … and the ODE reaches it from rest: time constant g/(σ0·s) ≤ 5 ms; integrate
            // 20 of them.
            let tau = g / (1e4 * s);
            let n = 4000;
            let z = integrate_bristle(&f, u, p, 20.0 * tau / n as f64, n);
            assert!((z - zss).norm() < 1e-6 * zss.norm(), "{z} vs {zss}");
            // The steady-state `traction` and `mu` agree with the curve.
            assert!((f.traction(&u, p, &ctx()) - want).norm() < 1e-9 * want.norm());
            assert!(close(f.mu(s, p, &ctx()), g + sigma2 * s / p, 1e-12));
        }
    }
}

#[test]
fn dahl_steady_state_is_coulomb() {
    let p = 2e6;
    let f = law(ModelName::Dahl);
    let dir = Vector3::new(0.0, -0.6, 0.8);
    for s in [0.001, 0.02] {
        let u = dir * s;
        // Closed form: z = μ_c·û/σ0 = 0.065/1e4·û; t = −μ_c·σ·û = −130000·û Pa.
        let zss = dir * (0.065 / 1e4);
        let (zdot, t) = f.bristle(&zss, &u, p, &ctx());
        assert!(zdot.norm() < 1e-12 * s);
        assert!((t + dir * 130000.0).norm() < 1e-6);
        // Time constant μ_c/(σ0·s).
        let tau = 0.065 / (1e4 * s);
        let z = integrate_bristle(&f, u, p, 20.0 * tau / 4000.0, 4000);
        assert!((z - zss).norm() < 1e-6 * zss.norm());
    }
    // Bristle state matters: before reaching steady state the traction is below Coulomb.
    let u = Vector3::new(0.01, 0.0, 0.0);
    let z = integrate_bristle(&f, u, p, 1e-6, 100); // 0.1 ms, τ = 0.65 ms
    let (_, t) = f.bristle(&z, &u, p, &ctx());
    assert!(t.norm() < 0.065 * p && t.x < 0.0);
    // Out of contact: nothing.
    let (zd, t) = f.bristle(&z, &u, 0.0, &ctx());
    assert_eq!((zd, t), (Vector3::zeros(), Vector3::zeros()));
}

#[test]
fn static_laws_through_the_bristle_api() {
    let f = law(ModelName::B2);
    let u = Vector3::new(0.0, 0.0, 0.02);
    let (zd, t) = f.bristle(&Vector3::new(1.0, 2.0, 3.0), &u, 5e6, &ctx());
    assert_eq!(zd, Vector3::zeros());
    assert_eq!(t, f.traction(&u, 5e6, &ctx()));
}

#[test]
fn defaults_are_the_papers() {
    let d = FrictionParams::default();
    assert_eq!(
        (d.model, d.mu_c, d.mu_s, d.v0, d.xi),
        (ModelName::B2, 0.065, 0.1, 0.005, 10.0)
    );
    assert!(close(d.chi, 1.5384615, 1e-7));
}

#[test]
fn batched_tractions_equal_the_per_node_ones_bit_for_bit() {
    // every model, over speeds on both sides of v0 (and zero), pressures across the
    // coefficient laws' branches (and σ ≤ 0), directions in 3D; with and without a
    // known external traction (the sticking laws' branch)
    let mut nodes = Vec::new();
    for (k, s) in [0.0, 1e-9, 1e-4, 0.002, 0.005, 0.0071, 0.05, 0.3]
        .iter()
        .enumerate()
    {
        for p in [-1.0, 0.0, 1e5, 0.37e6, 1.1e6, 5e6, 3e7] {
            let a = 0.7 * k as f64 + p * 1e-7;
            let dir = Vector3::new(a.cos(), 0.3 * a.sin(), a.sin()).normalize();
            nodes.push((dir * *s, p, Vector3::zeros()));
        }
    }
    let t_e = Vector3::new(3e5, -1e5, 2e5);
    let c1_ctx = law(ModelName::C1).context(5e6, 1.0, 0.01);
    let mut work = TractionWork::default();
    let mut compared = 0;
    for m in ModelName::ALL {
        let f = law(m);
        if f.is_dynamic() {
            continue;
        }
        let base = if m == ModelName::C1 { c1_ctx } else { ctx() };
        for c in [base, base.with_external_traction(t_e)] {
            f.tractions(&mut nodes, |n| (n.0, n.1), |n, t| n.2 = t, &c, &mut work);
            for n in &nodes {
                let want = f.traction(&n.0, n.1, &c);
                for k in 0..3 {
                    assert_eq!(n.2[k].to_bits(), want[k].to_bits(), "{m}: {n:?}");
                }
                compared += 1;
            }
        }
    }
    assert!(compared > 1000, "{compared}");
}
