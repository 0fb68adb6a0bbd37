//! Adaptive Runge–Kutta–Fehlberg 4(5) (paper §5.1; SPEC §2). Stub: filled in by the
//! integrator work.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::params::{check, Section};

/// Integrator parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntegratorParams {
    /// Error tolerance [-] on the scaled local error. Default 5e-6.
    pub tolerance: f64,
    /// Minimum step [s]. Default 5e-5.
    pub min_step: f64,
    /// Maximum step [s]. Default 1e-3.
    pub max_step: f64,
}

impl Default for IntegratorParams {
    fn default() -> Self {
        IntegratorParams {
            tolerance: 5e-6,
            min_step: 5e-5,
            max_step: 1e-3,
        }
    }
}

impl Section for IntegratorParams {
    fn validate(&self, p: &str) -> Result<()> {
        check::in_range(&check::key(p, "tolerance"), self.tolerance, 1e-14, 1.0)?;
        check::positive(&check::key(p, "min_step"), self.min_step)?;
        check::positive(&check::key(p, "max_step"), self.max_step)
    }
}
