//! The node's six ROS 2 parameter services (`rcl_interfaces`), served by knee_sim
//! itself rather than by ros2-client's spinner, so that `describe_parameters` can say
//! what each parameter is:
//!
//! | service | answer |
//! |---|---|
//! | `~/list_parameters` | names and prefixes, with rclcpp's prefix/depth rule |
//! | `~/get_parameters`, `~/get_parameter_types` | the current tree ([`LiveParams`]) |
//! | `~/set_parameters`, `~/set_parameters_atomically` | validated against the whole tree ([`LiveParams::apply_all`]); refusals carry the reason |
//! | `~/describe_parameters` | description and unit (the comment of `params/default.yaml`), the enforced range, `read_only` for start-up-only parameters |
//!
//! Requests and replies use ros2-client's "Enhanced" RPC framing (rmw_fastrtps's, ROS
//! 2's default middleware) with rcl's service QoS (reliable, volatile, keep-last 10).
//! Every accepted change is also set in ros2-client's own store, which publishes it on
//! `/parameter_events`. The services are polled by the node's main thread every few
//! milliseconds; they never touch the physics thread, which receives changes typed.
//! A reply waits until the node has discovered the requesting client's reply reader
//! (at most 5 s), since a volatile reply written before that is lost ([`Service`]).

use std::cell::{OnceCell, RefCell};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;
use std::time::{Duration, Instant};

use knee_io::params::describe::{self, Bound};
use ros2_client::dds::rustdds::{DomainParticipant, GUID};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{
    qos::{Durability, History, Reliability},
    Message, Name, Node, ParameterValue, QosProfile, RmwRequestId, Server, ServiceMapping,
    ServiceTypeName,
};

use super::live_params::{runtime_settable, LiveParams};
use super::NodeError;
use crate::ros_types::yaml_to_parameter;

/// rcl's `rmw_qos_profile_services_default`: reliable, volatile, keep-last 10.
fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: ros2_client::qos::WhenFull::Wait(std::time::Duration::from_millis(100)),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// The six servers and what they answer from.
pub(crate) struct ParamServices {
    live: Arc<LiveParams>,
    descriptions: BTreeMap<String, String>,
    /// Where the clients' reply readers are discovered ([`Service::answer`]).
    dp: DomainParticipant,
    list: Service<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    get: Service<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Service<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Service<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomic: Service<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    describe: Service<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
}

/// A reply is held at most this long for the client's reply reader to be discovered
/// ([`Service::answer`]), then sent anyway.
const REPLY_HOLD_MAX: Duration = Duration::from_secs(5);

/// After a held reply's reader is discovered, the reply waits this long more: the
/// reply writer matches the reader on the DDS event loop, a moment after discovery.
const REPLY_MATCH_SETTLE: Duration = Duration::from_millis(20);

/// A reply waiting for its client's reply reader.
struct HeldReply<Resp> {
    id: RmwRequestId,
    resp: Resp,
    since: Instant,
    /// When its reader was first seen discovered.
    seen: Option<Instant>,
}

/// One service: its server, the DDS name of its reply topic, and the replies held until
/// the requesting client's reply reader is discovered.
///
/// Service replies are volatile: a reply written before the node's DDS stack has
/// discovered the client's reply reader is never delivered to it (rustdds marks the
/// samples written before a volatile reader matched as a GAP for it). A fresh client
/// that finds the services and calls them at once (`ros2 param get`, a new rclpy tool)
/// can get its request there first; it then waited for its own timeout with no reply.
/// rmw_fastrtps's servers wait for the client's reply reader in the same way.
struct Service<Req: Message, Resp: Message> {
    server: Server<Req, Resp>,
    reply_topic: String,
    held: RefCell<VecDeque<HeldReply<Resp>>>,
}

/// The reply readers the participant has discovered, `(topic, participant)`, read once
/// per poll when needed.
struct Readers<'a> {
    dp: &'a DomainParticipant,
    cache: OnceCell<Vec<(String, GUID)>>,
}

impl Readers<'_> {
    /// True when a reader of `topic` in the participant that wrote request `id` is known.
    fn known(&self, topic: &str, id: &RmwRequestId) -> bool {
        let prefix = GUID::from(id.writer_gid).prefix;
        self.cache
            .get_or_init(|| {
                self.dp
                    .discovered_readers()
                    .into_iter()
                    .filter(|r| r.subscription_topic_data.topic_name.starts_with("rr/"))
                    .map(|r| {
                        (
                            r.subscription_topic_data.topic_name,
                            r.reader_proxy.remote_reader_guid,
                        )
                    })
                    .collect()
            })
            .iter()
            .any(|(t, g)| t == topic && g.prefix == prefix)
    }
}

