//! What the real-time node needs from the physics: the [`NodePhysics`] trait, and its
//! implementation on the one [`Driver`] every run uses ([`DriverPhysics`]).
//!
//! The node owns one `Box<dyn NodePhysics>` on its physics thread and calls, in a loop:
//! [`NodePhysics::advance_to`] in small increments (never beyond the newest input, never
//! more than one publishing period at a time), [`NodePhysics::observe`] at every
//! publishing instant, [`NodePhysics::completed_cycle`] after every increment. Nothing
//! here knows about DDS.
//!
//! Frames and units (docs/conventions.md §1): the global frame is the tibia frame `tibia`; the femur
//! frame `femur` sits at the femoral component's reference point. SI units. Time `t` is
//! simulation time in seconds (the node maps it to ROS stamps).

use knee_core::friction::FrictionParams;
use knee_core::geometry::{Implant, Surface};
use knee_core::sim::{cycle_period, Counters, Driver, Input, Observation, Simulation, DIM};
use knee_core::wear::WearSnapshot;
use knee_core::SimParams;

/// The physics behind the real-time node. Implemented by [`DriverPhysics`] (and, in the
/// tests, by a clearly-labelled test double). Called from one thread only.
pub trait NodePhysics: Send {
    /// Current simulation time [s].
    fn time(&self) -> f64;

    /// Integrate from [`NodePhysics::time`] to `t` [s] (`t` ≥ time; the node advances
    /// by at most one publishing period per call), reading flexion and load from
    /// `input`. Returns [`knee_core::Error::Diverged`] when the state left its physical
    /// domain; the node then calls [`NodePhysics::reset`].
    fn advance_to(&mut self, t: f64, input: &dyn Input) -> knee_core::Result<()>;

    /// The state now. `with_pressures` (a contact instant, at `pressure_rate`) asks for
    /// the contact figures evaluated with `input` at the current time and for
    /// [`Observation::contact_nodes`].
    fn observe(&mut self, input: &dyn Input, with_pressures: bool) -> Observation;

    /// `Some` once after each completed gait cycle, with the damage extrapolated to
    /// `wear.cycles`.
    fn completed_cycle(&mut self) -> Option<WearSnapshot>;

    /// Start again from the initial state at simulation time `t` [s] (after a
    /// divergence or a backward jump of /clock). Wear accumulated so far may be kept.
    fn reset(&mut self, t: f64);

    /// Switch to the friction law `p` describes (a run-time `friction.*` change, already
    /// validated with the whole parameter tree). Called between two increments.
    fn set_friction(&mut self, p: &FrictionParams) -> knee_core::Result<()>;

    /// Switch to the next coarser contact mesh (overrun policy `coarsen`). False when
    /// already at the coarsest.
    fn coarsen(&mut self) -> bool;

    /// The physics' counters (integrator steps, detection work, last step).
    fn counters(&self) -> Counters;

    /// Contact mesh size in use [m] (changes when [`NodePhysics::coarsen`] succeeds).
    fn mesh_size(&self) -> f64;

    /// The implant surfaces, published once (transient-local) for display.
    fn surfaces(&self) -> Vec<Surface>;

    /// What the model's construction found doubtful (implant repairs, placement), one
    /// line each; the node logs them as warnings at start.
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }

    /// Threads the physics runs on (logged at start).
    fn threads(&self) -> usize {
        1
    }
}

/// Mesh sizes the `coarsen` overrun policy steps through [m].
pub const MESH_LADDER: [f64; 3] = [0.0002, 0.0004, 0.0006];

/// The node's physics: the [`Driver`] of every run, settled on the insert under the
/// first input it is given.
///
/// Cycles: a cycle lasts `gait.cycle_duration`, or the period of the gait file the node
/// is fed from ([`cycle_period`], the rule `simulate` and the studies use); at each
/// cycle end the damage is extrapolated to `wear.cycles` and offered once by
/// [`NodePhysics::completed_cycle`].
pub struct DriverPhysics {
    driver: Driver,
    params: SimParams,
    surfaces: Vec<Surface>,
    /// The state the model was built in (femur above its resting place), restored by
    /// [`NodePhysics::reset`].
    initial: [f64; DIM],
    /// Settle the femur on the insert under the first input of the next increment.
    needs_rest: bool,
    /// Threads of the simulation (1 or 2), kept when the mesh is coarsened.
    threads: usize,
}

