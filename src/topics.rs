//! The node's topics (INTERFACE.md): names, frames, QoS, and the messages built from a
//! simulation's state. Used by the ROS 2 node and by `simulate --out`, so a recorded run
//! holds exactly what the node publishes. Edge code: no physics here.

use nalgebra::Vector3;

use crate::dynamics::Wrench;
use crate::kinematics;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::geometry_msgs::{
    Pose, PoseStamped, Transform, TransformStamped, Twist, TwistStamped, WrenchStamped,
};
use crate::msgs::knee_sim_msgs::{CondyleContact, ContactState, WearEstimate, WearState};
use crate::msgs::sensor_msgs::{FieldType, PointCloud2, PointCloud2Builder};
use crate::msgs::std_msgs::{Float64, Header};
use crate::msgs::tf2_msgs::TFMessage;
use crate::record::Qos;
use crate::sim::{CondyleResult, ContactNode, Simulation};
use crate::wear::{CycleDamage, WearNode};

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

/// Frame of the insert (global frame).
pub const FRAME_TIBIA: &str = "tibia";
/// Frame of the femoral component.
pub const FRAME_FEMUR: &str = "femur";

/// QoS of every topic but the wear map: the ROS 2 default.
pub const QOS: Qos = Qos::ros_default();
/// QoS of `/knee/wear_map` (transient-local, so late joiners get the last map).
pub const QOS_LATCHED: Qos = Qos::ros_default().transient_local();

/// A header at simulation time `t` [s].
pub fn header(t: f64, frame: &str) -> Header {
    Header::new(Time::from_secs_f64(t), frame)
}

/// Femur pose in the tibia frame.
pub fn pose(t: f64, sim: &Simulation) -> PoseStamped {
    let s = &sim.state;
    PoseStamped {
        header: header(t, FRAME_TIBIA),
        pose: Pose::from_position_rotation(s.x(), &kinematics::rotation(&s.q())),
    }
}

/// `/tf`: tibia → femur.
pub fn tf(t: f64, sim: &Simulation) -> TFMessage {
    let s = &sim.state;
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(t, FRAME_TIBIA),
            child_frame_id: FRAME_FEMUR.to_string(),
            transform: Transform {
                translation: s.x().into(),
                rotation: kinematics::quaternion(&s.q()).into(),
            },
        }],
    }
}

/// Femur twist: linear velocity of the origin and angular velocity, tibia frame.
pub fn twist(t: f64, sim: &Simulation) -> TwistStamped {
    let s = &sim.state;
    TwistStamped {
        header: header(t, FRAME_TIBIA),
        twist: Twist {
            linear: s.xd().into(),
            angular: kinematics::omega_global(&s.q(), &s.qd()).into(),
        },
    }
}

fn condyle(c: &CondyleResult) -> CondyleContact {
    CondyleContact {
        force: c.force.into(),
        moment: c.moment.into(),
        area: c.area,
        max_pressure: c.max_pressure,
        centre_of_pressure: c.centre_of_pressure.into(),
        node_count: c.nodes as u32,
    }
}

/// Per-condyle contact state of the last evaluation.
pub fn contact_state(t: f64, sim: &Simulation) -> ContactState {
    let c = &sim.data.condyles;
    ContactState {
        header: header(t, FRAME_TIBIA),
        medial: condyle(&c[0]),
        lateral: condyle(&c[1]),
    }
}

/// The nodes in contact: float32 `x y z` [m], `pressure` [Pa], uint8 `condyle`
/// (0 medial, 1 lateral).
pub fn contact_pressure(t: f64, sim: &Simulation) -> PointCloud2 {
    let mut b = PointCloud2Builder::new(
        header(t, FRAME_TIBIA),
        &[
            ("pressure", FieldType::Float32),
            ("condyle", FieldType::Uint8),
        ],
    );
    if let Some(c) = &sim.contact {
        c.for_each_contact(&mut |n: &ContactNode| {
            let p = n.position;
            // values are finite and the condyle is 0 or 1: push cannot fail
            let _ = b.push([p.x, p.y, p.z], &[n.pressure, n.condyle as f64]);
        });
    }
    b.build()
}

/// A wrench in the tibia frame.
pub fn wrench(t: f64, w: &Wrench) -> WrenchStamped {
    WrenchStamped {
        header: header(t, FRAME_TIBIA),
        wrench: crate::msgs::geometry_msgs::Wrench {
            force: w.force.into(),
            torque: w.moment.into(),
        },
    }
}

/// Friction resultant of the last evaluation.
pub fn friction(t: f64, sim: &Simulation) -> WrenchStamped {
    wrench(t, &sim.data.friction)
}

/// Flexion input message [rad].
pub fn flexion(phi: f64) -> Float64 {
    Float64 { data: phi }
}

/// `/knee/wear` from a cycle's damage after `cycles` simulated cycles.
pub fn wear_state(t: f64, cycles: f64, d: &CycleDamage) -> WearState {
    let est = |i: usize| {
        let m = &d.methods[i];
        WearEstimate {
            max_linear_wear_medial: m.medial_max_per_cycle * cycles,
            max_linear_wear_lateral: m.lateral_max_per_cycle * cycles,
            volumetric_wear: m.volume_per_cycle * cycles,
            max_creep: d.max_creep[0].max(d.max_creep[1]),
        }
    };
    WearState {
        header: header(t, FRAME_TIBIA),
        cycles,
        method_i: est(0),
        method_ii: est(1),
        method_iii: est(2),
    }
}

/// `/knee/wear_map`: every damaged node, float32 `x y z`, `wear` (method i, after
/// `cycles` cycles) and `creep` [m].
pub fn wear_map(t: f64, cycles: f64, nodes: &[WearNode], d: &CycleDamage) -> PointCloud2 {
    let mut b = PointCloud2Builder::new(
        header(t, FRAME_TIBIA),
        &[("wear", FieldType::Float32), ("creep", FieldType::Float32)],
    );
    for (n, dm) in nodes.iter().zip(&d.nodes) {
        let w = dm.depth_per_cycle[0] * cycles;
        if w > 0.0 || dm.creep > 0.0 {
            let p: Vector3<f64> = n.position;
            let _ = b.push([p.x, p.y, p.z], &[w, dm.creep]);
        }
    }
    b.build()
}
