//! TEST DOUBLE — not the knee simulation. A spring–mass–damper "femur" that implements
//! `NodePhysics` so the node's plumbing can be tested and benchmarked before (and
//! independently of) the real physics.
//!
//! Model (SI): the femur origin x obeys `m·ẍ = F_load + F_spring + F_damp`,
//! `F_spring = −k·(x − x0)` (the "contact": the insert pushes back), `F_damp = −c·ẋ`,
//! integrated with semi-implicit Euler at a fixed step `dt`. Its orientation is the
//! prescribed flexion `R = R_z(φ)`, angular velocity `φ̇·ẑ`. The "contact force" on
//! the femur is the spring force, split equally between the condyles; the "friction"
//! is `(−μ_c·|F_spring,y|, 0, 0)` with μ_c the `friction.mu_c` parameter (so a
//! parameter change is visible on /knee/friction). A load step of ΔF along −y moves
//! the femur by ΔF/k along −y at rest.
//!
//! Test hooks: a load force with x component above `diverge_above_fx` makes
//! `advance_to` return `Error::Diverged`; `cost_per_step` burns CPU per step to
//! emulate slow physics; every `cycle` seconds a wear snapshot is reported.

#![allow(dead_code)]

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use knee_sim::node::physics::*;
use knee_sim::{Error, Result};
use nalgebra::{UnitQuaternion, Vector3};

/// What the test double saw (shared with the test).
#[derive(Debug, Default, Clone)]
pub struct MockLog {
    pub parameters: Vec<(String, serde_yaml_ng::Value)>,
    pub resets: Vec<f64>,
    pub coarsened: u32,
    pub advances: u64,
}

pub struct MockPhysics {
    pub mass: f64,
    pub k: f64,
    pub c: f64,
    pub dt: f64,
    pub x0: Vector3<f64>,
    pub mu_c: f64,
    pub diverge_above_fx: f64,
    pub cost_per_step: Duration,
    pub cycle: f64,
    pub mesh_sizes: Vec<f64>,
    t: f64,
    x: Vector3<f64>,
    v: Vector3<f64>,
    phi: FlexionState,
    steps: u64,
    mesh: usize,
    cycles_done: u64,
    pub log: Arc<Mutex<MockLog>>,
}

impl MockPhysics {
    /// m = 7.5 kg, k = 1e6 N/m, c = 2·sqrt(k·m) (critical), dt = 1e-4 s, rest at
    /// (0, 0.02, 0) m, wear snapshot every 1 s.
    pub fn new() -> MockPhysics {
        let mass: f64 = 7.5;
        let k: f64 = 1.0e6;
        let x0 = Vector3::new(0.0, 0.02, 0.0);
        MockPhysics {
            mass,
            k,
            c: 2.0 * (k * mass).sqrt(),
            dt: 1e-4,
            x0,
            mu_c: 0.065,
            diverge_above_fx: 9_000.0,
            cost_per_step: Duration::ZERO,
            cycle: 1.0,
            mesh_sizes: vec![0.0002, 0.0004, 0.0006],
            t: 0.0,
            x: x0,
            v: Vector3::zeros(),
            phi: FlexionState::default(),
            steps: 0,
            mesh: 0,
            cycles_done: 0,
            log: Arc::new(Mutex::new(MockLog::default())),
        }
    }

    fn spring(&self) -> Vector3<f64> {
        -self.k * (self.x - self.x0)
    }
}

impl NodePhysics for MockPhysics {
    fn time(&self) -> f64 {
        self.t
    }

    fn advance_to(&mut self, t: f64, input: &dyn InputSource) -> Result<()> {
        self.log.lock().unwrap().advances += 1;
        while self.t < t - 1e-12 {
            let h = self.dt.min(t - self.t);
            let load = input.load(self.t);
            if load.force.x > self.diverge_above_fx {
                return Err(Error::Diverged {
                    t: self.t,
                    message: format!("test double: load F_x = {} N", load.force.x),
                });
            }
            let a = (load.force + self.spring() - self.c * self.v) / self.mass;
            self.v += a * h;
            self.x += self.v * h;
            self.t += h;
            self.steps += 1;
            if !self.cost_per_step.is_zero() {
                let until = Instant::now() + self.cost_per_step / (self.mesh as u32 + 1);
                while Instant::now() < until {
                    std::hint::spin_loop();
                }
            }
        }
        self.t = t;
        self.phi = input.flexion(t);
        Ok(())
    }

