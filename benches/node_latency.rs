//! Benchmark of the ROS 2 node (prints figures; not a timed test). A peer in the same
//! process publishes flexion and load at 100 Hz (the built-in gait, stamped with the wall
//! clock at sending) and subscribes to the pose; the node runs at its default rates
//! (pose 200 Hz, pressures 50 Hz). Two physics are measured in turn:
//!
//! * `mock` — the spring-mass TEST DOUBLE: the node's plumbing alone;
//! * `sim` — the real physics at the default contact mesh (h = 0.4 mm), B2, ligaments.
//!
//! Printed for each: the latency from sending an input to receiving the first pose that
//! reflects it, p50 and p99, by two definitions —
//!
//! * **computed with it**: the first pose stamped after the previous input's stamp. The
//!   node never integrates past the newest input, so that pose is the first one whose
//!   integration used the new sample (loads are interpolated between samples);
//! * **at or after its stamp**: the first pose stamped at or after the input's own stamp
//!   (the whole interval up to the input integrated); this includes waiting for the next
//!   pose instant and, when that instant lies past the input, for the next input;
//!
//! and the sustained real-time factor (simulated s / wall s of the run), the physics'
//! compute capacity (simulated s / s spent in the physics), the poses received and the
//! overruns (increments that took longer than the time they simulated). Opens DDS
//! participants: run inside the namespace:
//!
//!     launch_scripts/netns.sh cargo bench --bench node_latency [-- mock|sim|rclpy]
//!
//! `rclpy` runs the real physics against a real rclpy process (rmw_fastrtps_cpp, from
//! `launch_scripts/setup_ros_venv.sh`) that publishes the inputs and subscribes to
//! every output it has message types for (`benches/rclpy_latency_peer.py`).
//!
//! `NODE_BENCH_SECONDS` sets the length of each run (default 8 s), `NODE_BENCH_MESH`
//! the contact mesh size of `sim` in metres (default 0.0004).
//!
//! **One core.** The node runs on CPU 0 alone: the thread that starts it is pinned there
//! first (the node's threads inherit it), then the peer — feeder, subscriber, stall
//! probe and their DDS threads — moves to CPU 1, as a separate rclpy tool would run
//! beside the node. (`taskset -c 0` on the whole bench would make the node share its
//! core with the peer's own polling, which a real deployment does not.)
//!
//! **Machine stalls.** A probe thread on each CPU sleeps 1 ms in a loop and records
//! every wake-up more than 2 ms late as a stall interval. The VM this runs on stalls now
//! and then for tens of milliseconds (the whole machine: the same shows in an idle Python
//! loop); every input sent during one arrives late whatever the node does. The p99 is
//! printed over all samples and, separately, over the samples whose send→receive
//! interval overlapped no stall on either CPU (with the count left out), so the node's
//! own latency and the machine's stalls can be told apart. After a stall the node must
//! also catch up the lost time, at the rate its spare capacity allows: those samples are
//! late through the node's capacity and stay in the second figure.

#[path = "../tests/support/mock_physics.rs"]
mod mock_physics;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use knee_core::gait::Gait;
use knee_io::msgs::builtin_interfaces::Time;
use knee_io::msgs::geometry_msgs::{PoseStamped, WrenchStamped};
use knee_io::msgs::std_msgs::{Float64, Header};
use knee_ros::clock::wall_now_ns;
use knee_ros::physics::NodePhysics;
use knee_ros::ros_types::{ros_default, type_name};
use knee_ros::{netns, DriverPhysics, NodeConfig};
use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions};

fn main() {
    if let Err(e) = netns::ensure_loopback_only() {
        eprintln!("node_latency: not run: {e}");
        return;
    }
    let secs: f64 = std::env::var("NODE_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8.0);
    let wanted: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a == "mock" || a == "sim" || a == "rclpy")
        .collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "node_latency: default rates (pose 200 Hz, pressure 50 Hz), inputs 100 Hz, {secs} s per run; load average {}",
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    for (k, kind) in ["mock", "sim"].iter().enumerate() {
        if !wanted.is_empty() && !wanted.iter().any(|w| w == kind) {
            continue;
        }
        run(kind, 70 + k as u16, secs);
    }
    if wanted.is_empty() || wanted.iter().any(|w| w == "rclpy") {
        run_rclpy(73, secs);
    }
}

