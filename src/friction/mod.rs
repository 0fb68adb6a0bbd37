//! Friction laws (paper §2, Table 1; SPEC §4). Stub: filled in by the friction work.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::params::{check, Section};

/// Name of the friction law used by the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ModelName {
    /// Modified Coulomb, constant μ_c.
    A1,
    /// Stribeck (Bengisu–Akay) with Wang's pressure-dependent μ_c.
    #[default]
    B2,
    /// Frictionless.
    #[serde(rename = "none")]
    None,
}

/// Friction parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrictionParams {
    /// Friction law. Default `B2`.
    pub model: ModelName,
    /// Kinetic (Coulomb) coefficient μ_c [-]. Default 0.065.
    pub mu_c: f64,
    /// Static (peak) coefficient μ_s [-]. Default 0.1.
    pub mu_s: f64,
    /// Velocity scale v₀ [m/s]. Default 0.005.
    pub v0: f64,
    /// Stribeck decay ξ [s/m]. Default 10.
    pub xi: f64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        FrictionParams {
            model: ModelName::B2,
            mu_c: 0.065,
            mu_s: 0.1,
            v0: 0.005,
            xi: 10.0,
        }
    }
}

impl Section for FrictionParams {
    fn validate(&self, p: &str) -> Result<()> {
        check::in_range(&check::key(p, "mu_c"), self.mu_c, 0.0, 2.0)?;
        check::in_range(&check::key(p, "mu_s"), self.mu_s, 0.0, 2.0)?;
        check::positive(&check::key(p, "v0"), self.v0)?;
        check::non_negative(&check::key(p, "xi"), self.xi)
    }
}