impl<Req: Message + Clone + 'static, Resp: Message + 'static> Service<Req, Resp> {
    /// Send the held replies that may go now, then answer every new request with
    /// `answer`: at once when the client's reply reader is known, else held (for at
    /// most [`REPLY_HOLD_MAX`]). Returns the number of new requests.
    fn answer(&self, readers: &Readers, mut answer: impl FnMut(Req) -> Resp) -> usize {
        let mut held = self.held.borrow_mut();
        let mut keep = VecDeque::new();
        while let Some(mut h) = held.pop_front() {
            if h.seen.is_none() && readers.known(&self.reply_topic, &h.id) {
                h.seen = Some(Instant::now());
            }
            let settled = h.seen.is_some_and(|t| t.elapsed() >= REPLY_MATCH_SETTLE);
            if settled || h.since.elapsed() >= REPLY_HOLD_MAX {
                let _ = self.server.send_response(h.id, h.resp);
            } else {
                keep.push_back(h);
            }
        }
        *held = keep;
        let mut n = 0;
        while let Ok(Some((id, req))) = self.server.receive_request() {
            let resp = answer(req);
            if held.is_empty() && readers.known(&self.reply_topic, &id) {
                let _ = self.server.send_response(id, resp);
            } else {
                held.push_back(HeldReply {
                    id,
                    resp,
                    since: Instant::now(),
                    seen: None,
                });
            }
            n += 1;
        }
        n
    }
}

fn server<Req: Message + Clone + 'static, Resp: Message + 'static>(
    node: &mut Node,
    service: &str,
    type_name: &str,
) -> Result<Service<Req, Resp>, NodeError> {
    let fqn = node.fully_qualified_name();
    let name = Name::new(&fqn, service)
        .map_err(|e| NodeError::Config(format!("service {service}: {e}")))?;
    let server = node
        .create_server(
            ServiceMapping::Enhanced,
            &name,
            &ServiceTypeName::new("rcl_interfaces", type_name),
            service_qos(),
            service_qos(),
        )
        .map_err(|e| NodeError::Dds(format!("service {service}: {e:?}")))?;
    Ok(Service {
        server,
        // ROS 2's DDS name of a service's reply topic, as ros2-client names it
        reply_topic: format!("rr{}/{service}Reply", fqn.trim_end_matches('/')),
        held: RefCell::new(VecDeque::new()),
    })
}

impl ParamServices {
    /// Create the six services on `node` (of participant `dp`), answering from `live`.
    pub fn new(
        node: &mut Node,
        dp: DomainParticipant,
        live: Arc<LiveParams>,
    ) -> Result<ParamServices, NodeError> {
        Ok(ParamServices {
            live,
            descriptions: describe::descriptions(),
            dp,
            list: server(node, "list_parameters", "ListParameters")?,
            get: server(node, "get_parameters", "GetParameters")?,
            types: server(node, "get_parameter_types", "GetParameterTypes")?,
            set: server(node, "set_parameters", "SetParameters")?,
            set_atomic: server(node, "set_parameters_atomically", "SetParametersAtomically")?,
            describe: server(node, "describe_parameters", "DescribeParameters")?,
        })
    }

    /// Answer every pending request, and send the replies held for their clients'
    /// reply readers ([`Service`]); `node` mirrors accepted changes into ros2-client's
    /// store, which publishes them on `/parameter_events`. Returns the number of
    /// requests taken.
    pub fn poll(&self, node: &Node) -> usize {
        let readers = Readers {
            dp: &self.dp,
            cache: OnceCell::new(),
        };
        let mut n = self.list.answer(&readers, |req| self.list_response(&req));
        n += self.get.answer(&readers, |req| {
            let values = self.values(&req.names).into_iter();
            rcl::GetParametersResponse {
                values: values.map(raw::ParameterValue::from).collect(),
            }
        });
        n += self.types.answer(&readers, |req| {
            let values = self.values(&req.names).into_iter();
            rcl::GetParameterTypesResponse {
                values: values.map(|v| v.to_parameter_type() as u8).collect(),
            }
        });
        n += self.set.answer(&readers, |req| {
            // each parameter on its own, in order, as rclcpp's set_parameters
            let results = req
                .parameter
                .into_iter()
                .map(|p| self.set_all(node, vec![p]))
                .collect();
            rcl::SetParametersResponse { results }
        });
        n += self
            .set_atomic
            .answer(&readers, |req| rcl::SetParametersAtomicallyResponse {
                result: self.set_all(node, req.parameter),
            });
        n += self
            .describe
            .answer(&readers, |req| rcl::DescribeParametersResponse {
                values: self.describe_many(&req.names),
            });
        n
    }

