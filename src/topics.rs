//! The node's topics as recordings name them (INTERFACE.md): absolute names, frames,
//! QoS. Messages are built by [`crate::node::outputs`] from the node's snapshots, for the
//! node and for `simulate --out` alike.

use crate::record::Qos;

/// Input: flexion angle [rad], `std_msgs/msg/Float64`.
pub const FLEXION_ANGLE: &str = "/knee/flexion_angle";
/// Input: load on the femur, `geometry_msgs/msg/WrenchStamped` (frame `tibia`).
pub const FEMUR_LOAD: &str = "/knee/femur_load";
/// Output: femur pose, `geometry_msgs/msg/PoseStamped` (frame `tibia`).
pub const FEMUR_POSE: &str = "/knee/femur_pose";
/// Output: femur twist, `geometry_msgs/msg/TwistStamped` (frame `tibia`).
pub const FEMUR_TWIST: &str = "/knee/femur_twist";
/// Output: `tf2_msgs/msg/TFMessage`, tibia → femur.
pub const TF: &str = "/tf";
/// Output: pressures of the nodes in contact, `sensor_msgs/msg/PointCloud2`.
pub const CONTACT_PRESSURE: &str = "/knee/contact_pressure";
/// Output: per-condyle contact, `knee_sim_msgs/msg/ContactState`.
pub const CONTACT: &str = "/knee/contact";
/// Output: friction resultant on the femur, `geometry_msgs/msg/WrenchStamped`.
pub const FRICTION: &str = "/knee/friction";
/// Output: wear per cycle, `knee_sim_msgs/msg/WearState`.
pub const WEAR: &str = "/knee/wear";
/// Output: damaged nodes, `sensor_msgs/msg/PointCloud2` (transient-local).
pub const WEAR_MAP: &str = "/knee/wear_map";
/// Output, once: the implant surfaces, `visualization_msgs/msg/MarkerArray`
/// (transient-local).
pub const SURFACES: &str = "/knee/surfaces";
/// Output: `diagnostic_msgs/msg/DiagnosticArray`, once a second.
pub const DIAGNOSTICS: &str = "/diagnostics";
/// Input with `use_sim_time`: `rosgraph_msgs/msg/Clock`.
pub const CLOCK: &str = "/clock";

/// QoS of every topic but the wear map: the ROS 2 default.
pub const QOS: Qos = Qos::ros_default();
/// QoS of `/knee/wear_map` (transient-local keep-last 1, as the node offers it, so late
/// joiners get the last map).
pub const QOS_LATCHED: Qos = Qos::ros_default().transient_local().keep_last(1);
