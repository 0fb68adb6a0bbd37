//! Forward dynamics of the femur (paper §5.1). Arrives with the dynamics issue; this
//! module holds the body parameters now.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::params::{check, Section};

/// Which knee is modelled; fixes which way +Z points anatomically (SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum KneeSide {
    /// Right knee. The frame is right-handed with X anterior and Y superior, so
    /// +Z = X × Y points to the subject's right: laterally. Default.
    #[default]
    Right,
    /// Left knee: +Z points medially.
    Left,
}

/// Femur body parameters (paper §5.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodyParams {
    /// Femoral mass M [kg]. Default 7.5.
    pub mass: f64,
    /// Principal moments of inertia about the femur axes x, y, z [kg·m²].
    /// Default [0.4516, 0.0213, 0.4516].
    pub inertia: [f64; 3],
    /// Knee side, `right` or `left`. Default `right`.
    pub side: KneeSide,
}

impl Default for BodyParams {
    fn default() -> Self {
        BodyParams {
            mass: 7.5,
            inertia: [0.4516, 0.0213, 0.4516],
            side: KneeSide::Right,
        }
    }
}

impl Section for BodyParams {
    fn validate(&self, p: &str) -> Result<()> {
        check::in_range(&check::key(p, "mass"), self.mass, 1e-3, 1e3)?;
        for (i, v) in self.inertia.iter().enumerate() {
            check::in_range(&format!("{}[{i}]", check::key(p, "inertia")), *v, 1e-8, 1e2)?;
        }
        let [a, b, c] = self.inertia;
        if a + b < c || b + c < a || a + c < b {
            return Err(Error::param(
                check::key(p, "inertia"),
                format!("[{a}, {b}, {c}] violates the triangle inequality of principal moments"),
            ));
        }
        Ok(())
    }
}
