//! Implant geometry: the built-in parametric implant and STL import (paper §5.3).
//! Stub: filled in by the geometry work.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::params::Section;

/// Geometry parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct GeometryParams {
    /// Femoral component STL; empty = the built-in implant. Default "".
    pub femur_stl: String,
    /// Tibial insert STL; empty = the built-in implant. Default "".
    pub insert_stl: String,
}

impl Section for GeometryParams {
    fn validate(&self, _p: &str) -> Result<()> {
        Ok(())
    }
}
