//! The node's ROS 2 parameter services, called by a ros2-client peer (a separate DDS
//! participant in this process): rcl_interfaces services from raw Cyclone DDS would need
//! the RMW's request-id framing, so these use ros2-client's service client; the topic
//! interop with a third-party peer is in node_interop.rs. The node runs the spring-mass
//! TEST DOUBLE physics. Run inside the loopback-only namespace.

mod support;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::FutureExt;
use knee_io::msgs::geometry_msgs::{PoseStamped, WrenchStamped};
use knee_io::msgs::knee_sim_msgs::ContactState;
use knee_io::msgs::std_msgs::{Float64, Header};
use knee_ros::netns;
use knee_ros::ros_types::{ros_default, type_name};
use ros2_client::rcl_interfaces::*;
use ros2_client::{
    qos::History, Context, ContextOptions, Name, Node, NodeName, NodeOptions, Parameter,
    ParameterValue, QosProfile, ServiceMapping, ServiceTypeName,
};
use support::node::*;

fn with_timeout<T>(f: impl std::future::Future<Output = T>, secs: u64) -> Option<T> {
    let (tx, rx) = futures::channel::oneshot::channel::<()>();
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_secs(secs));
        let _ = tx.send(());
    });
    futures::executor::block_on(async {
        futures::select! {
            v = f.fuse() => Some(v),
            _ = rx.fuse() => None,
        }
    })
}

struct Peer {
    node: Node,
}

impl Peer {
    fn call<Req, Resp>(&mut self, service: &str, ty: &str, req: Req) -> Resp
    where
        Req: ros2_client::Message + Clone + 'static,
        Resp: ros2_client::Message + 'static,
    {
        let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
        let client = self
            .node
            .create_client::<Req, Resp>(
                ServiceMapping::Enhanced,
                &Name::new("/knee_sim", service).unwrap(),
                &ServiceTypeName::new("rcl_interfaces", ty),
                qos.clone(),
                qos,
            )
            .unwrap();
        let node = &self.node;
        with_timeout(client.wait_for_service(node), 20)
            .unwrap_or_else(|| panic!("{service}: no server matched within 20 s"));
        // The other side's match lags this one's: give it time before the first call
        // (with this, 0 of 28 runs needed a retry; without, 2 of 18 did).
        std::thread::sleep(Duration::from_millis(300));
        // `wait_for_service` only sees this side of discovery: the server may not have
        // discovered this fresh client's response reader yet. The node holds such a
        // reply until it has (the test below checks it); the calls here are idempotent
        // and retried all the same, and a node that never answers still fails after
        // 4 attempts.
        for attempt in 1..=4 {
            match with_timeout(client.async_call_service(req.clone()), 5) {
                Some(r) => return r.unwrap_or_else(|e| panic!("{service}: {e:?}")),
                None => eprintln!("{service}: no reply within 5 s (attempt {attempt} of 4)"),
            }
        }
        panic!("{service}: no response to 4 attempts of 5 s each")
    }

    fn set(&mut self, name: &str, value: ParameterValue) -> (bool, String) {
        let r: SetParametersResponse = self.call(
            "set_parameters",
            "SetParameters",
            SetParametersRequest {
                parameter: vec![Parameter {
                    name: name.into(),
                    value,
                }
                .into()],
            },
        );
        (r.results[0].successful, r.results[0].reason.clone())
    }
}

fn rate_of<M: 'static + serde::de::DeserializeOwned>(
    sub: &ros2_client::Subscription<M>,
    secs: f64,
) -> f64 {
    while sub.take().ok().flatten().is_some() {}
    let start = Instant::now();
    let mut n = 0;
    while start.elapsed().as_secs_f64() < secs {
        match sub.take() {
            Ok(Some(_)) => n += 1,
            _ => std::thread::sleep(Duration::from_micros(300)),
        }
    }
    n as f64 / secs
}