    fn snapshot(&mut self, with_pressures: bool) -> Snapshot {
        let f = self.spring();
        let half = CondyleSnapshot {
            force: f / 2.0,
            moment: Vector3::zeros(),
            area: 1e-4,
            max_pressure: f.norm() / 2.0 / 1e-4 * 1.5,
            centre_of_pressure: Vector3::zeros(),
            node_count: 4,
        };
        let mut med = half;
        med.centre_of_pressure = Vector3::new(0.0, 0.0, -0.02);
        let mut lat = half;
        lat.centre_of_pressure = Vector3::new(0.0, 0.0, 0.02);
        let nodes = if with_pressures {
            (0..8)
                .map(|i| ContactNode {
                    position: [0.001 * i as f32, 0.0, if i < 4 { -0.02 } else { 0.02 }],
                    pressure: (f.norm() / 8.0 / 2.5e-5) as f32,
                    condyle: if i < 4 { 0 } else { 1 },
                })
                .collect()
        } else {
            Vec::new()
        };
        Snapshot {
            t: self.t,
            position: self.x,
            orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.phi.angle),
            q: [self.phi.angle, 0.0, 0.0],
            linear_velocity: self.v,
            angular_velocity: Vector3::new(0.0, 0.0, self.phi.rate),
            condyles: [med, lat],
            friction_force: Vector3::new(-self.mu_c * f.y.abs(), 0.0, 0.0),
            friction_moment: Vector3::zeros(),
            contact_nodes: nodes,
            flexion_moment: 0.0,
        }
    }

    fn completed_cycle(&mut self) -> Option<WearSnapshot> {
        let done = (self.t / self.cycle).floor() as u64;
        if done <= self.cycles_done {
            return None;
        }
        self.cycles_done = done;
        let c = done as f64;
        Some(WearSnapshot {
            cycles: c,
            methods: [WearMethodSnapshot {
                max_linear_medial: 1e-9 * c,
                max_linear_lateral: 2e-9 * c,
                volumetric: 1e-12 * c,
            }; 3],
            max_creep: 3e-9 * c,
            nodes: vec![
                DamagedNode {
                    position: [0.0, 0.0, -0.02],
                    wear: [1e-9 * c as f32; 3],
                    creep: 3e-9 * c as f32,
                },
                DamagedNode {
                    position: [0.0, 0.0, 0.02],
                    wear: [2e-9 * c as f32; 3],
                    creep: 1e-9 * c as f32,
                },
            ],
        })
    }

    fn reset(&mut self, t: f64) {
        self.t = t;
        self.x = self.x0;
        self.v = Vector3::zeros();
        self.log.lock().unwrap().resets.push(t);
    }

    fn set_parameter(&mut self, name: &str, value: &serde_yaml_ng::Value) -> Result<()> {
        if name == "friction.mu_c" {
            self.mu_c = value.as_f64().unwrap_or(self.mu_c);
        }
        self.log
            .lock()
            .unwrap()
            .parameters
            .push((name.to_string(), value.clone()));
        Ok(())
    }

    fn coarsen(&mut self) -> bool {
        if self.mesh + 1 < self.mesh_sizes.len() {
            self.mesh += 1;
            self.log.lock().unwrap().coarsened += 1;
            true
        } else {
            false
        }
    }

    fn stats(&self) -> PhysicsStats {
        PhysicsStats {
            accepted_steps: self.steps,
            rejected_steps: 0,
            min_step_hits: 0,
            last_step: self.dt,
            mesh_size: self.mesh_sizes[self.mesh],
        }
    }

    fn surfaces(&self) -> Vec<Surface> {
        vec![
            Surface {
                name: "tibial_insert".into(),
                frame_id: "tibia".into(),
                triangles: vec![[[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.0, 0.01]]],
                color: [0.9, 0.9, 0.8, 1.0],
            },
            Surface {
                name: "femoral_component".into(),
                frame_id: "femur".into(),
                triangles: vec![[[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0]]; 2],
                color: [0.7, 0.7, 0.75, 1.0],
            },
        ]
    }
}
