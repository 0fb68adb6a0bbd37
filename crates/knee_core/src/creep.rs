//! Creep of the polyethylene insert (paper eq. 42, Lee & Pienkowski; docs/conventions.md §6).
//!
//! ```text
//! δ_creep = [3.491e-3 + 7.996e-4·(log₁₀(N·Σ Δt_c) − 4)] · (Σ P·Δt_c / Σ Δt_c) · Γ
//! ```
//!
//! with N the cycles in service, Σ Δt_c the node's contact time per cycle **in
//! minutes**, P the contact pressure **in MPa** (so the middle factor is the mean
//! pressure while in contact), Γ the insert thickness under the node [m], δ [m]. The
//! logarithm is base 10; the paper's "acetabular cup" is the tibial insert. The units
//! are converted here, at the law's boundary: callers pass seconds and pascals.
//!
//! The bracket is the creep strain per MPa of Lee & Pienkowski's fit; it is clamped at 0
//! for total loaded times so short that the fit would give negative creep
//! (N·Σ Δt_c < 10^(4 − 3.491/0.7996) min ≈ 0.004 min).

/// Creep depth [m] after `cycles` cycles of a node that is in contact `contact_time`
/// seconds per cycle with pressure–time integral `pressure_time` [Pa·s] per cycle, on an
/// insert of thickness `thickness` [m] under the node.
pub fn lee_pienkowski(contact_time: f64, pressure_time: f64, thickness: f64, cycles: f64) -> f64 {
    if contact_time <= 0.0 || cycles <= 0.0 {
        return 0.0;
    }
    let t_min = contact_time / 60.0;
    let mean_mpa = pressure_time / contact_time * 1e-6;
    let strain_per_mpa = 3.491e-3 + 7.996e-4 * ((cycles * t_min).log10() - 4.0);
    strain_per_mpa.max(0.0) * mean_mpa * thickness
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn creep_at_chosen_values_by_hand() {
        // 0.6 s per cycle at 10 MPa, 5e6 cycles, 6 mm thick:
        // N·Σt = 5e6 · 0.01 min = 5e4 min, log10 = 4.69897
        // bracket = 3.491e-3 + 7.996e-4 · 0.69897 = 4.049894e-3
        // δ = 4.049894e-3 · 10 · 0.006 = 2.429937e-4 m
        let d = lee_pienkowski(0.6, 10e6 * 0.6, 0.006, 5e6);
        assert!((d - 2.429_936e-4).abs() < 1e-9, "{d}");
        // pressure–time integral of a varying pressure: only the mean matters
        let d2 = lee_pienkowski(0.6, (5e6 + 15e6) / 2.0 * 0.6, 0.006, 5e6);
        assert!((d2 - d).abs() < 1e-15);
    }

    #[test]
    fn no_contact_no_creep_and_never_negative() {
        assert_eq!(lee_pienkowski(0.0, 0.0, 0.006, 5e6), 0.0);
        assert_eq!(lee_pienkowski(1e-6, 10.0, 0.006, 1.0), 0.0);
        // grows with the log of the loaded time
        let a = lee_pienkowski(0.5, 5e6 * 0.5, 0.006, 1e6);
        let b = lee_pienkowski(0.5, 5e6 * 0.5, 0.006, 1e7);
        assert!(b > a && a > 0.0);
    }
}