#[test]
fn parameter_services_list_get_set_and_reject() {
    if !netns::test_guard("parameter_services_list_get_set_and_reject") {
        return;
    }
    let node = RunningNode::start(config(63, &[]), MockPhysics::new());
    let ctx = Context::with_options(ContextOptions::new().domain_id(63)).unwrap();
    let mut peer_node = ctx
        .new_node(
            NodeName::new("/", "param_peer").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let spinner = peer_node.spinner().unwrap();
    std::thread::spawn(move || futures::executor::block_on(spinner.spin()));

    // Inputs at 100 Hz so the node runs.
    let q = ros_default();
    let ft = peer_node
        .create_topic(
            &Name::parse("/knee/flexion_angle").unwrap(),
            type_name::<Float64>(),
            &q,
        )
        .unwrap();
    let lt = peer_node
        .create_topic(
            &Name::parse("/knee/femur_load").unwrap(),
            type_name::<WrenchStamped>(),
            &q,
        )
        .unwrap();
    let fp = peer_node
        .create_publisher::<Float64>(&ft, Some(q.clone()))
        .unwrap();
    let lp = peer_node
        .create_publisher::<WrenchStamped>(&lt, Some(q.clone()))
        .unwrap();
    let feeding = Arc::new(AtomicBool::new(true));
    let f2 = feeding.clone();
    let feeder = std::thread::spawn(move || {
        while f2.load(Ordering::SeqCst) {
            let _ = fp.publish(Float64 { data: 0.4 });
            let mut w = WrenchStamped {
                header: Header::new(
                    knee_io::msgs::builtin_interfaces::Time::from_nanos(
                        knee_ros::clock::wall_now_ns(),
                    ),
                    "tibia",
                ),
                ..Default::default()
            };
            w.wrench.force.y = -800.0;
            let _ = lp.publish(w);
            std::thread::sleep(Duration::from_millis(10));
        }
    });
    let sub = |peer: &mut Node, topic: &str| {
        let t = peer
            .create_topic(&Name::parse(topic).unwrap(), type_name::<PoseStamped>(), &q)
            .unwrap();
        peer.create_subscription::<PoseStamped>(&t, Some(q.clone()))
            .unwrap()
    };
    let poses = sub(&mut peer_node, "/knee/femur_pose");
    let ct = peer_node
        .create_topic(
            &Name::parse("/knee/contact").unwrap(),
            type_name::<ContactState>(),
            &q,
        )
        .unwrap();
    let contacts = peer_node
        .create_subscription::<ContactState>(&ct, Some(q.clone()))
        .unwrap();
    let frt = peer_node
        .create_topic(
            &Name::parse("/knee/friction").unwrap(),
            type_name::<WrenchStamped>(),
            &q,
        )
        .unwrap();
    let frictions = peer_node
        .create_subscription::<WrenchStamped>(&frt, Some(q.clone()))
        .unwrap();
    let mut peer = Peer { node: peer_node };

    // Every parameter of Params is declared and listed.
    let list: ListParametersResponse = peer.call(
        "list_parameters",
        "ListParameters",
        ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        },
    );
    for (name, _) in knee_io::Params::default().to_flat() {
        assert!(
            list.result.names.contains(&name),
            "{name} not listed: {:?}",
            list.result.names
        );
    }
    let got: GetParametersResponse = peer.call(
        "get_parameters",
        "GetParameters",
        GetParametersRequest {
            names: vec![
                "publish_rate".into(),
                "friction.model".into(),
                "body.inertia".into(),
            ],
        },
    );
    let vals: Vec<ParameterValue> = got.values.into_iter().map(ParameterValue::from).collect();
    assert_eq!(vals[0], ParameterValue::Double(200.0));
    assert_eq!(vals[1], ParameterValue::String("B2".into()));
    assert_eq!(
        vals[2],
        ParameterValue::DoubleArray(vec![0.4516, 0.0213, 0.4516])
    );

    // publish_rate takes effect: 200 Hz, then 50 Hz.
    std::thread::sleep(Duration::from_millis(500));
    let r200 = rate_of(&poses, 1.0);
    assert!(
        (160.0..=240.0).contains(&r200),
        "pose rate {r200} Hz, expected 200"
    );
    assert_eq!(
        peer.set("publish_rate", ParameterValue::Double(50.0)),
        (true, String::new())
    );
    std::thread::sleep(Duration::from_millis(300));
    let r50 = rate_of(&poses, 1.0);
    assert!(
        (40.0..=60.0).contains(&r50),
        "pose rate {r50} Hz after publish_rate:=50"
    );

    // friction.mu_c reaches the physics: friction.x = -mu_c * contact force y.
    assert!(peer.set("friction.mu_c", ParameterValue::Double(0.2)).0);
    std::thread::sleep(Duration::from_millis(300));
    while contacts.take().ok().flatten().is_some() {}
    while frictions.take().ok().flatten().is_some() {}
    std::thread::sleep(Duration::from_millis(200));
    let mut last_c = None;
    let mut last_f = None;
    while let Ok(Some((c, _))) = contacts.take() {
        last_c = Some(c);
    }
    while let Ok(Some((f, _))) = frictions.take() {
        last_f = Some(f);
    }
    let (c, f) = (last_c.expect("contact"), last_f.expect("friction"));
    let n = c.medial.force.y + c.lateral.force.y;
    assert!((n - 800.0).abs() < 5.0, "contact force {n} N");
    assert!(
        (f.wrench.force.x + 0.2 * n).abs() < 2.0,
        "friction {} N, expected {}",
        f.wrench.force.x,
        -0.2 * n
    );

    // Rejected with a reason: not run-time settable, out of range, unknown model,
    // wrong type.
    let (ok, why) = peer.set("contact.mesh_size", ParameterValue::Double(0.0003));
    assert!(
        !ok && why.contains("cannot change while the node runs"),
        "{why}"
    );
    let (ok, why) = peer.set("friction.mu_c", ParameterValue::Double(-1.0));
    assert!(!ok && why.contains("out of range"), "{why}");
    let (ok, why) = peer.set("friction.model", ParameterValue::String("A9".into()));
    assert!(!ok && why.contains("A9"), "{why}");
    let (ok, _) = peer.set("publish_rate", ParameterValue::String("fast".into()));
    assert!(!ok);
    let (ok, why) = peer.set("no_such.parameter", ParameterValue::Double(1.0));
    assert!(!ok, "{why}");
    let got: GetParametersResponse = peer.call(
        "get_parameters",
        "GetParameters",
        GetParametersRequest {
            names: vec![
                "publish_rate".into(),
                "friction.mu_c".into(),
                "contact.mesh_size".into(),
            ],
        },
    );
    let vals: Vec<ParameterValue> = got.values.into_iter().map(ParameterValue::from).collect();
    assert_eq!(
        vals,
        [
            ParameterValue::Double(50.0),
            ParameterValue::Double(0.2),
            ParameterValue::Double(0.0004)
        ]
    );

    feeding.store(false, Ordering::SeqCst);
    feeder.join().unwrap();
    let log = node.log.clone();
    node.finish();
    // The physics received the friction change (and only it: publish_rate is the
    // node's), the refused mesh size never.
    let seen: Vec<f64> = log
        .lock()
        .unwrap()
        .frictions
        .iter()
        .map(|f| f.mu_c)
        .collect();
    assert_eq!(seen, [0.2]);
}

