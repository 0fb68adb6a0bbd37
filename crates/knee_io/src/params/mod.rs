//! The user-facing parameter tree: one tree of serde structs, one `Default`, validated
//! once, assembled here at the edge from the physics' sections.
//!
//! [`Params`] holds the sections of one simulation ([`knee_core::SimParams`]: `body`,
//! `friction`, `contact`, `geometry`, `ligaments`, `integrator`, `gait`, `wear`) under
//! the names a ROS user sees (`friction.model`, `contact.mesh_size`, …), beside the
//! node's own parameters (`publish_rate`, `use_sim_time`, …) and the recorder's
//! (`record.*`). All values are SI (m, s, kg, N, Pa, rad, Hz) unless the name says
//! otherwise; each field's doc gives its unit and default.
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
//! wrong types and out-of-range values give an error naming the key and what is
//! allowed. (The physics sections sit at the top level of the YAML through
//! `#[serde(flatten)]`, which serde cannot combine with `deny_unknown_fields` on this
//! struct; [`ros::apply`], the path of every file and override, checks each name against
//! the tree before deserialising, and every section denies unknown fields itself.)

pub mod describe;
pub mod ros;

use serde::{Deserialize, Serialize};

pub use knee_core::params::{check, Section};
pub use knee_core::SimParams;

use crate::error::Result;
use crate::record::RecordParams;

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

impl OverrunPolicy {
    /// `fall_behind` / `coarsen`, as the parameter spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            OverrunPolicy::FallBehind => "fall_behind",
            OverrunPolicy::Coarsen => "coarsen",
        }
    }
}

/// The whole parameter tree of `knee_sim` (node and offline commands alike).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Params {
    /// Follow `/clock` (`rosgraph_msgs/msg/Clock`) instead of the wall clock. Default false.
    pub use_sim_time: bool,
    /// Rate of `/knee/femur_pose`, `/knee/femur_twist` and `/tf` [Hz]. Default 200.
    pub publish_rate: f64,
    /// Rate of `/knee/contact_pressure`, `/knee/contact` and `/knee/friction` [Hz]. Default 50.
    pub pressure_rate: f64,
    /// Age of the newest input after which the node reports WARN and holds it [s]. Default 0.5.
    pub input_timeout: f64,
    /// Restrict DDS to the loopback interface: loopback locators only, and every UDP
    /// socket bound to the `lo` device (`SO_BINDTODEVICE`). Default true.
    pub localhost_only: bool,
    /// What the node does when the physics falls behind the clock. Default `fall_behind`.
    pub overrun_policy: OverrunPolicy,
    /// The physics: `body`, `friction`, `contact`, `geometry`, `ligaments`,
    /// `integrator`, `gait`, `wear` (see [`SimParams`]).
    #[serde(flatten)]
    pub sim: SimParams,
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
            sim: SimParams::default(),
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
        self.sim.validate()?;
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

#[cfg(test)]
mod tests;
