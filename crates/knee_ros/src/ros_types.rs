//! Glue between the crate's message and parameter types and ros2-client: DDS type
//! names, QoS
//! profiles (from the [`Qos`] that recordings store in `offered_qos_profiles`), and
//! YAML ↔ `ParameterValue`.

use std::time::Duration;

use ros2_client::{
    qos::{Durability, History, Reliability, WhenFull},
    MessageTypeName, ParameterValue, QosProfile,
};
use serde_yaml_ng::Value;

use knee_io::msgs::RosMessage;
use knee_io::qos::{self, Qos};
use knee_io::topics;

/// The ros2-client type name of a message type: `pkg/Name`, which goes on the wire as
/// the DDS type `pkg::msg::dds_::Name_`.
pub fn type_name<M: RosMessage>() -> MessageTypeName {
    MessageTypeName::new(M::PACKAGE, M::NAME)
}

/// How long a reliable publisher waits for room in its send window before
/// `publish` gives up (ros2-client's `WhenFull::Wait`).
const RELIABLE_WAIT: Duration = Duration::from_millis(100);

/// The ros2-client profile of a QoS as rosbag2 records it ([`Qos`]): history,
/// reliability and durability; deadline, lifespan and liveliness lease infinite,
/// liveliness automatic (what rosbag2 stores for an rclcpp default publisher).
pub fn profile(q: Qos) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(match q.reliability {
            qos::Reliability::Reliable => Reliability::Reliable {
                when_full: WhenFull::Wait(RELIABLE_WAIT),
            },
            qos::Reliability::BestEffort => Reliability::BestEffort,
        })
        .durability(match q.durability {
            qos::Durability::Volatile => Durability::Volatile,
            qos::Durability::TransientLocal => Durability::TransientLocal,
        })
        .history(match q.history {
            qos::History::KeepLast(depth) => History::KeepLast {
                depth: depth as usize,
            },
            qos::History::KeepAll => History::KeepAll,
        })
}

/// The ROS 2 default QoS ([`topics::QOS`]): reliable, volatile, keep-last 10.
pub fn ros_default() -> QosProfile {
    profile(topics::QOS)
}

/// Latched topics (surfaces, wear map): [`topics::QOS_LATCHED`].
pub fn latched() -> QosProfile {
    profile(topics::QOS_LATCHED)
}

/// `/clock` subscription: best-effort as rclcpp's `ClockQoS` (matches reliable and
/// best-effort publishers alike), but keep-last [`CLOCK_DEPTH`] instead of its 1.
///
/// The depth is the reader's own (no QoS match depends on it). The node takes every
/// tick, in order, and its clock ends on the newest as with a depth of 1; what the
/// depth adds is that a tick is not overwritten by the next one before the node takes
/// it (a busy host), for a headerless sample written between the two takes its time
/// from the tick before it ([`crate::clock::NodeClock::at_source`]): with a depth of 1
/// such a sample, its tick lost, took the tick before that, a tick early.
pub fn clock_subscription() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: CLOCK_DEPTH })
}

/// History depth of the node's `/clock` reader: 1 s of 100 Hz ticks.
pub const CLOCK_DEPTH: usize = 100;

/// `/clock` publisher: [`topics::QOS_CLOCK`].
pub fn clock_publisher() -> QosProfile {
    profile(topics::QOS_CLOCK)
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
    fn profiles_follow_the_recorded_qos() {
        assert_eq!(
            ros_default(),
            QosProfile::publisher_default()
                .reliability(Reliability::Reliable {
                    when_full: WhenFull::Wait(RELIABLE_WAIT)
                })
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 10 })
        );
        let l = latched();
        assert_eq!(l.durability, Durability::TransientLocal);
        assert_eq!(l.history, History::KeepLast { depth: 1 });
        assert!(matches!(l.reliability, Reliability::Reliable { .. }));
        let q = profile(Qos::ros_default().best_effort().keep_last(5));
        assert_eq!(q.reliability, Reliability::BestEffort);
        assert_eq!(q.durability, Durability::Volatile);
        assert_eq!(q.history, History::KeepLast { depth: 5 });
        let all = Qos {
            history: qos::History::KeepAll,
            ..Qos::ros_default()
        };
        assert_eq!(profile(all).history, History::KeepAll);
        // What a Jazzy bag stores (string enums) gives the same profile as the integers.
        let jazzy = "- history: keep_last\n  depth: 5\n  reliability: best_effort\n  durability: volatile\n";
        assert_eq!(profile(Qos::parse_offered(jazzy).unwrap()), q);
    }
}
