//! The simulation behind the node: [`NodePhysics`] for [`Simulation`], and the
//! conversions from the simulation's state to the node's plain data ([`snapshot`],
//! [`wear_snapshot`]) that `simulate --out` uses too, so a recorded offline run holds
//! exactly what the node publishes.
//!
//! Cycles: wear accumulates over windows of `gait.cycle_duration` seconds of simulation
//! time (the gait cycle of the input); after each window the damage is computed,
//! extrapolated to `wear.cycles`, and offered once by
//! [`NodePhysics::completed_cycle`].

use super::physics::{
    CondyleSnapshot, ContactNode as NodeContact, DamagedNode, FlexionState, InputSource,
    NodePhysics, PhysicsStats, Snapshot, Surface, WearMethodSnapshot, WearSnapshot,
};
use crate::dynamics::Wrench;
use crate::error::Result;
use crate::friction::Friction;
use crate::geometry::Implant;
use crate::kinematics;
use crate::sim::{ContactNode, Input, Simulation};
use crate::wear::{self, CycleDamage, NodeAccumulator, WearNode};
use crate::Params;

/// The node's inputs seen as the simulation's [`Input`].
struct Adapter<'a>(&'a dyn InputSource);

impl Input for Adapter<'_> {
    fn flexion(&self, t: f64) -> (f64, f64, f64) {
        let FlexionState {
            angle,
            rate,
            acceleration,
        } = self.0.flexion(t);
        (angle, rate, acceleration)
    }
    fn load(&self, t: f64) -> Wrench {
        let l = self.0.load(t);
        Wrench {
            force: l.force,
            moment: l.moment,
        }
    }
}

/// The simulation's state as the node publishes it. Evaluate the pipeline first
/// (`sim.evaluate`) so contact and forces belong to the current state.
pub fn snapshot(sim: &Simulation, with_pressures: bool) -> Snapshot {
    let s = &sim.state;
    let (q, qd) = (s.q(), s.qd());
    let d = &sim.data;
    let condyle = |i: usize| {
        let c = &d.condyles[i];
        CondyleSnapshot {
            force: c.force,
            moment: c.moment,
            area: c.area,
            max_pressure: c.max_pressure,
            centre_of_pressure: c.centre_of_pressure,
            node_count: c.nodes as u32,
        }
    };
    let mut contact_nodes = Vec::new();
    if with_pressures {
        if let Some(c) = &sim.contact {
            c.for_each_contact(&mut |n: &ContactNode| {
                contact_nodes.push(NodeContact {
                    position: n.position.map(|v| v as f32).into(),
                    pressure: n.pressure as f32,
                    condyle: n.condyle,
                })
            });
        }
    }
    Snapshot {
        t: s.t,
        position: s.x(),
        orientation: kinematics::quaternion(&q),
        q: q.into(),
        linear_velocity: s.xd(),
        angular_velocity: kinematics::omega_global(&q, &qd),
        condyles: [condyle(0), condyle(1)],
        friction_force: d.friction.force,
        friction_moment: d.friction.moment,
        contact_nodes,
        flexion_moment: d.acc.flexion_moment,
    }
}

/// Damage of one cycle extrapolated to `cycles` cycles, as the node publishes it.
pub fn wear_snapshot(cycles: f64, nodes: &[WearNode], d: &CycleDamage) -> WearSnapshot {
    let methods = std::array::from_fn(|i| {
        let m = &d.methods[i];
        WearMethodSnapshot {
            max_linear_medial: m.medial_max_per_cycle * cycles,
            max_linear_lateral: m.lateral_max_per_cycle * cycles,
            volumetric: m.volume_per_cycle * cycles,
        }
    });
    let damaged = nodes
        .iter()
        .zip(&d.nodes)
        .filter(|(_, dm)| dm.depth_per_cycle.iter().any(|w| *w > 0.0) || dm.creep > 0.0)
        .map(|(n, dm)| DamagedNode {
            position: n.position.map(|v| v as f32).into(),
            wear: dm.depth_per_cycle.map(|w| (w * cycles) as f32),
            creep: dm.creep as f32,
        })
        .collect();
    WearSnapshot {
        cycles,
        methods,
        max_creep: d.max_creep[0].max(d.max_creep[1]),
        nodes: damaged,
    }
}

/// Mesh sizes the `coarsen` overrun policy steps through [m].
pub const MESH_LADDER: [f64; 3] = [0.0002, 0.0004, 0.0006];

/// The simulation as the node's physics.
pub struct SimPhysics {
    sim: Simulation,
    params: Params,
    cycle_start: f64,
    pending: Option<WearSnapshot>,
    surfaces: Vec<Surface>,
    /// The state the model was built in (femur above its resting place), restored by
    /// [`NodePhysics::reset`].
    initial: [f64; crate::sim::DIM],
    /// Settle the femur on the insert under the first input of the next increment.
    needs_rest: bool,
}