    /// The current flat tree, by name.
    fn flat(&self) -> BTreeMap<String, ParameterValue> {
        self.live
            .current()
            .to_flat()
            .into_iter()
            .map(|(k, v)| (k, yaml_to_parameter(&v)))
            .collect()
    }

    /// Values of `names` (`NotSet` for an unknown name, as rcl answers).
    fn values(&self, names: &[String]) -> Vec<ParameterValue> {
        let flat = self.flat();
        names
            .iter()
            .map(|n| flat.get(n).cloned().unwrap_or(ParameterValue::NotSet))
            .collect()
    }

    fn list_response(&self, req: &rcl::ListParametersRequest) -> rcl::ListParametersResponse {
        let names: Vec<String> = self.flat().into_keys().collect();
        let (names, prefixes) = list(&names, &req.prefixes, req.depth);
        rcl::ListParametersResponse {
            result: rcl::ListParametersResult { names, prefixes },
        }
    }

    /// Apply `params` all or nothing; mirror the accepted ones into ros2-client's store
    /// (which publishes `/parameter_events`).
    fn set_all(&self, node: &Node, params: Vec<raw::Parameter>) -> raw::SetParametersResult {
        let changes: Vec<(String, ParameterValue)> = params
            .into_iter()
            .map(|p| (p.name, ParameterValue::from(p.value)))
            .collect();
        match self.live.apply_all(&changes) {
            Ok(()) => {
                // the value as the tree now holds it, in the parameter's own type (an
                // integer 0 given for a double parameter is the double 0.0, as
                // get_parameters then answers)
                let flat = self.flat();
                for (name, value) in changes {
                    let value = flat.get(&name).cloned().unwrap_or(value);
                    // the store's validator is LiveParams, which now holds this value:
                    // it accepts, and the store publishes the event
                    let _ = node.set_parameter(&name, value);
                }
                raw::SetParametersResult {
                    successful: true,
                    reason: String::new(),
                }
            }
            Err(reason) => raw::SetParametersResult {
                successful: false,
                reason,
            },
        }
    }

    fn describe_many(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        let flat = self.flat();
        let ranges = self.live.current().ranges();
        names
            .iter()
            .map(|name| match flat.get(name) {
                Some(v) => descriptor(
                    name,
                    v,
                    self.descriptions.get(name).map(String::as_str),
                    ranges.get(name),
                ),
                None => raw::ParameterDescriptor {
                    name: name.clone(),
                    r#type: 0,
                    description: "no such parameter".into(),
                    additional_constraints: String::new(),
                    read_only: true,
                    dynamic_typing: false,
                    floating_point_range: vec![],
                    integer_range: vec![],
                },
            })
            .collect()
    }
}

/// rcl's `ListParameters` rule (rclcpp `list_parameters`): with no prefixes, the names
/// with fewer than `depth` separators (`depth` 0: all); with prefixes, the names equal
/// to a prefix or below one within `depth` further levels. `prefixes` of the answer are
/// the distinct parents of the names returned.
pub(crate) fn list(all: &[String], prefixes: &[String], depth: u64) -> (Vec<String>, Vec<String>) {
    let dots = |s: &str| s.matches('.').count() as u64;
    let mut names = Vec::new();
    let mut parents = BTreeSet::new();
    for name in all {
        let get_all = prefixes.is_empty() && (depth == 0 || dots(name) < depth);
        let under = prefixes.iter().any(|p| {
            name == p
                || name
                    .strip_prefix(p.as_str())
                    .and_then(|rest| rest.strip_prefix('.'))
                    .is_some_and(|rest| depth == 0 || dots(rest) < depth)
        });
        if get_all || under {
            names.push(name.clone());
            if let Some(i) = name.rfind('.') {
                parents.insert(name[..i].to_string());
            }
        }
    }
    (names, parents.into_iter().collect())
}

