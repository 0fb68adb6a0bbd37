//! Interop of the ROS 2 node with a third-party DDS peer: Eclipse Cyclone DDS's Python
//! binding (tests/python/node_peer.py) publishes flexion and load and checks every
//! output. The node runs in this process with the spring-mass TEST DOUBLE physics.
//! Run inside the loopback-only namespace: `launch_scripts/netns.sh cargo test --test node_interop`.

mod support;

use std::time::Duration;

use knee_ros::netns;
use support::node::*;

#[test]
fn cyclone_peer_checks_every_output() {
    if !netns::test_guard("cyclone_peer_checks_every_output") {
        return;
    }
    let Some(py) = python_with("cyclonedds") else {
        return;
    };
    let node = RunningNode::start(config(61, &[]), MockPhysics::new());
    let (ok, out) = run_python(
        &py,
        "node_peer.py",
        &["main", "61"],
        Duration::from_secs(40),
    );
    let summary = node.finish();
    println!("{out}");
    assert!(ok, "Cyclone peer reported failures:\n{out}");
    assert!(summary.inputs.flexion_accepted >= 300, "{summary:?}");
    assert_eq!(summary.inputs.dropped_total(), 0);
    assert_eq!(summary.divergences, 0);
}

/// Inputs from best-effort writers (rclpy's `qos_profile_sensor_data`) drive the node as
/// reliable ones do: the same scenario and checks as above.
#[test]
fn cyclone_best_effort_publishers_drive_the_node() {
    if !netns::test_guard("cyclone_best_effort_publishers_drive_the_node") {
        return;
    }
    let Some(py) = python_with("cyclonedds") else {
        return;
    };
    let node = RunningNode::start(config(71, &[]), MockPhysics::new());
    let (ok, out) = run_python(
        &py,
        "node_peer.py",
        &["main", "71", "best_effort"],
        Duration::from_secs(40),
    );
    let summary = node.finish();
    println!("{out}");
    assert!(
        ok,
        "Cyclone peer (best-effort inputs) reported failures:\n{out}"
    );
    assert!(summary.inputs.flexion_accepted >= 300, "{summary:?}");
    assert!(summary.inputs.load_accepted >= 300, "{summary:?}");
}

#[test]
fn cyclone_peer_sees_bad_inputs_divergence_and_timeout_handled() {
    if !netns::test_guard("cyclone_peer_sees_bad_inputs_divergence_and_timeout_handled") {
        return;
    }
    let Some(py) = python_with("cyclonedds") else {
        return;
    };
    let node = RunningNode::start(config(62, &["input_timeout:=0.3"]), MockPhysics::new());
    let (ok, out) = run_python(
        &py,
        "node_peer.py",
        &["faults", "62"],
        Duration::from_secs(40),
    );
    let log = node.log.clone();
    let summary = node.finish();
    println!("{out}");
    assert!(ok, "Cyclone peer reported failures:\n{out}");
    // Exactly what the peer sent: NaN flexion + NaN load, flexion 3.0 and -1.0 rad,
    // a 30 kN force, a 5 kN·m moment, a load whose payload ends after its header.
    use knee_ros::input::Rejection::*;
    assert_eq!(summary.inputs.dropped(Undecodable), 1);
    assert_eq!(summary.inputs.dropped(NotFinite), 2);
    assert_eq!(summary.inputs.dropped(FlexionOutOfRange), 2);
    assert_eq!(summary.inputs.dropped(AbsurdForce), 1);
    assert_eq!(summary.inputs.dropped(AbsurdMoment), 1);
    assert_eq!(summary.inputs.dropped(WrongFrame), 1);
    assert!(summary.divergences >= 1);
    // One reset per divergence, plus the one that starts the physics at the first input.
    assert_eq!(
        log.lock().unwrap().resets.len() as u64,
        summary.divergences + 1
    );
}

/// The parameter services, called by a client on a third-party DDS (Cyclone's Python
/// binding) in the request framing of ROS 2's default RMW (tests/python/node_param_peer.py).
#[test]
fn cyclone_client_lists_gets_and_sets_parameters() {
    if !netns::test_guard("cyclone_client_lists_gets_and_sets_parameters") {
        return;
    }
    let Some(py) = python_with("cyclonedds") else {
        return;
    };
    let node = RunningNode::start(config(70, &[]), MockPhysics::new());
    let (ok, out) = run_python(
        &py,
        "node_param_peer.py",
        &["70", "knee_sim"],
        Duration::from_secs(60),
    );
    let log = node.log.clone();
    node.finish();
    println!("{out}");
    assert!(ok, "Cyclone parameter client reported failures:\n{out}");
    // Neither change reached the physics: publish_rate is the node's, the mesh size
    // was refused (the peer read it back unchanged).
    let log = log.lock().unwrap();
    assert!(log.frictions.is_empty(), "{:?}", log.frictions);
    assert_eq!(log.coarsened, 0);
}
