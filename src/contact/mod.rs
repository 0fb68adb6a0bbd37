//! Elastic-foundation (Kelvin–Voigt) contact (paper §3, §5.3; SPEC §3). Stub: filled in
//! by the contact work.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::params::{check, Section};

/// Contact parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactParams {
    /// Projected grid spacing h of the tibial nodes on the XZ plane [m]. Default 0.0004.
    pub mesh_size: f64,
    /// Kelvin–Voigt relaxation time τ [s]. Default 1e-4.
    pub relaxation_time: f64,
    /// Young's modulus E of the polyethylene [Pa]. Default 463e6.
    pub youngs_modulus: f64,
    /// Poisson's ratio ν of the polyethylene [-]. Default 0.46.
    pub poisson_ratio: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams {
            mesh_size: 0.0004,
            relaxation_time: 1e-4,
            youngs_modulus: 463e6,
            poisson_ratio: 0.46,
        }
    }
}

impl Section for ContactParams {
    fn validate(&self, p: &str) -> Result<()> {
        check::in_range(&check::key(p, "mesh_size"), self.mesh_size, 5e-5, 5e-3)?;
        check::non_negative(&check::key(p, "relaxation_time"), self.relaxation_time)?;
        check::positive(&check::key(p, "youngs_modulus"), self.youngs_modulus)?;
        check::in_range(
            &check::key(p, "poisson_ratio"),
            self.poisson_ratio,
            0.0,
            0.499,
        )
    }
}