/// A parameter's descriptor: its type, description, read-only flag (start-up-only
/// parameters) and the range its section enforces.
pub(crate) fn descriptor(
    name: &str,
    value: &ParameterValue,
    description: Option<&str>,
    range: Option<&Bound>,
) -> raw::ParameterDescriptor {
    let read_only = !runtime_settable(name);
    let mut constraints = Vec::new();
    if read_only {
        constraints
            .push("set at start-up only (--params-file or -p NAME:=VALUE); refused at run time");
    }
    let (mut fp, mut int) = (vec![], vec![]);
    let open_note;
    if let Some(b) = range {
        if b.lo_open {
            open_note = format!("must be greater than {}", b.lo);
            constraints.push(&open_note);
        }
        // ROS ranges are closed and finite: an unbounded end is the largest number
        match value {
            ParameterValue::Integer(_) | ParameterValue::IntegerArray(_) => {
                int.push(raw::IntegerRange {
                    // the smallest integer allowed: above an open bound, at a closed one
                    from_value: match (b.lo.is_finite(), b.lo_open) {
                        (false, _) => i64::MIN,
                        (true, true) => b.lo.floor() as i64 + 1,
                        (true, false) => b.lo.ceil() as i64,
                    },
                    to_value: if b.hi.is_finite() {
                        b.hi.floor() as i64
                    } else {
                        i64::MAX
                    },
                    step: 0,
                })
            }
            _ => fp.push(raw::FloatingPointRange {
                from_value: if b.lo.is_finite() { b.lo } else { -f64::MAX },
                to_value: if b.hi.is_finite() { b.hi } else { f64::MAX },
                step: 0.0,
            }),
        }
    }
    raw::ParameterDescriptor {
        name: name.to_string(),
        r#type: value.to_parameter_type() as u8,
        description: description.unwrap_or_default().to_string(),
        additional_constraints: constraints.join("; "),
        read_only,
        dynamic_typing: false,
        floating_point_range: fp,
        integer_range: int,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn list_follows_rclcpp_prefix_and_depth() {
        let all = s(&["a", "b.c", "b.d.e", "bb.f"]);
        assert_eq!(list(&all, &[], 0).0, all);
        assert_eq!(list(&all, &[], 1).0, s(&["a"]));
        assert_eq!(list(&all, &[], 2).0, s(&["a", "b.c", "bb.f"]));
        let (n, p) = list(&all, &s(&["b"]), 0);
        assert_eq!(n, s(&["b.c", "b.d.e"])); // not "bb.f"
        assert_eq!(p, s(&["b", "b.d"]));
        assert_eq!(list(&all, &s(&["b"]), 1).0, s(&["b.c"]));
    }

    #[test]
    fn descriptors_carry_range_read_only_and_description() {
        let b = Bound {
            lo: 0.1,
            hi: 10_000.0,
            lo_open: false,
        };
        let d = descriptor(
            "publish_rate",
            &ParameterValue::Double(200.0),
            Some("Hz, femur pose"),
            Some(&b),
        );
        assert!(!d.read_only);
        assert_eq!(d.r#type, 3);
        assert_eq!(d.description, "Hz, femur pose");
        assert_eq!(d.floating_point_range.len(), 1);
        assert_eq!(d.floating_point_range[0].from_value, 0.1);
        assert_eq!(d.floating_point_range[0].to_value, 10_000.0);
        let open = Bound {
            lo: 0.0,
            hi: f64::INFINITY,
            lo_open: true,
        };
        let d = descriptor(
            "contact.mesh_size",
            &ParameterValue::Double(4e-4),
            None,
            Some(&open),
        );
        assert!(d.read_only);
        assert_eq!(d.floating_point_range[0].to_value, f64::MAX);
        assert!(d.additional_constraints.contains("greater than 0"));
        assert!(d.additional_constraints.contains("start-up only"));
        // an integer above an open bound of 0 starts at 1; unbounded ends are the
        // largest numbers of their type
        let d = descriptor(
            "study.max_cycles",
            &ParameterValue::Integer(6),
            None,
            Some(&open),
        );
        assert_eq!(d.integer_range[0].from_value, 1);
        assert_eq!(d.integer_range[0].to_value, i64::MAX);
        assert!(d.floating_point_range.is_empty());
        let any = Bound {
            lo: f64::NEG_INFINITY,
            hi: 2.5,
            lo_open: false,
        };
        let d = descriptor("x", &ParameterValue::Double(0.0), None, Some(&any));
        assert_eq!(d.floating_point_range[0].from_value, -f64::MAX);
        let d = descriptor("n", &ParameterValue::Integer(0), None, Some(&any));
        assert_eq!(
            (d.integer_range[0].from_value, d.integer_range[0].to_value),
            (i64::MIN, 2)
        );
    }
}
