//! Gait input: the built-in level-walking profile, CSV / OpenSim readers and C²
//! interpolation of flexion (SPEC §2). Stub: filled in by the gait work.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::params::{check, Section};

/// Gait parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitParams {
    /// Body weight of the subject of the built-in profile [kg]. Default 75.
    pub body_weight: f64,
    /// Duration of one gait cycle of the built-in profile [s]. Default 1.1.
    pub cycle_duration: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        GaitParams {
            body_weight: 75.0,
            cycle_duration: 1.1,
        }
    }
}

impl Section for GaitParams {
    fn validate(&self, p: &str) -> Result<()> {
        check::in_range(&check::key(p, "body_weight"), self.body_weight, 10.0, 300.0)?;
        check::in_range(
            &check::key(p, "cycle_duration"),
            self.cycle_duration,
            0.3,
            10.0,
        )
    }
}