impl SimPhysics {
    /// Build the simulation the parameters describe, resting on the insert.
    pub fn new(params: &Params) -> Result<SimPhysics> {
        let sim = Simulation::from_params(params)?;
        let implant = Implant::from_params(params)?;
        let soup = |m: &crate::geometry::Mesh| {
            m.facets()
                .map(|f| f.map(|p| [p.x as f32, p.y as f32, p.z as f32]))
                .collect::<Vec<_>>()
        };
        let surfaces = vec![
            Surface {
                name: "femoral_component".into(),
                frame_id: "femur".into(),
                triangles: soup(&implant.femur),
                color: [0.8, 0.8, 0.85, 1.0],
            },
            Surface {
                name: "tibial_insert".into(),
                frame_id: "tibia".into(),
                triangles: soup(&implant.insert),
                color: [0.95, 0.95, 0.8, 1.0],
            },
        ];
        Ok(SimPhysics {
            initial: sim.state.y,
            sim,
            params: params.clone(),
            cycle_start: 0.0,
            pending: None,
            surfaces,
            needs_rest: true,
        })
    }

    /// The simulation inside.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    fn end_cycle(&mut self) {
        let d = wear::cycle_damage(
            &self.sim.state.wear,
            &self.sim.wear_nodes,
            &self.params.wear,
        );
        for a in self.sim.state.wear.iter_mut() {
            *a = NodeAccumulator::default();
        }
        self.pending = Some(wear_snapshot(
            self.params.wear.cycles,
            &self.sim.wear_nodes,
            &d,
        ));
    }
}

impl NodePhysics for SimPhysics {
    fn time(&self) -> f64 {
        self.sim.state.t
    }

    fn advance_to(&mut self, t: f64, input: &dyn InputSource) -> Result<()> {
        let inp = Adapter(input);
        if self.needs_rest {
            // first call after construction or a reset: rest on the insert under the
            // first input
            self.sim.rest_on_insert(&inp)?;
            self.needs_rest = false;
        }
        let cycle = self.params.gait.cycle_duration;
        while self.sim.state.t < t {
            let boundary = self.cycle_start + cycle;
            let target = t.min(boundary);
            self.sim.advance_to(&inp, target)?;
            if self.sim.state.t >= boundary - 1e-12 {
                self.end_cycle();
                self.cycle_start = boundary;
            }
        }
        Ok(())
    }

    fn snapshot(&mut self, with_pressures: bool) -> Snapshot {
        snapshot(&self.sim, with_pressures)
    }

    fn completed_cycle(&mut self) -> Option<WearSnapshot> {
        self.pending.take()
    }

    fn reset(&mut self, t: f64) {
        // no rebuild (that took ~1 s of geometry and maps at 0.4 mm, during which the
        // node fell behind its clock): the initial state again, wear kept
        self.sim.restart(self.initial, t);
        self.cycle_start = t;
        self.needs_rest = true;
    }

    fn set_parameter(&mut self, name: &str, value: &serde_yaml_ng::Value) -> Result<()> {
        let params = self.params.with(name, value.clone())?;
        if name.starts_with("friction.") {
            let f = Friction::from_params(&params.friction)?;
            if f.is_dynamic() {
                return Err(crate::Error::param(
                    name,
                    "lugre and dahl are not integrated by the simulation yet",
                ));
            }
            self.sim.model.friction = f;
        }
        self.sim.model.params = params.clone();
        self.params = params;
        Ok(())
    }

    fn coarsen(&mut self) -> bool {
        let h = self.params.contact.mesh_size;
        let Some(&next) = MESH_LADDER.iter().find(|&&m| m > h * 1.0001) else {
            return false;
        };
        let Ok(p) = self
            .params
            .with("contact.mesh_size", serde_yaml_ng::Value::from(next))
        else {
            return false;
        };
        let Ok(mut fresh) = Simulation::from_params(&p) else {
            return false;
        };
        fresh.state.t = self.sim.state.t;
        fresh.state.y = self.sim.state.y;
        self.sim = fresh;
        self.params = p;
        true
    }

    fn stats(&self) -> PhysicsStats {
        let s = self.sim.stats();
        PhysicsStats {
            accepted_steps: s.accepted,
            rejected_steps: s.rejected,
            min_step_hits: s.min_step_hits,
            last_step: self.sim.last_step,
            mesh_size: self.params.contact.mesh_size,
        }
    }

    fn surfaces(&self) -> Vec<Surface> {
        self.surfaces.clone()
    }
}