impl DriverPhysics {
    /// Build the simulation the parameters describe; `gait` is the gait file the node
    /// is fed from, if any (its period is the cycle).
    pub fn new(
        params: &SimParams,
        gait: Option<&knee_core::gait::Gait>,
    ) -> knee_core::Result<Self> {
        let sim = Simulation::from_params(params)?;
        let surfaces = Implant::new(&params.geometry, params.body.side)?
            .surfaces()
            .to_vec();
        let initial = sim.state.y;
        Ok(DriverPhysics {
            driver: Driver::new(sim, cycle_period(gait, &params.gait)),
            params: params.clone(),
            surfaces,
            initial,
            needs_rest: true,
            threads: 1,
        })
    }

    /// Run the simulation on `threads` threads (1 or 2, bit-identical results; see
    /// [`Simulation::set_threads`]). The second thread is started here and inherits the
    /// calling thread's CPUs. Returns the count in use.
    pub fn set_threads(&mut self, threads: usize) -> knee_core::Result<usize> {
        let n = self.driver.sim.set_threads(threads)?;
        self.threads = n;
        Ok(n)
    }

    /// The driver inside.
    pub fn driver(&self) -> &Driver {
        &self.driver
    }
}

impl NodePhysics for DriverPhysics {
    fn time(&self) -> f64 {
        self.driver.time()
    }

    fn advance_to(&mut self, t: f64, input: &dyn Input) -> knee_core::Result<()> {
        if self.needs_rest {
            // first call after construction or a reset: rest on the insert under the
            // first input
            self.driver.sim.rest_on_insert(input)?;
            self.needs_rest = false;
        }
        self.driver.advance_to(input, t)
    }

    fn observe(&mut self, input: &dyn Input, with_pressures: bool) -> Observation {
        // The pose and twist are the state's; contact, friction and pressures, published
        // at the contact instants, come from an evaluation at the instant itself (not
        // from the last stage of the step, which lies inside it). Pose-only instants skip
        // the evaluation: their contact figures would not be published. An evaluation
        // of a state the last step accepted cannot fail; if it ever did, the last
        // evaluation's forces are reported.
        if with_pressures {
            let _ = self.driver.evaluate(input);
        }
        self.driver.sim.observation(with_pressures)
    }

    fn completed_cycle(&mut self) -> Option<WearSnapshot> {
        self.driver.take_completed()?;
        let done = self.driver.last_cycle()?;
        let nodes = &self.driver.sim.wear_nodes;
        Some(WearSnapshot::new(
            self.params.wear.cycles,
            nodes,
            &done.damage,
        ))
    }

    fn reset(&mut self, t: f64) {
        // no rebuild (that took ~1 s of geometry and maps at 0.4 mm, during which the
        // node fell behind its clock): the initial state again, wear kept
        self.driver.restart(self.initial, t);
        self.needs_rest = true;
    }

    fn set_friction(&mut self, p: &FrictionParams) -> knee_core::Result<()> {
        self.driver.sim.model.set_friction(p)?;
        self.params.friction = p.clone();
        Ok(())
    }

    fn coarsen(&mut self) -> bool {
        let h = self.params.contact.mesh_size;
        let Some(&next) = MESH_LADDER.iter().find(|&&m| m > h * 1.0001) else {
            return false;
        };
        let mut p = self.params.clone();
        p.contact.mesh_size = next;
        let Ok(mut fresh) = Simulation::from_params(&p) else {
            return false;
        };
        if fresh.set_threads(self.threads).is_err() {
            return false;
        }
        self.driver.replace_simulation(fresh);
        self.params = p;
        true
    }

    fn counters(&self) -> Counters {
        self.driver.sim.counters()
    }

    fn mesh_size(&self) -> f64 {
        self.params.contact.mesh_size
    }

    fn threads(&self) -> usize {
        self.threads
    }

    fn surfaces(&self) -> Vec<Surface> {
        self.surfaces.clone()
    }

    fn warnings(&self) -> Vec<String> {
        self.driver.sim.warnings.clone()
    }
}
