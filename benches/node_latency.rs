//! Benchmark of the ROS 2 node's plumbing (prints figures; not a timed test):
//! latency from an input message to the first pose reflecting it (a pose whose stamp is
//! at or after the input's stamp), p50 and p99, and the sustained real-time factor at
//! the default rates. The physics is the spring-mass TEST DOUBLE (the real physics'
//! cost comes on top). Opens DDS participants: run inside the namespace:
//!
//!     launch_scripts/netns.sh cargo bench --bench node_latency
//!
//! Pin to one core with `taskset -c 0` in front of cargo for the one-core figure.

#[path = "../tests/common/mock_physics.rs"]
mod mock_physics;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use knee_sim::msgs::builtin_interfaces::Time;
use knee_sim::msgs::geometry_msgs::{PoseStamped, WrenchStamped};
use knee_sim::msgs::std_msgs::{Float64, Header};
use knee_sim::node::clock::wall_now_ns;
use knee_sim::node::ros_types::{ros_default, type_name};
use knee_sim::node::{netns, NodeConfig};
use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions};

fn main() {
    if let Err(e) = netns::ensure_loopback_only() {
        eprintln!("node_latency: not run: {e}");
        return;
    }
    let secs: f64 = std::env::var("NODE_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6.0);
    let domain = 70;
    let mut cfg = NodeConfig::new(knee_sim::Params::default());
    cfg.domain_id = domain;
    cfg.stdout_logs = false;
    let stop = cfg.stop.clone();
    let node = std::thread::spawn(move || {
        knee_sim::node::run(cfg, Box::new(mock_physics::MockPhysics::new()))
    });

    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut peer = ctx
        .new_node(
            NodeName::new("/", "bench_peer").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let sp = peer.spinner().unwrap();
    std::thread::spawn(move || futures::executor::block_on(sp.spin()));
    let q = ros_default();
    let topic = |p: &mut ros2_client::Node, n: &str, t| {
        p.create_topic(&Name::parse(n).unwrap(), t, &q).unwrap()
    };
    let ft = topic(&mut peer, "/knee/flexion_angle", type_name::<Float64>());
    let lt = topic(&mut peer, "/knee/femur_load", type_name::<WrenchStamped>());
    let pt = topic(&mut peer, "/knee/femur_pose", type_name::<PoseStamped>());
    let fp = peer
        .create_publisher::<Float64>(&ft, Some(q.clone()))
        .unwrap();
    let lp = peer
        .create_publisher::<WrenchStamped>(&lt, Some(q.clone()))
        .unwrap();
    let poses = peer
        .create_subscription::<PoseStamped>(&pt, Some(q.clone()))
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));

    // Inputs at 100 Hz; remember (stamp, wall instant) of each load.
    let sent: Arc<Mutex<Vec<(i64, Instant)>>> = Arc::new(Mutex::new(Vec::new()));
    let running = Arc::new(AtomicBool::new(true));
    let (s2, r2) = (sent.clone(), running.clone());
    let feeder = std::thread::spawn(move || {
        let mut next = Instant::now();
        while r2.load(Ordering::SeqCst) {
            let ns = wall_now_ns();
            let _ = fp.publish(Float64 { data: 0.4 });
            let mut w = WrenchStamped {
                header: Header::new(Time::from_nanos(ns), "tibia"),
                ..Default::default()
            };
            w.wrench.force.y = -800.0;
            let _ = lp.publish(w);
            s2.lock().unwrap().push((ns, Instant::now()));
            next += Duration::from_millis(10);
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
    });
    let mut arrivals: Vec<(i64, Instant)> = Vec::new();
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        match poses.take() {
            Ok(Some((p, _))) => arrivals.push((p.header.stamp.as_nanos(), Instant::now())),
            _ => std::thread::sleep(Duration::from_micros(100)),
        }
    }
    running.store(false, Ordering::SeqCst);
    feeder.join().unwrap();
    stop.store(true, Ordering::SeqCst);
    let summary = node.join().unwrap().expect("node");

    let sent = sent.lock().unwrap().clone();
    let mut lat: Vec<f64> = Vec::new();
    for (stamp, at) in sent.iter().skip(50) {
        if let Some((_, arr)) = arrivals.iter().find(|(s, _)| s >= stamp) {
            lat.push(arr.duration_since(*at).as_secs_f64() * 1e3);
        }
    }
    lat.sort_by(f64::total_cmp);
    let pct = |p: f64| lat[((lat.len() as f64 - 1.0) * p).round() as usize];
    println!("node_latency (test-double physics, default rates: pose 200 Hz, pressure 50 Hz; inputs 100 Hz)");
    println!(
        "  input -> first pose reflecting it: p50 {:.2} ms, p99 {:.2} ms ({} samples)",
        pct(0.5),
        pct(0.99),
        lat.len()
    );
    println!(
        "  sustained real-time factor {:.4} ({:.2} s simulated in {:.2} s); physics compute capacity {:.0}x real time",
        summary.sim_time / summary.wall_time,
        summary.sim_time,
        summary.wall_time,
        summary.sim_time / summary.compute_time.max(1e-12)
    );
    println!(
        "  poses received {} ({:.1} Hz), overruns {}",
        arrivals.len(),
        arrivals.len() as f64 / secs,
        summary.overruns
    );
}
