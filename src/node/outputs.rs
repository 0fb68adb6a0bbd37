//! The node's messages built from the physics' plain data: pose, transform, twist,
//! contact, friction, pressure and wear clouds, surfaces, diagnostics. Pure functions.

use crate::msgs::builtin_interfaces::Time;
use crate::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::msgs::geometry_msgs::{
    Point, Pose, PoseStamped, Transform, TransformStamped, Twist, TwistStamped, Vector3, Wrench,
    WrenchStamped,
};
use crate::msgs::knee_sim_msgs::{CondyleContact, ContactState, WearEstimate, WearState};
use crate::msgs::sensor_msgs::{FieldType, PointCloud2, PointCloud2Builder};
use crate::msgs::std_msgs::{ColorRGBA, Header};
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::visualization_msgs::{Marker, MarkerArray};

use super::physics::{CondyleSnapshot, Snapshot, Surface, WearSnapshot};

/// The tibia frame id (global, fixed to the insert).
pub const TIBIA: &str = "tibia";
/// The femur frame id.
pub const FEMUR: &str = "femur";

fn v3(v: &nalgebra::Vector3<f64>) -> Vector3 {
    (*v).into()
}

/// `/knee/femur_pose`: the femur origin and orientation in frame `tibia`.
pub fn pose(s: &Snapshot, stamp: Time) -> PoseStamped {
    PoseStamped {
        header: Header::new(stamp, TIBIA),
        pose: Pose {
            position: s.position.into(),
            orientation: s.orientation.into(),
        },
    }
}

/// `/tf`: tibia → femur.
pub fn tf(s: &Snapshot, stamp: Time) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: Header::new(stamp, TIBIA),
            child_frame_id: FEMUR.to_string(),
            transform: Transform {
                translation: v3(&s.position),
                rotation: s.orientation.into(),
            },
        }],
    }
}

/// `/knee/femur_twist`: velocity of the femur origin and angular velocity, both in
/// frame `tibia` (m/s, rad/s).
pub fn twist(s: &Snapshot, stamp: Time) -> TwistStamped {
    TwistStamped {
        header: Header::new(stamp, TIBIA),
        twist: Twist {
            linear: v3(&s.linear_velocity),
            angular: v3(&s.angular_velocity),
        },
    }
}

fn condyle(c: &CondyleSnapshot) -> CondyleContact {
    CondyleContact {
        force: v3(&c.force),
        moment: v3(&c.moment),
        area: c.area,
        max_pressure: c.max_pressure,
        centre_of_pressure: Point::from(c.centre_of_pressure),
        node_count: c.node_count,
    }
}

/// `/knee/contact`.
pub fn contact(s: &Snapshot, stamp: Time) -> ContactState {
    ContactState {
        header: Header::new(stamp, TIBIA),
        medial: condyle(&s.condyles[0]),
        lateral: condyle(&s.condyles[1]),
    }
}

/// `/knee/friction`: resultant friction force [N] and moment about the femur origin
/// [N·m] on the femur, frame `tibia`.
pub fn friction(s: &Snapshot, stamp: Time) -> WrenchStamped {
    WrenchStamped {
        header: Header::new(stamp, TIBIA),
        wrench: Wrench {
            force: v3(&s.friction_force),
            torque: v3(&s.friction_moment),
        },
    }
}

/// `/knee/contact_pressure`: float32 `x y z` [m], `pressure` [Pa], uint8 `condyle`.
pub fn pressure_cloud(s: &Snapshot, stamp: Time) -> PointCloud2 {
    let mut b = PointCloud2Builder::new(
        Header::new(stamp, TIBIA),
        &[
            ("pressure", FieldType::Float32),
            ("condyle", FieldType::Uint8),
        ],
    );
    b.reserve(s.contact_nodes.len());
    for n in &s.contact_nodes {
        let p = n.position;
        // Values are finite f32 and condyle is an integer: push cannot fail.
        let _ = b.push(
            [p[0] as f64, p[1] as f64, p[2] as f64],
            &[n.pressure as f64, n.condyle.min(1) as f64],
        );
    }
    b.build()
}

/// `/knee/wear`.
pub fn wear(w: &WearSnapshot, stamp: Time) -> WearState {
    let est = |i: usize| WearEstimate {
        max_linear_wear_medial: w.methods[i].max_linear_medial,
        max_linear_wear_lateral: w.methods[i].max_linear_lateral,
        volumetric_wear: w.methods[i].volumetric,
        max_creep: w.max_creep,
    };
    WearState {
        header: Header::new(stamp, TIBIA),
        cycles: w.cycles,
        method_i: est(0),
        method_ii: est(1),
        method_iii: est(2),
    }
}

