//! Ligaments as Blankevoort (1991) bundles (paper §5.2, eq. 32–35).
//!
//! Each strand is a nonlinear spring with a toe region:
//!
//! ```text
//!          ⎧ 0                    ε < 0            (slack)
//! f(ε) =   ⎨ k·ε² / (4·ε₁)        0 ≤ ε ≤ 2·ε₁     (toe)              (eq. 32)
//!          ⎩ k·(ε − ε₁)           ε > 2·ε₁         (linear)
//! ```
//!
//! with `k` the strand stiffness [N per unit strain] and ε₁ = 0.03 (so the toe ends at
//! the transition strain 2ε₁ = 0.06, OpenSim's `transition_strain`). The curve and its
//! slope are continuous at ε = 0 and ε = 2ε₁ (C¹).
//!
//! Slack length from a reference length `l_r` measured at full extension and the
//! reference strain ε_r there: `l₀ = l_r / (ε_r + 1)` (eq. 33); strain from the current
//! length `l`: `ε = (l − l₀)/l₀` (eq. 34). Lengths in m, forces in N.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::params::{check, Section};

/// Blankevoort strand force [N] at strain `eps` for stiffness `k` [N/strain] and toe
/// parameter `eps1` (eq. 32).
pub fn blankevoort_force(eps: f64, k: f64, eps1: f64) -> f64 {
    if eps <= 0.0 {
        0.0
    } else if eps <= 2.0 * eps1 {
        k * eps * eps / (4.0 * eps1)
    } else {
        k * (eps - eps1)
    }
}

/// d f / d ε [N/strain] of [`blankevoort_force`]: 0, k·ε/(2ε₁), k on the three branches.
pub fn blankevoort_stiffness(eps: f64, k: f64, eps1: f64) -> f64 {
    if eps <= 0.0 {
        0.0
    } else if eps <= 2.0 * eps1 {
        k * eps / (2.0 * eps1)
    } else {
        k
    }
}

/// Slack length `l₀ = l_r/(ε_r + 1)` [m] from the reference length `l_ref` [m] and the
/// reference strain `eps_ref` [-] (eq. 33).
pub fn slack_length(l_ref: f64, eps_ref: f64) -> f64 {
    l_ref / (eps_ref + 1.0)
}

/// Strain `ε = (l − l₀)/l₀` [-] of a strand of length `l` and slack length `l0` (eq. 34).
pub fn strain(l: f64, l0: f64) -> f64 {
    (l - l0) / l0
}

/// Ligament parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LigamentParams {
    /// Include the ligament forces in the equations of motion. Default true.
    pub enabled: bool,
    /// Toe-region strain parameter ε₁ of eq. 32 [-] (toe ends at 2ε₁). Default 0.03.
    pub epsilon1: f64,
}

impl Default for LigamentParams {
    fn default() -> Self {
        LigamentParams {
            enabled: true,
            epsilon1: 0.03,
        }
    }
}

impl Section for LigamentParams {
    fn validate(&self, p: &str) -> Result<()> {
        check::in_range(&check::key(p, "epsilon1"), self.epsilon1, 1e-4, 0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: f64 = 2000.0;
    const E1: f64 = 0.03;

    #[test]
    fn values_on_each_branch_by_hand() {
        assert_eq!(blankevoort_force(-0.01, K, E1), 0.0);
        // toe: 2000·0.02²/(4·0.03) = 2000·0.0004/0.12 = 6.6667 N
        assert!((blankevoort_force(0.02, K, E1) - 6.666_666_666_7).abs() < 1e-9);
        // linear: 2000·(0.1 − 0.03) = 140 N
        assert!((blankevoort_force(0.1, K, E1) - 140.0).abs() < 1e-12);
    }

    #[test]
    fn c1_at_the_branch_boundaries() {
        let h = 1e-9;
        for b in [0.0, 2.0 * E1] {
            let below = blankevoort_force(b - h, K, E1);
            let above = blankevoort_force(b + h, K, E1);
            assert!((above - below).abs() < 1e-5, "value jump at {b}");
            let s_below = blankevoort_stiffness(b - h, K, E1);
            let s_above = blankevoort_stiffness(b + h, K, E1);
            assert!((s_above - s_below).abs() < 1e-3, "slope jump at {b}");
        }
        // at 2ε₁ both formulas give k·ε₁
        assert!((blankevoort_force(2.0 * E1, K, E1) - K * E1).abs() < 1e-12);
        assert!((blankevoort_stiffness(2.0 * E1 + 1e-12, K, E1) - K).abs() < 1e-9);
    }

    #[test]
    fn stiffness_is_the_derivative_of_force() {
        for eps in [0.005, 0.03, 0.059, 0.08, 0.2] {
            let h = 1e-7;
            let fd =
                (blankevoort_force(eps + h, K, E1) - blankevoort_force(eps - h, K, E1)) / (2.0 * h);
            assert!((fd - blankevoort_stiffness(eps, K, E1)).abs() < 1e-3);
        }
    }

    #[test]
    fn zero_force_below_slack_length() {
        let l0 = slack_length(0.105, 0.05);
        assert!((l0 - 0.1).abs() < 1e-15);
        assert!(strain(0.099, l0) < 0.0);
        assert_eq!(blankevoort_force(strain(0.099, l0), K, E1), 0.0);
        // at the reference length the strain is the reference strain
        assert!((strain(0.105, l0) - 0.05).abs() < 1e-12);
    }
}