/// The `rclpy` variant: the node with the real physics and a real rclpy process
/// (rmw_fastrtps_cpp, `.venv-ros`, or `$KNEE_SIM_ROS_PYTHON`) publishing the inputs, in
/// four runs: the peer subscribed to the pose alone or to every output it has types for
/// (`benches/rclpy_latency_peer.py`), with the node's threads all on CPU 0 (the peer on
/// CPU 1) or with `physics_cpu = 0` (the physics thread alone on CPU 0; publishing, DDS
/// and the peer on CPU 1). The physics' compute capacity of the four says whether
/// publishing to a heavy subscriber takes time from the physics.
fn run_rclpy(domain: u16, secs: f64) {
    for (k, (isolated, pose_only)) in [(false, true), (false, false), (true, true), (true, false)]
        .into_iter()
        .enumerate()
    {
        run_rclpy_once(domain + k as u16 * 2, secs, isolated, pose_only);
    }
}

fn run_rclpy_once(domain: u16, secs: f64, isolated: bool, pose_only: bool) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let py = std::env::var_os("KNEE_SIM_ROS_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| root.join(".venv-ros/bin/python"));
    if !py.exists() {
        println!(
            "[rclpy] not run: no rclpy interpreter at {} (launch_scripts/setup_ros_venv.sh)",
            py.display()
        );
        return;
    }
    let params = bench_params();
    let mesh_mm = params.sim.contact.mesh_size * 1e3;
    let physics: Box<dyn NodePhysics> =
        Box::new(DriverPhysics::new(&params.sim, None).expect("default model"));
    let mut cfg = NodeConfig::new(params);
    cfg.domain_id = domain;
    cfg.stdout_logs = false;
    let stop = cfg.stop.clone();
    let placement = if isolated {
        // the node may use both CPUs; its physics thread takes CPU 0 and moves the rest
        cfg.physics_cpu = Some(0);
        pin_to_cpus(&[0, 1]);
        "physics alone on CPU 0, the node's other threads and the peer on CPU 1"
    } else if pin_to_cpus(&[0]) {
        "node on CPU 0, peer on CPU 1"
    } else {
        "pinning failed"
    };
    let node = std::thread::spawn(move || knee_ros::run(cfg, physics));
    // the peer process inherits the spawning thread's CPU
    pin_to_cpus(&[1]);
    std::thread::sleep(Duration::from_millis(500));
    let mut cmd = std::process::Command::new(&py);
    cmd.arg(root.join("benches/rclpy_latency_peer.py"))
        .arg(format!("{secs}"))
        .env("ROS_DOMAIN_ID", domain.to_string());
    if pose_only {
        cmd.arg("--pose-only");
    }
    let out = cmd.output().expect("run the rclpy peer");
    stop.store(true, Ordering::SeqCst);
    let summary = node.join().unwrap().expect("node");
    let text = String::from_utf8_lossy(&out.stdout);
    let Ok(j) = serde_json::from_str::<serde_json::Value>(text.trim()) else {
        println!(
            "[rclpy] the peer failed: {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        return;
    };
    println!(
        "[rclpy] real physics, B2, ligaments, h = {mesh_mm} mm; rclpy (rmw_fastrtps_cpp) subscribed to {}; {placement}",
        if pose_only { "the pose alone" } else { "every output" },
    );
    println!(
        "  input -> first pose computed with it: p50 {:.2} ms, p99 {:.2} ms ({} samples, stalls not separated)",
        j["p50_ms"].as_f64().unwrap_or(f64::NAN),
        j["p99_ms"].as_f64().unwrap_or(f64::NAN),
        j["samples"]
    );
    println!(
        "  real-time factor {:.4} over the run ({:.2} s simulated in {:.2} s); physics compute capacity {:.2}x real time; poses {:.1} Hz at the peer; received {}",
        summary.simulated / summary.wall_time,
        summary.simulated,
        summary.wall_time,
        summary.simulated / summary.compute_time.max(1e-12),
        j["pose_rate_hz"].as_f64().unwrap_or(f64::NAN),
        j["counts"]
    );
}

fn run(kind: &str, domain: u16, secs: f64) {
    let params = bench_params();
    let mesh_mm = params.sim.contact.mesh_size * 1e3;
    let gait = Gait::builtin(&params.sim.gait).expect("built-in gait");
    let physics: Box<dyn NodePhysics> = match kind {
        "mock" => Box::new(mock_physics::MockPhysics::new()),
        _ => Box::new(DriverPhysics::new(&params.sim, None).expect("default model")),
    };
    let mut cfg = NodeConfig::new(params);
    cfg.domain_id = domain;
    cfg.stdout_logs = false;
    let stop = cfg.stop.clone();
    // the node on CPU 0 (its threads inherit the affinity), the peer on CPU 1
    let pinned = pin_to_cpu(0);
    let node = std::thread::spawn(move || knee_ros::run(cfg, physics));
    let peer_cpu = pinned && pin_to_cpu(1);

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

    // Inputs at 100 Hz from the built-in gait; remember (stamp, wall instant) of each.
    let sent: Arc<Mutex<Vec<(i64, Instant)>>> = Arc::new(Mutex::new(Vec::new()));
    let running = Arc::new(AtomicBool::new(true));
    let (s2, r2) = (sent.clone(), running.clone());
    let feeder = std::thread::spawn(move || {
        let start = Instant::now();
        let mut next = start;
        while r2.load(Ordering::SeqCst) {
            let ns = wall_now_ns();
            let g = gait.at(start.elapsed().as_secs_f64());
            let _ = fp.publish(Float64 { data: g.flexion });
            let mut w = WrenchStamped {
                header: Header::new(Time::from_nanos(ns), "tibia"),
                ..Default::default()
            };
            w.wrench.force = g.force.into();
            w.wrench.torque = g.moment.into();
            let _ = lp.publish(w);
            s2.lock().unwrap().push((ns, Instant::now()));
            next += Duration::from_millis(10);
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
    });
    // Stall probes, one on each CPU (the node's and the peer's): the intervals in which
    // a thread that sleeps 1 ms woke more than 2 ms late (the machine's own scheduling
    // stalls, which no node can hide). The one on CPU 0 costs the node a wake-up per ms.
    let stalls = Arc::new(Mutex::new(Vec::<(usize, Instant, Instant)>::new()));
    let probes: Vec<_> = [0usize, 1]
        .into_iter()
        .map(|cpu| {
            let (r3, s3) = (running.clone(), stalls.clone());
            std::thread::spawn(move || {
                pin_to_cpu(cpu);
                let mut prev = Instant::now();
                while r3.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(1));
                    let now = Instant::now();
                    if now - prev > Duration::from_millis(3) {
                        s3.lock()
                            .unwrap()
                            .push((cpu, prev + Duration::from_millis(1), now));
                    }
                    prev = now;
                }
            })
        })
        .collect();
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
    for p in probes {
        p.join().unwrap();
    }
    stop.store(true, Ordering::SeqCst);
    let summary = node.join().unwrap().expect("node");

    let sent = sent.lock().unwrap().clone();
    let stalls = stalls.lock().unwrap().clone();
    let stalled = |from: Instant, to: Instant| stalls.iter().any(|&(_, a, b)| a < to && b > from);
    let (mut computed, mut at_stamp) = (Vec::new(), Vec::new());
    let (mut computed_clean, mut at_stamp_clean) = (Vec::new(), Vec::new());
    // skip the first second (discovery, start-up)
    for w in sent.windows(2).skip(100) {
        let ((prev, _), (stamp, at)) = (w[0], w[1]);
        let ms = |arr: &Instant| arr.saturating_duration_since(at).as_secs_f64() * 1e3;
        if let Some((_, arr)) = arrivals.iter().find(|(s, _)| *s > prev) {
            computed.push(ms(arr));
            if !stalled(at, *arr) {
                computed_clean.push(ms(arr));
            }
        }
        if let Some((_, arr)) = arrivals.iter().find(|(s, _)| *s >= stamp) {
            at_stamp.push(ms(arr));
            if !stalled(at, *arr) {
                at_stamp_clean.push(ms(arr));
            }
        }
    }
    // real-time factor over the measured window: pose stamps advanced per wall second
    let after = arrivals
        .iter()
        .position(|(_, a)| *a >= sent.get(100).map(|s| s.1).unwrap_or(*a));
    let window_rtf = match (after.and_then(|i| arrivals.get(i)), arrivals.last()) {
        (Some(a), Some(b)) if b.1 > a.1 => (b.0 - a.0) as f64 * 1e-9 / (b.1 - a.1).as_secs_f64(),
        _ => f64::NAN,
    };
    let pct = |v: &mut Vec<f64>, p: f64| {
        v.sort_by(f64::total_cmp);
        v.get(((v.len().max(1) as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    let what = match kind {
        "mock" => "test-double physics",
        _ => "real physics, B2, ligaments",
    };
    let what = if kind == "sim" {
        format!("{what}, h = {mesh_mm} mm")
    } else {
        what.to_string()
    };
    println!(
        "[{kind}] {what}; node on CPU 0{}",
        if peer_cpu {
            ", peer on CPU 1"
        } else {
            " (pinning failed: node and peer share the CPUs)"
        }
    );
    for (name, all, clean) in [
        ("computed with it:  ", &mut computed, &mut computed_clean),
        ("at/after its stamp:", &mut at_stamp, &mut at_stamp_clean),
    ] {
        println!(
            "  input -> first pose {name} p50 {:.2} ms, p99 {:.2} ms ({} samples); outside machine stalls p50 {:.2} ms, p99 {:.2} ms ({} samples)",
            pct(all, 0.5),
            pct(all, 0.99),
            all.len(),
            pct(clean, 0.5),
            pct(clean, 0.99),
            clean.len()
        );
    }
    println!(
        "  real-time factor {:.4} over the measured window, {:.4} over the run ({:.2} s simulated in {:.2} s); physics compute capacity {:.2}x real time",
        window_rtf,
        summary.simulated / summary.wall_time,
        summary.simulated,
        summary.wall_time,
        summary.simulated / summary.compute_time.max(1e-12)
    );
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    for cpu in [0usize, 1] {
        let on: Vec<Duration> = stalls
            .iter()
            .filter(|s| s.0 == cpu)
            .map(|(_, a, b)| *b - *a)
            .collect();
        let lost: Duration = on.iter().sum();
        println!(
            "  machine stalls on CPU {cpu}: a 1 ms sleep woke > 2 ms late {} times ({} over 5 ms; worst {:.1} ms, {:.1} ms in all = {:.1} % of the run)",
            on.len(),
            on.iter().filter(|d| **d > Duration::from_millis(4)).count(),
            on.iter().map(|d| ms(*d)).fold(0.0, f64::max),
            ms(lost),
            lost.as_secs_f64() / secs * 100.0
        );
    }
    println!(
        "  poses received {} ({:.1} Hz), overruns {}; integrator steps {} accepted, {} rejected ({:.0} per simulated s)",
        arrivals.len(),
        arrivals.len() as f64 / secs,
        summary.overruns,
        summary.physics.steps.accepted,
        summary.physics.steps.rejected,
        (summary.physics.steps.accepted + summary.physics.steps.rejected) as f64
            / summary.simulated.max(1e-9)
    );
}

/// The default parameters, with `NODE_BENCH_MESH` [m] as the contact mesh size if set.
fn bench_params() -> knee_io::Params {
    let mut params = knee_io::Params::default();
    if let Some(h) = std::env::var("NODE_BENCH_MESH")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
    {
        params.sim.contact.mesh_size = h;
    }
    params
}

/// Pin the calling thread (and the threads it spawns from now on) to one CPU.
fn pin_to_cpu(cpu: usize) -> bool {
    pin_to_cpus(&[cpu])
}

/// Restrict the calling thread to `cpus`.
fn pin_to_cpus(cpus: &[usize]) -> bool {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes inside it and
    // sched_setaffinity(0, …) reads it for the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &cpu in cpus {
            libc::CPU_SET(cpu, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
}
