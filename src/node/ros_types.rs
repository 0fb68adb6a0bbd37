//! Glue between the crate's message and parameter types and ros2-client: the
//! `ros2_client::Message` marker for every `crate::msgs` type, DDS type names, QoS
//! profiles (and their rosbag2 `offered_qos_profiles` YAML), and YAML ↔
//! `ParameterValue`.

use std::time::Duration;

use ros2_client::{
    qos::{Durability, History, Liveliness, Reliability, WhenFull},
    MessageTypeName, ParameterValue, QosProfile,
};
use serde_yaml_ng::Value;

use crate::msgs::{self, RosMessage};

macro_rules! mark_messages {
    ($($ty:ty),* $(,)?) => { $(impl ros2_client::Message for $ty {})* };
}
mark_messages!(
    msgs::std_msgs::Float64,
    msgs::std_msgs::Header,
    msgs::geometry_msgs::PoseStamped,
    msgs::geometry_msgs::TwistStamped,
    msgs::geometry_msgs::WrenchStamped,
    msgs::tf2_msgs::TFMessage,
    msgs::sensor_msgs::PointCloud2,
    msgs::diagnostic_msgs::DiagnosticArray,
    msgs::rosgraph_msgs::Clock,
    msgs::visualization_msgs::MarkerArray,
    msgs::knee_sim_msgs::ContactState,
    msgs::knee_sim_msgs::WearState,
);

/// The ros2-client type name of a message type: `pkg/Name`, which goes on the wire as
/// the DDS type `pkg::msg::dds_::Name_`.
pub fn type_name<M: RosMessage>() -> MessageTypeName {
    MessageTypeName::new(M::PACKAGE, M::NAME)
}