/// A client whose reply reader the node discovers only after its request (a fresh
/// `ros2 param get` whose first request wins the race with its own endpoints'
/// discovery) still gets its reply: the node holds it until that reader is known.
/// Raw DDS endpoints (rustdds, as ros2-client maps a service) so the reply reader can
/// be created 1.5 s after the request was taken; a reply written at once, before the
/// reader existed, is never delivered to it (volatile), and this test then fails.
#[test]
fn a_reply_waits_for_the_clients_reply_reader_created_after_its_request() {
    use ros2_client::dds::rustdds::{
        policy, CDRDeserializerAdapter, CDRSerializerAdapter, QosPolicyBuilder, TopicKind,
    };
    if !netns::test_guard("a_reply_waits_for_the_clients_reply_reader_created_after_its_request") {
        return;
    }
    let _node = RunningNode::start(config(86, &[]), MockPhysics::new());
    let ctx = Context::with_options(ContextOptions::new().domain_id(86)).unwrap();
    let dp = ctx.domain_participant();
    // rcl's service QoS: reliable, volatile, keep-last 10
    let qos = QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::dds::rustdds::Duration::from_millis(100),
        })
        .durability(policy::Durability::Volatile)
        .history(policy::History::KeepLast { depth: 10 })
        .build();
    let rq = dp
        .create_topic(
            "rq/knee_sim/get_parametersRequest".into(),
            "rcl_interfaces::srv::dds_::GetParameters_Request_".into(),
            &qos,
            TopicKind::NoKey,
        )
        .unwrap();
    let rr = dp
        .create_topic(
            "rr/knee_sim/get_parametersReply".into(),
            "rcl_interfaces::srv::dds_::GetParameters_Response_".into(),
            &qos,
            TopicKind::NoKey,
        )
        .unwrap();
    let publisher = dp.create_publisher(&qos).unwrap();
    let writer = publisher
        .create_datawriter_no_key::<GetParametersRequest, CDRSerializerAdapter<GetParametersRequest>>(
            &rq,
            None,
        )
        .unwrap();
    let t0 = Instant::now();
    let server_known = || {
        dp.discovered_readers()
            .iter()
            .any(|r| r.subscription_topic_data.topic_name == "rq/knee_sim/get_parametersRequest")
    };
    while !server_known() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the node's get_parameters server was not discovered within 20 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // let the node discover the request writer too, so that the request is taken now
    std::thread::sleep(Duration::from_millis(500));
    writer
        .write(
            GetParametersRequest {
                names: vec!["publish_rate".into()],
            },
            None,
        )
        .unwrap();
    // the node takes the request within milliseconds; its reply has no reader yet
    std::thread::sleep(Duration::from_millis(1500));
    let subscriber = dp.create_subscriber(&qos).unwrap();
    let mut reader = subscriber
        .create_datareader_no_key::<GetParametersResponse, CDRDeserializerAdapter<GetParametersResponse>>(
            &rr,
            None,
        )
        .unwrap();
    let t1 = Instant::now();
    let reply = loop {
        if let Ok(Some(s)) = reader.take_next_sample() {
            break s.into_value();
        }
        assert!(
            t1.elapsed() < Duration::from_secs(10),
            "no reply within 10 s of the reply reader's creation"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(reply.values.len(), 1, "{reply:?}");
    assert_eq!(reply.values[0].double_value, 200.0, "{reply:?}");
    eprintln!(
        "reply {:.3} s after the reader was created",
        t1.elapsed().as_secs_f64()
    );
}
