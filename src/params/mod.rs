//! Parameters: one tree of serde structs, one `Default`, validated once.
//!
//! Every physical module owns the struct of its own section (`friction::FrictionParams`,
//! `contact::ContactParams`, …); [`Params`] gathers them under the names a ROS user sees:
//! `friction.model`, `contact.mesh_size`, `integrator.tolerance`, … All values are SI
//! (m, s, kg, N, Pa, rad, Hz) unless the name says otherwise; each field's doc gives its
//! unit and default.
//!
//! Parameters are read the ROS 2 way (see [`ros`]): a params YAML file
//!
//! ```yaml
//! knee_sim:
//!   ros__parameters:
//!     friction:
//!       model: B2
//!     contact.mesh_size: 0.0004   # dotted keys work too
//! ```
//!
//! then `-p NAME:=VALUE` overrides, exactly as `--ros-args` spells them. Unknown keys,
//! wrong types and out-of-range values give an [`Error::Param`] naming the key and
//! what is allowed.

pub mod ros;

use serde::{Deserialize, Serialize};

use crate::contact::ContactParams;
use crate::dynamics::BodyParams;
use crate::error::{Error, Result};
use crate::friction::FrictionParams;
use crate::gait::GaitParams;
use crate::geometry::GeometryParams;
use crate::integrator::IntegratorParams;
use crate::ligament::LigamentParams;
use crate::record::RecordParams;
use crate::wear::WearParams;

/// A section of the parameter tree: deserialisable, with a default, and able to check
/// its own ranges. `prefix` is the section's dotted name (`"friction"`), used to name
/// keys in errors.
pub trait Section {
    /// Check every value's range; the error names the full key and the allowed range.
    fn validate(&self, prefix: &str) -> Result<()>;
}

/// What the real-time node does when the physics cannot keep up with the clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OverrunPolicy {
    /// Keep the mesh, fall behind the clock, and report the lag in `/diagnostics`.
    #[default]
    FallBehind,
    /// Switch to the next coarser contact mesh (0.2 → 0.4 → 0.6 mm) and report it.
    Coarsen,
}

/// The whole parameter tree of `knee_sim` (node and offline commands alike).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Follow `/clock` (`rosgraph_msgs/msg/Clock`) instead of the wall clock. Default false.
    pub use_sim_time: bool,
    /// Rate of `/knee/femur_pose`, `/knee/femur_twist` and `/tf` [Hz]. Default 200.
    pub publish_rate: f64,
    /// Rate of `/knee/contact_pressure`, `/knee/contact` and `/knee/friction` [Hz]. Default 50.
    pub pressure_rate: f64,
    /// Age of the newest input after which the node reports WARN and holds it [s]. Default 0.5.
    pub input_timeout: f64,
    /// Restrict DDS to the loopback interface. Default true.
    pub localhost_only: bool,
    /// What the node does when the physics falls behind the clock. Default `fall_behind`.
    pub overrun_policy: OverrunPolicy,
    /// Femur mass, inertia and knee side.
    pub body: BodyParams,
    /// Friction law and its coefficients.
    pub friction: FrictionParams,
    /// Elastic-foundation contact.
    pub contact: ContactParams,
    /// Implant geometry (built-in parametric implant or STL files).
    pub geometry: GeometryParams,
    /// Ligament bundles.
    pub ligaments: LigamentParams,
    /// Adaptive RKF45 integrator.
    pub integrator: IntegratorParams,
    /// Built-in gait profile and gait input handling.
    pub gait: GaitParams,
    /// Wear and creep.
    pub wear: WearParams,
    /// MCAP recording (chunking, compression, queue).
    pub record: RecordParams,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            use_sim_time: false,
            publish_rate: 200.0,
            pressure_rate: 50.0,
            input_timeout: 0.5,
            localhost_only: true,
            overrun_policy: OverrunPolicy::default(),
            body: BodyParams::default(),
            friction: FrictionParams::default(),
            contact: ContactParams::default(),
            geometry: GeometryParams::default(),
            ligaments: LigamentParams::default(),
            integrator: IntegratorParams::default(),
            gait: GaitParams::default(),
            wear: WearParams::default(),
            record: RecordParams::default(),
        }
    }
}

impl Params {
    /// Check every section. Called by the loader; call it yourself after building a
    /// `Params` by hand.
    pub fn validate(&self) -> Result<()> {
        check::in_range("publish_rate", self.publish_rate, 0.1, 10_000.0)?;
        check::in_range("pressure_rate", self.pressure_rate, 0.1, 10_000.0)?;
        check::in_range("input_timeout", self.input_timeout, 1e-3, 3600.0)?;
        self.body.validate("body")?;
        self.friction.validate("friction")?;
        self.contact.validate("contact")?;
        self.geometry.validate("geometry")?;
        self.ligaments.validate("ligaments")?;
        self.integrator.validate("integrator")?;
        self.gait.validate("gait")?;
        self.wear.validate("wear")?;
        self.record.validate("record")?;
        Ok(())
    }

    /// Every parameter as a flat, sorted list of (dotted name, value), as ROS parameter
    /// services list them.
    pub fn to_flat(&self) -> Vec<(String, serde_yaml_ng::Value)> {
        ros::flatten_value(&serde_yaml_ng::to_value(self).expect("params serialise"))
            .into_iter()
            .collect()
    }

    /// A copy with one parameter changed (`name` dotted, `value` as YAML text would give
    /// it), fully re-validated. This is the path of `-p` overrides and of run-time
    /// parameter changes.
    pub fn with(&self, name: &str, value: serde_yaml_ng::Value) -> Result<Params> {
        ros::apply(self, vec![(name.to_string(), value, "set".to_string())])
    }
}

/// Range checks shared by every section's `validate`. Messages say what is allowed.
pub mod check {
    use super::*;

    fn finite(key: &str, v: f64) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Error::param(
                key,
                format!("must be a finite number, got {v}"),
            ))
        }
    }

    /// `lo ≤ v ≤ hi`.
    pub fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
        finite(key, v)?;
        if v < lo || v > hi {
            return Err(Error::param(
                key,
                format!("{v} is out of range; allowed: {lo} to {hi}"),
            ));
        }
        Ok(())
    }

    /// `v > 0` (and finite).
    pub fn positive(key: &str, v: f64) -> Result<()> {
        finite(key, v)?;
        if v <= 0.0 {
            return Err(Error::param(
                key,
                format!("{v} is out of range; allowed: greater than 0"),
            ));
        }
        Ok(())
    }

    /// `v ≥ 0` (and finite).
    pub fn non_negative(key: &str, v: f64) -> Result<()> {
        finite(key, v)?;
        if v < 0.0 {
            return Err(Error::param(
                key,
                format!("{v} is out of range; allowed: 0 or greater"),
            ));
        }
        Ok(())
    }

    /// Join a section prefix and a field name: `key("friction", "mu_c")`.
    pub fn key(prefix: &str, field: &str) -> String {
        if prefix.is_empty() {
            field.to_string()
        } else {
            format!("{prefix}.{field}")
        }
    }
}
