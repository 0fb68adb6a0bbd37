//! Every topic of knee_sim as one typed table: name (as recordings name it; the node
//! resolves it in its namespace), message type, QoS, direction, whether an offline run
//! records it, and the builder that makes its message from an [`Event`].
//!
//! The node creates its publishers, `simulate --out` and `node --record` their MCAP
//! channels, and both build every message by walking this table ([`visit`]): adding a
//! topic is one entry in [`topics!`](self) plus its builder in [`crate::outputs`],
//! which makes it from an [`Event`].
//!
//! Frames and units (README, docs/conventions.md §1): vectors in frame `tibia` (the insert), the femur frame
//! `femur`; SI (m, s, rad, N, N·m, Pa).

use crate::msgs::builtin_interfaces::Time;
use crate::msgs::diagnostic_msgs::DiagnosticArray;
use crate::msgs::geometry_msgs::{PoseStamped, TwistStamped, WrenchStamped};
use crate::msgs::knee_sim_msgs::{ContactState, WearState};
use crate::msgs::rosgraph_msgs::Clock;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::std_msgs::Float64;
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::visualization_msgs::MarkerArray;
use crate::msgs::RosMessage;
use crate::outputs::{self, Event};
use crate::qos::Qos;

/// Who writes a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// The node subscribes to it (the musculoskeletal model publishes it).
    Input,
    /// The node publishes it.
    Output,
    /// `/clock`: the node subscribes under `use_sim_time`, publishes when it is the time
    /// source.
    Clock,
}

/// One topic of the table.
#[derive(Debug)]
pub struct Topic<M> {
    /// Absolute default name, as recordings name it (`/knee/femur_pose`).
    pub name: &'static str,
    /// Offered QoS (the ROS 2 default unless stated).
    pub qos: Qos,
    /// Who writes it.
    pub direction: Direction,
    /// Recorded by `simulate --out` (as well as by `node --record`).
    pub offline: bool,
    /// Its message for an event, if the event makes one.
    pub build: fn(&Event<'_>, Time) -> Option<M>,
}

impl<M> Topic<M> {
    /// The name the node resolves in its namespace: relative (`knee/femur_pose`) for
    /// the node's own topics, absolute for the global `/tf`, `/diagnostics`, `/clock`.
    pub fn node_name(&self) -> &'static str {
        if self.name.starts_with("/knee/") {
            &self.name[1..]
        } else {
            self.name
        }
    }
}