/// The ROS 2 default QoS: reliable, volatile, keep-last 10.
pub fn ros_default() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Latched topics (surfaces, wear map): reliable, transient-local, keep-last 1.
pub fn latched() -> QosProfile {
    ros_default()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock` subscription, as rclcpp's `ClockQoS`: best-effort, keep-last 1 (matches
/// reliable and best-effort publishers alike).
pub fn clock_subscription() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock` publisher: reliable keep-last 1 (matches reliable and best-effort readers).
pub fn clock_publisher() -> QosProfile {
    ros_default().history(History::KeepLast { depth: 1 })
}

/// A QoS profile as rosbag2 writes it into a channel's `offered_qos_profiles` metadata:
/// a YAML list with one profile, integer enums (readable by Humble and Jazzy), zero
/// durations for "default".
pub fn qos_to_bag_yaml(q: &QosProfile) -> String {
    let (history, depth) = match q.history {
        History::KeepLast { depth } => (1, depth),
        History::KeepAll => (2, 0),
    };
    let reliability = match q.reliability {
        Reliability::Reliable { .. } => 1,
        Reliability::BestEffort => 2,
    };
    let durability = match q.durability {
        Durability::TransientLocal => 1,
        Durability::Volatile => 2,
    };
    let liveliness = match q.liveliness {
        Liveliness::Automatic => 1,
        Liveliness::ManualByTopic => 3,
    };
    let dur = |d: Option<Duration>| match d {
        None => "\n    sec: 0\n    nsec: 0".to_string(),
        Some(d) => format!("\n    sec: {}\n    nsec: {}", d.as_secs(), d.subsec_nanos()),
    };
    format!(
        "- history: {history}\n  depth: {depth}\n  reliability: {reliability}\n  \
durability: {durability}\n  deadline:{}\n  lifespan:{}\n  liveliness: {liveliness}\n  \
liveliness_lease_duration:{}\n  avoid_ros_namespace_conventions: false\n",
        dur(q.deadline),
        dur(q.lifespan),
        dur(q.liveliness_lease)
    )
}

/// The QoS to replay a recorded channel with: reliability and durability from the
/// bag's `offered_qos_profiles` (integer or string enums), keep-last with the recorded
/// depth (at least 10). Missing or unreadable metadata gives the ROS default.
pub fn qos_from_bag_yaml(yaml: Option<&str>) -> QosProfile {
    let mut q = ros_default();
    let Some(text) = yaml else { return q };
    let Ok(Value::Sequence(list)) = serde_yaml_ng::from_str::<Value>(text) else {
        return q;
    };
    let Some(Value::Mapping(p)) = list.first() else {
        return q;
    };
    let get = |k: &str| p.get(Value::String(k.into()));
    let word = |v: Option<&Value>| -> String {
        match v {
            Some(Value::Number(n)) => n.to_string(),
            Some(Value::String(s)) => s.to_ascii_lowercase(),
            _ => String::new(),
        }
    };
    match word(get("reliability")).as_str() {
        "2" | "best_effort" => q = q.reliability(Reliability::BestEffort),
        _ => {}
    }
    if let "1" | "transient_local" = word(get("durability")).as_str() {
        q = q.durability(Durability::TransientLocal);
    }
    let depth = get("depth").and_then(Value::as_u64).unwrap_or(0) as usize;
    match word(get("history")).as_str() {
        "2" | "keep_all" => q = q.history(History::KeepAll),
        _ => {
            q = q.history(History::KeepLast {
                depth: depth.max(10),
            })
        }
    }
    q
}

/// A parameter's YAML value (as `Params::to_flat` gives it) as a ROS parameter value.
/// Lists take the element type of their first element (an empty list is a string
/// array).
pub fn yaml_to_parameter(v: &Value) -> ParameterValue {
    match v {
        Value::Null => ParameterValue::NotSet,
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) if n.is_i64() || n.is_u64() => match n.as_i64() {
            Some(i) => ParameterValue::Integer(i),
            None => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::Number(n) => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => match items.first() {
            Some(Value::Bool(_)) => ParameterValue::BooleanArray(
                items.iter().map(|x| x.as_bool().unwrap_or(false)).collect(),
            ),
            Some(Value::Number(n))
                if (n.is_i64() || n.is_u64()) && items.iter().all(|x| x.is_i64()) =>
            {
                ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            }
            Some(Value::Number(_)) => ParameterValue::DoubleArray(
                items
                    .iter()
                    .map(|x| x.as_f64().unwrap_or(f64::NAN))
                    .collect(),
            ),
            _ => ParameterValue::StringArray(
                items
                    .iter()
                    .map(|x| match x {
                        Value::String(s) => s.clone(),
                        other => serde_yaml_ng::to_string(other)
                            .unwrap_or_default()
                            .trim()
                            .to_string(),
                    })
                    .collect(),
            ),
        },
        other => ParameterValue::String(
            serde_yaml_ng::to_string(other)
                .unwrap_or_default()
                .trim()
                .to_string(),
        ),
    }
}

/// A ROS parameter value as YAML, for `Params::with`.
pub fn parameter_to_yaml(v: &ParameterValue) -> Value {
    use serde_yaml_ng::Number;
    match v {
        ParameterValue::NotSet => Value::Null,
        ParameterValue::Boolean(b) => Value::Bool(*b),
        ParameterValue::Integer(i) => Value::Number(Number::from(*i)),
        ParameterValue::Double(d) => Value::Number(Number::from(*d)),
        ParameterValue::String(s) => Value::String(s.clone()),
        ParameterValue::ByteArray(a) => Value::Sequence(
            a.iter()
                .map(|x| Value::Number(Number::from(*x as i64)))
                .collect(),
        ),
        ParameterValue::BooleanArray(a) => {
            Value::Sequence(a.iter().map(|x| Value::Bool(*x)).collect())
        }
        ParameterValue::IntegerArray(a) => {
            Value::Sequence(a.iter().map(|x| Value::Number(Number::from(*x))).collect())
        }
        ParameterValue::DoubleArray(a) => {
            Value::Sequence(a.iter().map(|x| Value::Number(Number::from(*x))).collect())
        }
        ParameterValue::StringArray(a) => {
            Value::Sequence(a.iter().map(|x| Value::String(x.clone())).collect())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_values_round_trip() {
        let cases = [
            "true",
            "200.0",
            "3",
            "B2",
            "[0.4516, 0.0213, 0.4516]",
            "[MCLd, LCL]",
            "[1, 2]",
        ];
        for c in cases {
            let v: Value = serde_yaml_ng::from_str(c).unwrap();
            let p = yaml_to_parameter(&v);
            assert_eq!(parameter_to_yaml(&p), v, "{c}");
        }
        let v: Value = serde_yaml_ng::from_str("200.0").unwrap();
        assert_eq!(yaml_to_parameter(&v), ParameterValue::Double(200.0));
        let v: Value = serde_yaml_ng::from_str("[0.5, 1]").unwrap();
        assert_eq!(
            yaml_to_parameter(&v),
            ParameterValue::DoubleArray(vec![0.5, 1.0])
        );
    }

    #[test]
    fn bag_qos_round_trips() {
        let y = qos_to_bag_yaml(&latched());
        let parsed: Value = serde_yaml_ng::from_str(&y).unwrap();
        assert_eq!(parsed[0]["durability"].as_i64(), Some(1));
        assert_eq!(parsed[0]["reliability"].as_i64(), Some(1));
        assert_eq!(parsed[0]["deadline"]["sec"].as_i64(), Some(0));
        let q = qos_from_bag_yaml(Some(&y));
        assert_eq!(q.durability, Durability::TransientLocal);
        assert!(matches!(q.reliability, Reliability::Reliable { .. }));
        // Jazzy writes strings.
        let jazzy = "- history: keep_last\n  depth: 5\n  reliability: best_effort\n  durability: volatile\n";
        let q = qos_from_bag_yaml(Some(jazzy));
        assert_eq!(q.reliability, Reliability::BestEffort);
        assert_eq!(q.durability, Durability::Volatile);
        assert_eq!(q.history, History::KeepLast { depth: 10 });
        assert_eq!(qos_from_bag_yaml(None), ros_default());
    }
}