/// `/knee/wear_map`: float32 `x y z` [m], `wear` (method i) [m], `creep` [m], then
/// `wear_ii`, `wear_iii` [m].
pub fn wear_map(w: &WearSnapshot, stamp: Time) -> PointCloud2 {
    let mut b = PointCloud2Builder::new(
        Header::new(stamp, TIBIA),
        &[
            ("wear", FieldType::Float32),
            ("creep", FieldType::Float32),
            ("wear_ii", FieldType::Float32),
            ("wear_iii", FieldType::Float32),
        ],
    );
    b.reserve(w.nodes.len());
    for n in &w.nodes {
        let p = n.position;
        let _ = b.push(
            [p[0] as f64, p[1] as f64, p[2] as f64],
            &[
                n.wear[0] as f64,
                n.creep as f64,
                n.wear[1] as f64,
                n.wear[2] as f64,
            ],
        );
    }
    b.build()
}

/// The implant surfaces as `TRIANGLE_LIST` markers (ids in order).
pub fn surfaces(list: &[Surface], stamp: Time) -> MarkerArray {
    MarkerArray {
        markers: list
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let tri = s.triangles.iter().map(|t| {
                    t.map(|p| Point {
                        x: p[0] as f64,
                        y: p[1] as f64,
                        z: p[2] as f64,
                    })
                });
                let [r, g, b, a] = s.color;
                Marker::triangle_list(
                    Header::new(stamp, s.frame_id.clone()),
                    s.name.clone(),
                    i as i32,
                    tri,
                    ColorRGBA { r, g, b, a },
                )
            })
            .collect(),
    }
}

/// One diagnostics status: `name` (`knee_sim: real-time`), level, message, values.
pub fn status(
    name: &str,
    level: u8,
    message: impl Into<String>,
    values: Vec<(&str, String)>,
) -> DiagnosticStatus {
    DiagnosticStatus {
        level,
        name: name.to_string(),
        message: message.into(),
        hardware_id: "knee_sim".to_string(),
        values: values
            .into_iter()
            .map(|(k, v)| KeyValue {
                key: k.to_string(),
                value: v,
            })
            .collect(),
    }
}

/// `/diagnostics`.
pub fn diagnostics(stamp: Time, status: Vec<DiagnosticStatus>) -> DiagnosticArray {
    DiagnosticArray {
        header: Header::new(stamp, ""),
        status,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::physics::ContactNode;
    use nalgebra::{UnitQuaternion, Vector3 as V};

    #[test]
    fn pose_and_tf_carry_the_snapshot() {
        let q = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let s = Snapshot {
            position: V::new(0.01, 0.02, -0.03),
            orientation: q,
            linear_velocity: V::new(1.0, 2.0, 3.0),
            ..Snapshot::default()
        };
        let stamp = Time { sec: 5, nanosec: 7 };
        let p = pose(&s, stamp);
        assert_eq!(p.header.frame_id, "tibia");
        assert_eq!(p.pose.position.z, -0.03);
        assert_eq!(p.pose.orientation.w, q.w);
        let t = tf(&s, stamp);
        assert_eq!(t.transforms[0].child_frame_id, "femur");
        assert_eq!(t.transforms[0].transform.translation.y, 0.02);
        assert_eq!(twist(&s, stamp).twist.linear.z, 3.0);
    }

    #[test]
    fn pressure_cloud_has_the_interface_fields() {
        let s = Snapshot {
            contact_nodes: vec![
                ContactNode {
                    position: [0.01, 0.0, -0.02],
                    pressure: 3.0e6,
                    condyle: 0,
                },
                ContactNode {
                    position: [0.01, 0.0, 0.02],
                    pressure: 1.0e6,
                    condyle: 1,
                },
            ],
            ..Snapshot::default()
        };
        let c = pressure_cloud(&s, Time::default());
        let names: Vec<&str> = c.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["x", "y", "z", "pressure", "condyle"]);
        assert_eq!(c.field_values("pressure").unwrap(), [3.0e6, 1.0e6]);
        assert_eq!(c.field_values("condyle").unwrap(), [0.0, 1.0]);
        assert_eq!(
            c.fields[4].datatype,
            crate::msgs::sensor_msgs::PointField::UINT8
        );
    }
}
