//! # knee_ros
//!
//! knee_sim's ROS 2 node (`knee_sim node`) and bag replay (`knee_sim replay`), on
//! ros2-client (rustdds): the edge where DDS lives. The physics (`knee_core`) and the
//! files and messages (`knee_io`) know nothing of it.
//!
//! * [`physics`] — the [`physics::NodePhysics`] trait the node drives, implemented on
//!   the physics' one driver ([`physics::DriverPhysics`]).
//! * [`runtime`] — the node itself: [`runtime::run`] with a [`runtime::NodeConfig`].
//! * [`replay`] — `ros2 bag play` for MCAP bags, forwarding raw CDR.
//! * [`input`] — validation and C² interpolation of the inputs.
//! * [`ros_args`] — the `--ros-args` block, name resolution and remapping.
//! * [`netns`] — the loopback-only guard every DDS test calls first.
//! * [`gait_feed`] — `--gait`: a [`knee_core::gait::Gait`] (any gait file) fed as input
//!   messages at its sample times.
//!
//! Recording (`--record`) is [`knee_io::record::Recorder`]; replay reads with
//! [`knee_io::record::Reader`].
//!
//! Topics, types, units and frames are those of the README's topic table; QoS is the ROS 2 default
//! (reliable, volatile, keep-last 10) unless a topic says otherwise (wear map and
//! surfaces: transient-local, keep-last 1; `/clock`: see [`ros_types`]).

pub mod clock;
pub mod gait_feed;
pub mod input;
pub mod netns;
pub mod physics;
pub mod replay;
pub mod ros_args;
pub mod ros_types;
pub mod runtime;
pub mod security;

pub use physics::{DriverPhysics, NodePhysics};
pub use ros2_client::log::LogLevel;
pub use runtime::{run, NodeConfig, NodeError, RunSummary};