/// Walks the table, one typed call per topic.
pub trait TopicVisitor {
    /// One topic.
    fn visit<M: RosMessage>(&mut self, topic: &'static Topic<M>);
}

/// QoS of every topic but the latched ones: the ROS 2 default.
pub const QOS: Qos = Qos::ros_default();
/// QoS of `/knee/wear_map` and `/knee/surfaces` (transient-local keep-last 1, so late
/// joiners get the last map).
pub const QOS_LATCHED: Qos = Qos::ros_default().transient_local().keep_last(1);
/// QoS of `/clock` as the node and `knee_sim replay --clock` offer it: reliable
/// keep-last 100 (matches reliable and best-effort readers; the node subscribes
/// best-effort, as rclcpp's `ClockQoS`). The depth only matters to the writer itself:
/// with 1, a tick written while the previous one still waited to be sent (a busy
/// host) replaced it, and a headerless sample written between the two took the tick
/// before, a tick early.
pub const QOS_CLOCK: Qos = Qos::ros_default().keep_last(100);
/// QoS of `/tf`: tf2_ros's broadcaster profile, reliable volatile keep-last 100.
pub const QOS_TF: Qos = Qos::ros_default().keep_last(100);

macro_rules! topics {
    ($(
        $(#[doc = $doc:literal])*
        $id:ident: $ty:ty = $name:literal, $qos:expr, $dir:ident, offline: $off:literal, $build:path;
    )*) => {
        $(
            $(#[doc = $doc])*
            pub const $id: Topic<$ty> = Topic {
                name: $name,
                qos: $qos,
                direction: Direction::$dir,
                offline: $off,
                build: $build,
            };
        )*

        /// Every topic, in table order (the order channels are created and messages of
        /// one instant are written).
        pub fn visit<V: TopicVisitor>(v: &mut V) {
            $( v.visit(&$id); )*
        }

        /// Every topic's default name, in table order.
        pub const NAMES: &[&str] = &[$($name),*];
    };
}

topics! {
    /// `rosgraph_msgs/msg/Clock`: the node's time source under `use_sim_time`, or the
    /// simulation time it publishes (`node --publish-clock`), at pose instants.
    CLOCK: Clock = "/clock", QOS_CLOCK, Clock, offline: false, outputs::clock;
    /// Output: femur pose, `geometry_msgs/msg/PoseStamped` (frame `tibia`).
    FEMUR_POSE: PoseStamped = "/knee/femur_pose", QOS, Output, offline: true, outputs::pose;
    /// Output: `tf2_msgs/msg/TFMessage`, tibia → femur.
    TF: TFMessage = "/tf", QOS_TF, Output, offline: true, outputs::tf;
    /// Output: femur twist, `geometry_msgs/msg/TwistStamped` (frame `tibia`).
    FEMUR_TWIST: TwistStamped = "/knee/femur_twist", QOS, Output, offline: true, outputs::twist;
    /// Input: flexion angle [rad], `std_msgs/msg/Float64`.
    FLEXION_ANGLE: Float64 = "/knee/flexion_angle", QOS, Input, offline: true, outputs::flexion;
    /// Input: load on the femur, `geometry_msgs/msg/WrenchStamped` (frame `tibia`, about
    /// the femur origin).
    FEMUR_LOAD: WrenchStamped = "/knee/femur_load", QOS, Input, offline: true, outputs::load;
    /// Output: per-condyle contact, `knee_sim_msgs/msg/ContactState`.
    CONTACT: ContactState = "/knee/contact", QOS, Output, offline: true, outputs::contact;
    /// Output: pressures of the nodes in contact, `sensor_msgs/msg/PointCloud2`.
    CONTACT_PRESSURE: PointCloud2 = "/knee/contact_pressure", QOS, Output, offline: true, outputs::pressure_cloud;
    /// Output: friction resultant on the femur, `geometry_msgs/msg/WrenchStamped`.
    FRICTION: WrenchStamped = "/knee/friction", QOS, Output, offline: true, outputs::friction;
    /// Output: wear per cycle, `knee_sim_msgs/msg/WearState`.
    WEAR: WearState = "/knee/wear", QOS, Output, offline: true, outputs::wear;
    /// Output: damaged nodes, `sensor_msgs/msg/PointCloud2` (transient-local).
    WEAR_MAP: PointCloud2 = "/knee/wear_map", QOS_LATCHED, Output, offline: true, outputs::wear_map;
    /// Output: `diagnostic_msgs/msg/DiagnosticArray`, once a second.
    DIAGNOSTICS: DiagnosticArray = "/diagnostics", QOS, Output, offline: false, outputs::diagnostics;
    /// Output, once: the implant surfaces, `visualization_msgs/msg/MarkerArray`
    /// (transient-local).
    SURFACES: MarkerArray = "/knee/surfaces", QOS_LATCHED, Output, offline: false, outputs::surfaces;
}

/// The builder of the prescribed-motion topics: no event of a run makes one (only gait
/// bags carry them, written from the gait).
fn from_gait_only(_: &Event<'_>, _: Time) -> Option<Float64> {
    None
}

/// Gait bags of a displacement-controlled test (ISO 14243-3): the prescribed
/// anterior–posterior position X of the femur origin, from the neutral position [m]
/// (the `ap` column of a gait CSV), `std_msgs/msg/Float64`, one per flexion sample. An
/// input of the node only when it follows a prescribed motion (`gait.profile:
/// iso14243_3`, or a gait that carries one), so not in the table [`visit`] walks; the
/// node records it as received then.
pub const PRESCRIBED_AP: Topic<Float64> = Topic {
    name: "/knee/prescribed_ap",
    qos: QOS,
    direction: Direction::Input,
    offline: false,
    build: from_gait_only,
};

/// Gait bags of a displacement-controlled test: the prescribed internal–external
/// rotation ψ [rad] (the `ie` column of a gait CSV), `std_msgs/msg/Float64`; see
/// [`PRESCRIBED_AP`].
pub const PRESCRIBED_IE: Topic<Float64> = Topic {
    name: "/knee/prescribed_ie",
    qos: QOS,
    direction: Direction::Input,
    offline: false,
    build: from_gait_only,
};

#[cfg(test)]
mod tests {
    use super::*;

    struct Names(Vec<(&'static str, String, &'static str)>);
    impl TopicVisitor for Names {
        fn visit<M: RosMessage>(&mut self, t: &'static Topic<M>) {
            self.0.push((t.name, M::type_name(), t.node_name()));
        }
    }

    #[test]
    fn the_table_names_the_interface_topics_and_types() {
        let mut n = Names(Vec::new());
        visit(&mut n);
        let has = |name: &str, ty: &str| n.0.iter().any(|(a, b, _)| *a == name && b == ty);
        assert!(has("/knee/flexion_angle", "std_msgs/msg/Float64"));
        assert!(has("/knee/femur_load", "geometry_msgs/msg/WrenchStamped"));
        assert!(has("/knee/femur_pose", "geometry_msgs/msg/PoseStamped"));
        assert!(has("/knee/contact_pressure", "sensor_msgs/msg/PointCloud2"));
        assert!(has("/knee/wear", "knee_sim_msgs/msg/WearState"));
        assert!(has("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"));
        assert!(has("/clock", "rosgraph_msgs/msg/Clock"));
        assert_eq!(n.0.len(), NAMES.len());
        // the node's own topics are relative, the global ones absolute
        for (name, _, node) in &n.0 {
            if name.starts_with("/knee/") {
                assert_eq!(format!("/{node}"), *name);
            } else {
                assert_eq!(node, name);
            }
        }
    }
}
