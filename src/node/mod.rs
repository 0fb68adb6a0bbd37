//! The ROS 2 node (`knee_sim node`) and bag replay (`knee_sim replay`): the edge of the
//! crate where DDS lives. Nothing in the physics modules depends on this.
//!
//! * [`physics`] — the [`physics::NodePhysics`] trait the simulation implements for the
//!   node, and the plain data it hands over.
//! * [`runtime`] — the node itself: [`runtime::run`] with a [`runtime::NodeConfig`].
//! * [`replay`] — `ros2 bag play` for MCAP bags, forwarding raw CDR.
//! * [`input`] — validation and C² interpolation of the inputs.
//! * [`ros_args`] — the `--ros-args` block, name resolution and remapping.
//! * [`netns`] — the loopback-only guard every DDS test calls first.
//! * [`gait_feed`] — `--gait`: a [`crate::gait::Gait`] from a CSV or gait bag, fed as
//!   input messages at its sample times.
//!
//! Recording (`--record`) is [`crate::record::Recorder`]; replay reads with
//! [`crate::record::Reader`].
//!
//! Topics, types, units and frames are those of INTERFACE.md; QoS is the ROS 2 default
//! (reliable, volatile, keep-last 10) unless a topic says otherwise (wear map and
//! surfaces: transient-local, keep-last 1; `/clock`: see [`ros_types`]).

pub mod clock;
pub mod gait_feed;
pub mod input;
pub mod netns;
pub mod outputs;
pub mod physics;
pub mod replay;
pub mod ros_args;
pub mod ros_types;
pub mod runtime;
pub mod sim_physics;

pub use physics::NodePhysics;
pub use runtime::{run, NodeConfig, NodeError, RunSummary};
