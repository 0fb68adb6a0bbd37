//! The simulation: a static [`Model`] (validated once), the mutable [`State`]
//! (t, q, q̇, wear accumulators, the contact's Maxwell arms) and scratch [`Data`]
//! (contacts, forces), as MuJoCo splits mjModel and mjData.
//!
//! One evaluation of the equations of motion is a chain of small stages:
//!
//! ```text
//! kinematics → contact detection → pressures → friction → ligaments → accelerations
//! ```
//!
//! and [`Simulation::step`] integrates it with the adaptive RKF45 of
//! [`crate::integrator`]. Every run — `simulate`, a study case, the real-time node — is
//! driven by one [`Driver`] (gait cycles, per-cycle peaks and wear, the cycle-to-cycle
//! trajectory change) and observed through one [`Observation`]; [`run_cycles`] is the
//! offline schedule of sample instants on top of it.
//!
//! **State vector** (12 components, SI): `y = [X(3) m, φ θ ψ rad, Ẋ(3) m/s, φ̇ θ̇ ψ̇ rad/s]`.
//! With the flexion prescribed, `φ`, `φ̇` are taken from the input at every stage time
//! (their derivatives are the input's `φ̇`, `φ̈`) and reset to the input after each step,
//! so they never drift.
//!
//! **Error scales.** The integrator's tolerance is applied to each component divided by
//! a physical scale ([`ErrorScales`], `integrator.*_scale`): the default 5e-6 with a
//! position scale of 1e-3 m means a local error of 5 nm per step in X, small against the
//! tens of µm of contact penetration; angles use 1e-3 rad (5 µrad), velocities
//! 1 m/s and 1 rad/s (5 µm/s and 5 µrad/s per step): the position scales × 1000 s⁻¹, the
//! order of the contact mode's frequency (see [`IntegratorParams::velocity_scale`]).
//! Measured on the built-in gait at 0.4 mm against a 100× tighter tolerance: peak
//! condyle forces within 0.03 % and volumetric wear within 0.01 %; a velocity scale of
//! 0.1 m/s is no closer and takes 27 % more evaluations, 0.01 m/s about three times as
//! many steps again.
//!
//! [`IntegratorParams::velocity_scale`]: crate::integrator::IntegratorParams::velocity_scale
//!
//! **Wear.** After every accepted step of length h, each node in contact adds
//! `σ, u_t, |F_μ|` of the step's last stage evaluation (at t + h/2 for Fehlberg's pair:
//! a midpoint rule) times h to its [`NodeAccumulator`].

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

mod driver;
mod observe;
mod params;

pub use driver::{
    cycle_period, run_cycles, run_cycles_until, CompletedCycle, CycleSummary, Driver, Sample,
    SampleRates, TRAJECTORY_SAMPLES,
};
pub use observe::Observation;
pub use params::SimParams;

use crate::contact::{
    CondyleSummary, ContactModel, ContactScratch, DetectionStats, FemurState, FrictionStage,
    NodeContact,
};
use crate::dynamics::{self, Accelerations, Flexion, Wrench};
use crate::error::{Error, Result};
use crate::friction::{bristle_advance, Friction, FrictionParams, TractionWork};
use crate::gait::{FlexionState, MotionState};
use crate::integrator::{ErrorWeights, OdeSystem, Rkf45, StepReport, StepStats, STAGE_NODES};
use crate::kinematics;
use crate::ligament::{LigamentSet, StrandState};
use crate::restraint::Restraint;
use crate::wear::{NodeAccumulator, WearNode};

/// Dimension of the state vector.
pub const DIM: usize = 12;

/// Names of the state components (for error messages).
pub const STATE_NAMES: [&str; DIM] = [
    "X",
    "Y",
    "Z",
    "flexion",
    "abduction",
    "rotation",
    "Xdot",
    "Ydot",
    "Zdot",
    "flexion_dot",
    "abduction_dot",
    "rotation_dot",
];

/// Inputs of the musculoskeletal model at time t.
pub trait Input {
    /// Flexion φ [rad], φ̇ [rad/s], φ̈ [rad/s²] at t [s].
    fn flexion(&self, t: f64) -> FlexionState;
    /// External load on the femur (global frame, about the femur origin) at t [s]:
    /// everything but contact and ligaments (muscles, hip reaction, gravity, inertia).
    fn load(&self, t: f64) -> Wrench;
    /// The prescribed anterior–posterior position X and internal–external rotation ψ
    /// at t [s] (a displacement-controlled test, ISO 14243-3), or `None` (default): both
    /// free. When given, X and ψ follow it as rheonomic constraints like the flexion.
    fn motion(&self, _t: f64) -> Option<MotionState> {
        None
    }
}

/// The femur's pose and twist at one evaluation (global frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FemurKinematics {
    /// Origin position X [m].
    pub x: Vector3<f64>,
    /// Rotation femur → tibia.
    pub r: Matrix3<f64>,
    /// Origin velocity Ẋ [m/s].
    pub xd: Vector3<f64>,
    /// Angular velocity ω (global) [rad/s].
    pub omega: Vector3<f64>,
    /// Euler angles q = [φ, θ, ψ] [rad] and rates [rad/s].
    pub q: Vector3<f64>,
    /// q̇ [rad/s].
    pub qd: Vector3<f64>,
}

/// The contact stage: detection, pressures, friction and resultants. Implemented by the
/// elastic-foundation contact of [`crate::contact`]; tests may supply analytic ones.
pub trait ContactStage: Send {
    /// Evaluate contact and friction at a pose. Writes per-condyle results.
    fn evaluate(
        &mut self,
        pose: &FemurKinematics,
        friction: &Friction,
        memory: NodeMemory<'_>,
        out: &mut [CondyleSummary; 2],
    ) -> Result<()>;
    /// Carry the dynamic friction laws' bristle deflections (one per grid node) through an
    /// accepted step of `h` [s] from the last evaluation's contacts; nodes out of contact
    /// drop theirs. `active` lists the nodes with a deflection, kept in step.
    fn advance_bristles(&mut self, _bristle: &mut [Vector3<f64>], _active: &mut Vec<u32>, _h: f64) {
    }
    /// The nodes in contact at the last evaluation (σ > 0), with pressures, slip
    /// velocities and friction tractions.
    fn contacts(&self) -> &[NodeContact];
    /// What the wear code needs of every grid node (position, area, thickness,
    /// compartment), in grid order.
    fn wear_nodes(&self) -> Vec<WearNode>;
    /// Cumulative detection counters (full passes, list rebuilds, exact queries, nodes
    /// tested), if the stage keeps them.
    fn detection_stats(&self) -> Option<DetectionStats> {
        None
    }
    /// Forget any state kept between evaluations (coherence lists), so the next
    /// evaluation starts from scratch — after the pose jumped (a restart).
    fn forget(&mut self) {}

    /// Evaluate on `threads` threads (1 or 2; see [`ContactScratch::set_threads`]) with
    /// results bit-identical to one thread's. Returns the count in use: a stage that
    /// cannot split its work keeps 1.
    fn set_threads(&mut self, threads: usize) -> Result<usize> {
        crate::parallel::check_threads(threads).map(|_| 1)
    }

    /// Run on one thread, and take a second one whenever `budget` has a core free
    /// (checked at each evaluation); give it back when the stage is dropped or
    /// [`ContactStage::set_threads`] sets a count. A stage that cannot split its work
    /// ignores it.
    fn share_cores(&mut self, _budget: crate::parallel::CoreBudget) {}
}

/// Per-component error scales of the integrator (see the module docs); their values
/// are the parameters `integrator.*_scale` ([`ErrorScales::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorScales {
    /// Position scale [m].
    pub position: f64,
    /// Angle scale [rad].
    pub angle: f64,
    /// Velocity scale [m/s].
    pub velocity: f64,
    /// Angular velocity scale [rad/s].
    pub angular_velocity: f64,
}

impl ErrorScales {
    /// The scales `integrator.position_scale`, `angle_scale`, `velocity_scale` and
    /// `angular_velocity_scale` ask for.
    pub fn new(p: &crate::integrator::IntegratorParams) -> ErrorScales {
        ErrorScales {
            position: p.position_scale,
            angle: p.angle_scale,
            velocity: p.velocity_scale,
            angular_velocity: p.angular_velocity_scale,
        }
    }

    fn weights(&self) -> ErrorWeights {
        let mut scale = vec![0.0; DIM];
        for i in 0..3 {
            scale[i] = self.position;
            scale[3 + i] = self.angle;
            scale[6 + i] = self.velocity;
            scale[9 + i] = self.angular_velocity;
        }
        ErrorWeights {
            scale,
            relative: 0.0,
        }
    }
}

/// The static model: parameters and everything built from them once.
pub struct Model {
    /// The validated parameters it was built from.
    pub params: SimParams,
    /// Femur mass [kg].
    pub mass: f64,
    /// Principal inertia [kg·m²] (body frame).
    pub inertia: Vector3<f64>,
    /// Ligament strands (None when `ligaments.enabled` is false).
    pub ligaments: Option<LigamentSet>,
    /// Simulator restraint springs (None when `restraint.enabled` is false).
    pub restraint: Option<Restraint>,
    /// The neutral position `[X [m], ψ [rad]]` the restraint and a prescribed motion are
    /// measured from (ISO 14243): set by [`Simulation::rest_on_insert`] per
    /// `gait.neutral`; `[0, 0]` (the implant frame's origin) until then.
    pub neutral: [f64; 2],
    /// Friction law.
    pub friction: Friction,
    /// Flexion prescribed (normal use) or free (tests of conservation laws).
    pub prescribed_flexion: bool,
    /// Integrator error scales.
    pub scales: ErrorScales,
}

impl Model {
    /// Build the parts of the model that need no geometry. Validates `params`.
    pub fn new(params: &SimParams) -> Result<Model> {
        params.validate()?;
        let ligaments = if params.ligaments.enabled {
            Some(LigamentSet::new(&params.ligaments, params.body.side)?)
        } else {
            None
        };
        Ok(Model {
            params: params.clone(),
            mass: params.body.mass,
            inertia: Vector3::from(params.body.inertia),
            ligaments,
            restraint: Restraint::new(&params.restraint),
            neutral: [0.0, 0.0],
            friction: Friction::from_params(&params.friction)?,
            prescribed_flexion: true,
            scales: ErrorScales::new(&params.integrator),
        })
    }

    /// Switch to the friction law `p` describes (a run-time change: the node's
    /// `friction.*` parameters). A switch to or from a dynamic law (LuGre, Dahl) starts
    /// every bristle relaxed.
    pub fn set_friction(&mut self, p: &FrictionParams) -> Result<()> {
        let f = Friction::from_params(p)?;
        self.friction = f;
        self.params.friction = p.clone();
        Ok(())
    }
}

/// The per-node material state one contact evaluation reads ([`State::relaxed`],
/// [`State::bristle`]), and how long ago it was last carried forward.
#[derive(Debug, Clone, Copy, Default)]
pub struct NodeMemory<'a> {
    /// The Maxwell arms' relaxed depths [m], one per grid node, or empty (arms relaxed).
    pub relaxed: &'a [f64],
    /// The bristle deflections [m] of LuGre and Dahl, one per grid node, or empty (all
    /// zero).
    pub bristle: &'a [Vector3<f64>],
    /// Time since the state was carried forward (the integrator step's start) [s].
    pub elapsed: f64,
}

/// The mutable state.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Time [s].
    pub t: f64,
    /// `[X, q, Ẋ, q̇]` (see the module docs).
    pub y: [f64; DIM],
    /// Wear accumulators of the current cycle, one per grid node.
    pub wear: Vec<NodeAccumulator>,
    /// The polyethylene's Maxwell arms: relaxed depth r [m] of every grid node, the
    /// penetration at which its arm carries no stress (`ṙ = (δ − r)/τ_M`,
    /// [`crate::contact`]). Empty when the arms are off or there is no contact.
    pub relaxed: Vec<f64>,
    /// Bristle deflection z [m] of every grid node under LuGre and Dahl friction
    /// (tangential, global frame); zero out of contact, where the junctions break.
    /// Empty for the other laws.
    pub bristle: Vec<Vector3<f64>>,
    /// Work done on the femur since the current gait cycle began, per force element.
    pub energy: EnergyBudget,
}

/// Where the femur's energy comes from and goes, over a span of time [J].
///
/// Each term is the work `∫ (F·Ẋ + M·ω) dt` of one force element on the femur (its
/// force F and moment M about the femur origin, Ẋ and ω the origin's velocity and the
/// angular velocity), integrated over every accepted step with the integrator's own
/// weights from the powers at its six stage evaluations, as the state itself is
/// integrated (so the load's work is the load times the displacement the integrator
/// made). Their sum is the change of the femur's kinetic energy but for that
/// quadrature's error ([`EnergyBudget::residual_j`]). Over a periodic cycle the elastic elements (contact
/// springs, ligaments) return what they take, so what the load and the drive put in is
/// what friction and the dashpots take out.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct EnergyBudget {
    /// Work of the external load (the gait's forces and moments) [J].
    pub load_j: f64,
    /// Work of the prescribed motions: the flexion constraint moment `∫ λ·φ̇ dt`, and in
    /// a displacement-controlled run the IE and AP actuators' [J].
    pub drive_j: f64,
    /// Work of the normal contact pressures, springs and dashpots [J].
    pub contact_j: f64,
    /// Of it, what the contact dissipates (≥ 0) [J]: its Kelvin–Voigt dashpots'
    /// `∫ Σ K·τ·Ḋ²·dA dt`, and the springs' energy of nodes released while they still
    /// penetrate ([`crate::contact::CondyleSummary::damping_power`]). What is left of the
    /// contact's work is the change of the energy its springs hold.
    pub contact_damping_j: f64,
    /// Work of friction [J] (≤ 0 for a dissipative law).
    pub friction_j: f64,
    /// Work of the ligaments [J].
    pub ligament_j: f64,
    /// Work of the simulator's restraint springs (ISO 14243-1) [J].
    pub restraint_j: f64,
    /// Change of the femur's kinetic energy over the span [J] (set where the span ends;
    /// 0 while it runs).
    pub kinetic_change_j: f64,
}

impl EnergyBudget {
    /// Sum of the works minus the change of kinetic energy [J]: the quadrature's error.
    pub fn residual_j(&self) -> f64 {
        self.load_j
            + self.drive_j
            + self.contact_j
            + self.friction_j
            + self.ligament_j
            + self.restraint_j
            - self.kinetic_change_j
    }

    /// Add the works over an accepted step from `t0` to `t1` [s], from the powers of
    /// the step's evaluations (`log`, in the order they were made: k₁, then each
    /// attempt's k₂ … k₆, the accepted attempt's last), with the weights `b` of the
    /// propagated solution; the midpoint rule from the last evaluation if the log is not
    /// of that shape.
    fn add_step(&mut self, log: &[(f64, Powers)], t0: f64, t1: f64, b: [f64; 6]) {
        let h = t1 - t0;
        if h <= 0.0 || log.is_empty() {
            return;
        }
        let n = log.len();
        let stages = (n >= 6 && log[0].0 == t0).then(|| {
            let mut s = [&log[0].1; 6];
            for i in 1..6 {
                s[i] = &log[n - 6 + i].1;
            }
            (1..6)
                .all(|i| (log[n - 6 + i].0 - (t0 + STAGE_NODES[i] * h)).abs() <= 1e-9 * h)
                .then_some(s)
        });
        let mut w = [0.0; 7];
        match stages.flatten() {
            Some(s) => {
                for (k, wk) in w.iter_mut().enumerate() {
                    *wk = h * (0..6).map(|i| b[i] * s[i][k]).sum::<f64>();
                }
            }
            None => {
                let p = &log[n - 1].1;
                for (wk, pk) in w.iter_mut().zip(p) {
                    *wk = h * pk;
                }
            }
        }
        self.load_j += w[0];
        self.drive_j += w[1];
        self.contact_j += w[2];
        self.contact_damping_j += w[3];
        self.friction_j += w[4];
        self.ligament_j += w[5];
        self.restraint_j += w[6];
    }
}

impl State {
    /// Femur origin X [m].
    pub fn x(&self) -> Vector3<f64> {
        Vector3::new(self.y[0], self.y[1], self.y[2])
    }
    /// Euler angles q [rad].
    pub fn q(&self) -> Vector3<f64> {
        Vector3::new(self.y[3], self.y[4], self.y[5])
    }
    /// Ẋ [m/s].
    pub fn xd(&self) -> Vector3<f64> {
        Vector3::new(self.y[6], self.y[7], self.y[8])
    }
    /// q̇ [rad/s].
    pub fn qd(&self) -> Vector3<f64> {
        Vector3::new(self.y[9], self.y[10], self.y[11])
    }
    /// Set X, q, Ẋ, q̇.
    pub fn set(&mut self, x: Vector3<f64>, q: Vector3<f64>, xd: Vector3<f64>, qd: Vector3<f64>) {
        self.y[0..3].copy_from_slice(x.as_slice());
        self.y[3..6].copy_from_slice(q.as_slice());
        self.y[6..9].copy_from_slice(xd.as_slice());
        self.y[9..12].copy_from_slice(qd.as_slice());
    }
}

/// Scratch of one evaluation: every force in its own buffer, so each can be inspected
/// or switched off.
#[derive(Debug, Clone, Default)]
pub struct Data {
    /// Pose and twist of the evaluation.
    pub kin: Option<FemurKinematics>,
    /// External load [N, N·m].
    pub external: Wrench,
    /// Normal contact resultant.
    pub contact: Wrench,
    /// Friction resultant.
    pub friction: Wrench,
    /// Ligament resultant.
    pub ligament: Wrench,
    /// Simulator restraint resultant (ISO 14243-1 springs).
    pub restraint: Wrench,
    /// Per-condyle contact results, medial first ([`crate::anatomy::Condyle::index`]).
    pub condyles: [CondyleSummary; 2],
    /// Strand states.
    pub strands: Vec<StrandState>,
    /// Accelerations and the flexion constraint moment.
    pub acc: Accelerations,
    /// Time and powers of every evaluation of the step under way (the energy budget's
    /// quadrature, [`EnergyBudget`]).
    pub stage_powers: Vec<(f64, Powers)>,
}

/// Powers on the femur at one evaluation [W], in the order of [`EnergyBudget`]'s works:
/// load, drive, contact, contact damping, friction, ligaments, restraint.
pub type Powers = [f64; 7];

/// The powers of the evaluation in `data` (zero before any evaluation).
fn powers(data: &Data) -> Powers {
    let Some(k) = data.kin else {
        return [0.0; 7];
    };
    let power = |w: &Wrench| w.force.dot(&k.xd) + w.moment.dot(&k.omega);
    let a = &data.acc;
    [
        power(&data.external),
        a.flexion_moment * k.qd[0] + a.rotation_moment * k.qd[2] + a.ap_force * k.xd.x,
        power(&data.contact),
        data.condyles[0].damping_power + data.condyles[1].damping_power,
        power(&data.friction),
        power(&data.ligament),
        power(&data.restraint),
    ]
}

/// The pipeline as an ODE system for the integrator.
struct System<'a> {
    model: &'a Model,
    contact: Option<&'a mut (dyn ContactStage + 'static)>,
    relaxed: &'a [f64],
    bristle: &'a [Vector3<f64>],
    /// The step's start [s] (the state's per-node memory is at it).
    t0: f64,
    data: &'a mut Data,
    input: &'a dyn Input,
}

impl OdeSystem for System<'_> {
    fn derivatives(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<()> {
        evaluate(
            self.model,
            self.contact.as_deref_mut(),
            NodeMemory {
                relaxed: self.relaxed,
                bristle: self.bristle,
                elapsed: t - self.t0,
            },
            self.data,
            self.input,
            t,
            y,
        )?;
        let d = &*self.data;
        let kin = d.kin.expect("set by evaluate");
        dydt[0..3].copy_from_slice(kin.xd.as_slice());
        dydt[3..6].copy_from_slice(kin.qd.as_slice());
        dydt[6..9].copy_from_slice(d.acc.x_dd.as_slice());
        dydt[9..12].copy_from_slice(d.acc.q_dd.as_slice());
        let p = powers(d);
        self.data.stage_powers.push((t, p));
        Ok(())
    }
}

/// The input's prescribed motion at `t`, measured from the model's neutral position.
fn motion_at(model: &Model, input: &dyn Input, t: f64) -> Option<MotionState> {
    input.motion(t).map(|m| MotionState {
        ap: model.neutral[0] + m.ap,
        ie: model.neutral[1] + m.ie,
        ..m
    })
}

/// One evaluation of the staged pipeline at (t, y); results in `data`. `memory`: the
/// contact nodes' material state ([`NodeMemory`]; default: arms relaxed, no bristles).
pub fn evaluate(
    model: &Model,
    contact: Option<&mut (dyn ContactStage + 'static)>,
    memory: NodeMemory<'_>,
    data: &mut Data,
    input: &dyn Input,
    t: f64,
    y: &[f64],
) -> Result<()> {
    // 1. kinematics
    let mut x = Vector3::new(y[0], y[1], y[2]);
    let mut xd = Vector3::new(y[6], y[7], y[8]);
    let mut q = Vector3::new(y[3], y[4], y[5]);
    let mut qd = Vector3::new(y[9], y[10], y[11]);
    let motion = motion_at(model, input, t);
    if let Some(m) = motion {
        x[0] = m.ap;
        xd[0] = m.ap_rate;
        q[2] = m.ie;
        qd[2] = m.ie_rate;
    }
    let mut phi_dd = 0.0;
    if model.prescribed_flexion {
        let FlexionState {
            angle: phi,
            rate: phi_d,
            acceleration: phi_ddot,
        } = input.flexion(t);
        q[0] = phi;
        qd[0] = phi_d;
        phi_dd = phi_ddot;
    }
    let r = kinematics::rotation(&q);
    let omega = kinematics::omega_global(&q, &qd);
    let kin = FemurKinematics {
        x,
        r,
        xd,
        omega,
        q,
        qd,
    };
    data.kin = Some(kin);
    // 2–4. contact detection, pressures, friction
    data.condyles = Default::default();
    if let Some(c) = contact {
        c.evaluate(&kin, &model.friction, memory, &mut data.condyles)?;
    }
    data.contact = Wrench::default();
    data.friction = Wrench::default();
    for c in &data.condyles {
        data.contact.force += c.force;
        data.contact.moment += c.moment;
        data.friction.force += c.friction_force;
        data.friction.moment += c.friction_moment;
    }
    // 5. ligaments
    data.ligament = match &model.ligaments {
        Some(l) => {
            let w = l.evaluate(&x, &r, &xd, &omega, &mut data.strands);
            Wrench {
                force: w.force,
                moment: w.moment,
            }
        }
        None => Wrench::default(),
    };
    data.restraint = match &model.restraint {
        Some(r) => r.evaluate(&x, &q, model.neutral),
        None => Wrench::default(),
    };
    // 6. accelerations
    data.external = input.load(t);
    let total = data.external + data.contact + data.friction + data.ligament + data.restraint;
    let flexion = match (model.prescribed_flexion, motion) {
        (true, Some(m)) => Flexion::PrescribedWithRotation {
            phi_dd,
            psi_dd: m.ie_accel,
        },
        (true, None) => Flexion::Prescribed { phi_dd },
        (false, _) => Flexion::Free,
    };
    data.acc = dynamics::accelerations(model.mass, &model.inertia, &q, &qd, &total, flexion);
    if let Some(m) = motion {
        // the AP actuator's force: what makes the femur follow the prescribed Ẍ
        data.acc.ap_force = model.mass * m.ap_accel - total.force.x;
        data.acc.x_dd.x = m.ap_accel;
    }
    Ok(())
}

/// The elastic-foundation contact of [`crate::contact`] as the simulation's contact
/// stage, with the friction law as its friction stage.
///
/// **LuGre and Dahl.** Each grid node's bristle deflection z ([`State::bristle`]) obeys
/// `ż = u_t − a·z`, linear in z with `a` ([`Friction::bristle_relaxation`]) up to
/// σ0·‖u‖/μ ≈ 10⁴ s⁻¹ when sliding: stiff for the explicit RKF45. So z is not an
/// integrator state; at each stage evaluation the node's z is the exact solution from its
/// value at the step's start with the stage's slip held ([`bristle_advance`] over the
/// time since the start), which keeps the bristles' elastic coupling inside the stages,
/// and after an accepted step z is carried over the whole step with the slip of the
/// step's last stage (its midpoint). Its error is of the order of the slip's change over a
/// step; the integrator's error control does not see it. z is kept in the tangent plane
/// of the node's contact normal; a node new in contact starts at z = 0 and one leaving
/// drops its z (its junctions break).
///
/// Montes-Seguedo's law (C1) needs per condyle the maximum pressure, the
/// sliding-to-rolling ratio and the entrainment speed (paper §3). They are computed once
/// per condyle and evaluation: the femoral surface speed at the contact
/// `v_F = |ω_Z|·r` (r the distance from the femur origin to the condyle's centre of
/// pressure: the functional flexion radius), the speed of the contact point over the
/// tibia `v_T = |Ẋ_X + ω_Y·z_c|` (AP velocity plus IE rotation times the centre's
/// distance z_c from the tibial axis), `v_m = (v_F + v_T)/2` and
/// `SRR = |v_F − v_T|/v_m`.
pub struct EfContact {
    /// The static contact model (shared by the simulations built from one
    /// [`ContactCache`]; read only while they run).
    pub model: Arc<ContactModel>,
    scratch: ContactScratch,
    /// Under LuGre and Dahl: each contact's bristle rate a [1/s] at the last evaluation,
    /// in the order of the contacts.
    rates: Vec<f64>,
    /// The lateral condyle's rates while it is evaluated (appended to `rates`).
    rates_lateral: Vec<f64>,
    /// The two condyles' friction batches' per-node values.
    traction_work: [TractionWork; 2],
    /// Cores to take a second thread from ([`ContactStage::share_cores`]). While it is
    /// set, the stage holds one of them exactly when it runs on two threads.
    budget: Option<crate::parallel::CoreBudget>,
    /// Scratch of [`ContactStage::advance_bristles`].
    next: Vec<(u32, Vector3<f64>)>,
}

impl EfContact {
    /// Use a contact model built elsewhere (tests: analytic surfaces, flat grids).
    pub fn new(model: ContactModel) -> EfContact {
        EfContact::shared(Arc::new(model))
    }

    /// Use a contact model that other simulations may share: it is never changed after
    /// it is built, and each simulation keeps its own scratch.
    pub fn shared(model: Arc<ContactModel>) -> EfContact {
        let scratch = model.scratch();
        EfContact {
            model,
            scratch,
            rates: Vec::new(),
            rates_lateral: Vec::new(),
            traction_work: Default::default(),
            budget: None,
            next: Vec::new(),
        }
    }
}

/// The contact model of the parameters `contact.*`, `geometry.*` and `body.side`.
fn contact_model(p: &SimParams) -> Result<ContactModel> {
    ContactModel::new(&p.contact, &p.geometry, p.body.side)
}

/// Contact models built once and shared by the simulations whose contact parameters
/// (`contact.*`, `geometry.*`, `body.side`) are equal: the cases of a study that vary
/// friction, ligaments or the gait share one implant, grid and height maps, which take
/// 1–1.8 s to build at h = 0.4 mm (about a gait cycle of physics).
///
/// A model depends on those parameters alone (and on the files they name, read when it
/// is built: a file changed on disk later is not read again for the same parameters),
/// so a simulation on a shared model gives the same numbers, bit for bit, as one on its
/// own. Threads asking for the same parameters at once wait for one build. A
/// failed build is not kept (the next request tries again and reports its own error).
/// At most [`ContactCache::CAPACITY`] models are kept, the oldest dropped first, so a
/// study that varies the geometry case by case holds no more memory than that.
#[derive(Default)]
pub struct ContactCache {
    entries: std::sync::Mutex<Vec<CacheEntry>>,
}

/// One key of a [`ContactCache`] and its slot (empty until built).
struct CacheEntry {
    key: (
        crate::contact::ContactParams,
        crate::geometry::GeometryParams,
        crate::anatomy::KneeSide,
    ),
    slot: Arc<std::sync::Mutex<Option<Arc<ContactModel>>>>,
}

impl std::fmt::Debug for ContactCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.entries.lock().map_or(0, |e| e.len());
        f.debug_struct("ContactCache").field("entries", &n).finish()
    }
}

impl ContactCache {
    /// Models kept at most.
    pub const CAPACITY: usize = 4;

    /// An empty cache.
    pub fn new() -> ContactCache {
        ContactCache::default()
    }

    /// The contact model of `p`: the kept one if one was built for equal parameters,
    /// else a new one (kept if it builds).
    pub fn model(&self, p: &SimParams) -> Result<Arc<ContactModel>> {
        let key = (p.contact.clone(), p.geometry.clone(), p.body.side);
        let slot = {
            let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
            match entries.iter().find(|e| e.key == key) {
                Some(e) => e.slot.clone(),
                None => {
                    if entries.len() >= Self::CAPACITY {
                        entries.remove(0);
                    }
                    let slot = Arc::new(std::sync::Mutex::new(None));
                    entries.push(CacheEntry {
                        key,
                        slot: slot.clone(),
                    });
                    slot
                }
            }
        };
        // held while building: a second request for these parameters waits for it
        let mut model = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(m) = model.as_ref() {
            return Ok(m.clone());
        }
        let m = Arc::new(contact_model(p)?);
        *model = Some(m.clone());
        Ok(m)
    }
}

fn femur_state(pose: &FemurKinematics) -> FemurState {
    FemurState {
        position: pose.x,
        rotation: pose.r,
        velocity: pose.xd,
        omega: pose.omega,
    }
}

/// A warning when the built-in ligament table cannot suit the implant: its insertions
/// (GC6 "DM", docs/conventions.md) assume the femur origin about 41 mm above the insert
/// frame's origin at rest in extension; `rest_y` [m] is this implant's.
pub fn ligament_placement_warning(params: &SimParams, rest_y: f64) -> Option<String> {
    let lig = &params.ligaments;
    (lig.enabled && lig.strands_file.is_empty() && (rest_y - 0.041).abs() > 0.008).then(|| {
        format!(
            "the femur origin rests {:.1} mm above the insert frame's origin; the built-in ligament insertions (GC6 \"DM\") assume about 41 mm, so the ligaments will be far from their slack lengths: place the femoral component's origin as the GC6 files do, or give ligaments.strands_file for this implant",
            rest_y * 1e3
        )
    })
}

/// Sliding-to-rolling ratio and entrainment speed [m/s] of a condyle (see [`EfContact`]).
fn rolling(pose: &FemurKinematics, c: &CondyleSummary) -> (f64, f64) {
    let cop = c.centre_of_pressure.coords;
    let r = (cop - pose.x).norm();
    let v_f = pose.omega.z.abs() * r;
    let v_t = (pose.xd.x + pose.omega.y * cop.z).abs();
    let v_m = 0.5 * (v_f + v_t);
    let srr = if v_m > 0.0 {
        (v_f - v_t).abs() / v_m
    } else {
        0.0
    };
    (srr, v_m)
}

impl ContactStage for EfContact {
    fn evaluate(
        &mut self,
        pose: &FemurKinematics,
        friction: &Friction,
        memory: NodeMemory<'_>,
        out: &mut [CondyleSummary; 2],
    ) -> Result<()> {
        if let Some(b) = &self.budget {
            if self.scratch.threads() == 1 && b.try_claim() && self.scratch.set_threads(2).is_err()
            {
                // no thread to be had: the core goes back, and is not asked for again
                b.release(1);
                self.budget = None;
            }
        }
        let state = femur_state(pose);
        let (rm, rl) = (&mut self.rates, &mut self.rates_lateral);
        rm.clear();
        rl.clear();
        let [wm, wl] = &mut self.traction_work;
        let res = {
            let mut medial = FrictionStep::new(pose, friction, &memory, rm, wm);
            let mut lateral = FrictionStep::new(pose, friction, &memory, rl, wl);
            self.model.evaluate_pair(
                &state,
                &mut self.scratch,
                memory.relaxed,
                [&mut medial, &mut lateral],
            )
        };
        // the rates in the order of the contacts: medial first
        self.rates.extend_from_slice(&self.rates_lateral);
        *out = res.condyles;
        Ok(())
    }

    fn set_threads(&mut self, threads: usize) -> Result<usize> {
        // an explicit count ends sharing a budget
        crate::parallel::check_threads(threads)?;
        self.release_core();
        self.scratch.set_threads(threads)?;
        Ok(self.scratch.threads())
    }

    fn share_cores(&mut self, budget: crate::parallel::CoreBudget) {
        // sharing replaces an explicit count: one thread until a core is claimed
        self.release_core();
        let _ = self.scratch.set_threads(1);
        self.budget = Some(budget);
    }

    fn contacts(&self) -> &[NodeContact] {
        self.scratch.contacts()
    }

    fn wear_nodes(&self) -> Vec<WearNode> {
        self.model
            .grid()
            .nodes
            .iter()
            .map(|n| WearNode {
                position: n.position.coords,
                area: n.area,
                thickness: n.thickness,
                condyle: n.condyle,
            })
            .collect()
    }

    fn detection_stats(&self) -> Option<DetectionStats> {
        Some(self.scratch.stats())
    }

    fn forget(&mut self) {
        self.scratch.reset();
    }

    fn advance_bristles(&mut self, bristle: &mut [Vector3<f64>], active: &mut Vec<u32>, h: f64) {
        // the new deflections from the old ones first, then the old cleared
        let contacts = self.scratch.contacts();
        let next = &mut self.next;
        next.clear();
        if self.rates.len() == contacts.len() {
            for (c, &a) in contacts.iter().zip(&self.rates) {
                let i = c.index as usize;
                let z0 = bristle
                    .get(i)
                    .map(|z| tangential(z, &c.normal))
                    .unwrap_or_default();
                next.push((c.index, bristle_advance(&z0, &c.slip_velocity, a, h)));
            }
        }
        for &i in active.iter() {
            bristle[i as usize] = Vector3::zeros();
        }
        active.clear();
        for &(i, z) in next.iter() {
            if let Some(b) = bristle.get_mut(i as usize) {
                *b = z;
                active.push(i);
            }
        }
    }
}

impl EfContact {
    /// Give back the core taken from the budget, if any (the second thread stops).
    fn release_core(&mut self) {
        if let Some(b) = self.budget.take() {
            if self.scratch.threads() == 2 {
                let _ = self.scratch.set_threads(1);
                b.release(1);
            }
        }
    }
}

impl Drop for EfContact {
    fn drop(&mut self) {
        self.release_core();
    }
}

/// The friction stage of one condyle: its friction context from its summary (once per
/// evaluation), then each node's traction from the static law (batched,
/// [`Friction::tractions`]) or, under LuGre and Dahl, from its bristle deflection (the
/// rate of each pushed to `rates`, in the order of the condyle's contacts).
struct FrictionStep<'a> {
    pose: &'a FemurKinematics,
    friction: &'a Friction,
    memory: &'a NodeMemory<'a>,
    rates: &'a mut Vec<f64>,
    work: &'a mut TractionWork,
    ctx: Option<crate::friction::FrictionContext>,
}

impl<'a> FrictionStep<'a> {
    fn new(
        pose: &'a FemurKinematics,
        friction: &'a Friction,
        memory: &'a NodeMemory<'a>,
        rates: &'a mut Vec<f64>,
        work: &'a mut TractionWork,
    ) -> FrictionStep<'a> {
        FrictionStep {
            pose,
            friction,
            memory,
            rates,
            work,
            ctx: None,
        }
    }

    fn context(&mut self, c: &CondyleSummary) -> crate::friction::FrictionContext {
        let (pose, friction) = (self.pose, self.friction);
        *self.ctx.get_or_insert_with(|| {
            let (srr, v_m) = rolling(pose, c);
            friction.context(c.max_pressure, srr, v_m)
        })
    }
}

impl FrictionStage for FrictionStep<'_> {
    fn traction(&mut self, n: &NodeContact, c: &CondyleSummary) -> Vector3<f64> {
        let cx = self.context(c);
        let friction = self.friction;
        if !friction.is_dynamic() {
            return friction.traction(&n.slip_velocity, n.pressure, &cx);
        }
        // the node's deflection carried from the step's start with this evaluation's
        // slip held (exact for ż = u_t − a·z); a node new in contact starts relaxed
        let u = &n.slip_velocity;
        let a = friction.bristle_relaxation(u, n.pressure, &cx);
        self.rates.push(a);
        let z0 = self
            .memory
            .bristle
            .get(n.index as usize)
            .map(|z| tangential(z, &n.normal))
            .unwrap_or_default();
        let z = bristle_advance(&z0, u, a, self.memory.elapsed);
        let zdot = u - z * a;
        friction.bristle_traction(&z, &zdot, u, n.pressure)
    }

    // inlined into the contact pass (and its AVX2 build)
    #[inline(always)]
    fn tractions(&mut self, nodes: &mut [NodeContact], c: &CondyleSummary) {
        if self.friction.is_dynamic() || nodes.is_empty() {
            for n in nodes {
                n.traction = self.traction(n, c);
            }
            return;
        }
        let cx = self.context(c);
        self.friction.tractions(
            nodes,
            |n| (n.slip_velocity, n.pressure),
            |n, t| n.traction = t,
            &cx,
            self.work,
        );
    }
}

/// The part of `z` in the tangent plane of the unit normal `n`.
fn tangential(z: &Vector3<f64>, n: &Vector3<f64>) -> Vector3<f64> {
    z - n * n.dot(z)
}

/// When a run is declared diverged, besides a non-finite state, a penetration deeper
/// than the insert and the minimum step hit continuously (`divergence.*`). The bounds
/// stop a run as soon as it has left the domain of a knee, naming which bound, instead
/// of integrating on until a non-finite state (a femur at −85° abduction and −167°
/// rotation, say).
///
/// The defaults come from the implant's own geometry, not from a fit: with the
/// condyles ≈ 42 mm apart, 10° of ab/adduction lifts one condyle by 42·sin 10° ≈ 7 mm,
/// more than the insert's dishes are deep, so it has left its compartment; 30° of
/// internal–external rotation moves each condyle 21·sin 30° ≈ 10 mm anteriorly or
/// posteriorly, off its dish. In vivo a TKA moves a few degrees in ab/adduction and
/// some 5–15° in rotation during gait, well inside both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DivergenceParams {
    /// Largest |abduction–adduction angle θ| [rad]. Default 0.1745 (10°).
    pub max_abduction: f64,
    /// Largest |internal–external rotation ψ| [rad]. Default 0.5236 (30°).
    pub max_rotation: f64,
    /// How far the femur origin may leave the insert's footprint (the XZ bounds of the
    /// tibial grid) [m]. Default 0.
    pub footprint_margin: f64,
}

impl Default for DivergenceParams {
    fn default() -> Self {
        DivergenceParams {
            max_abduction: 10f64.to_radians(),
            max_rotation: 30f64.to_radians(),
            footprint_margin: 0.0,
        }
    }
}

impl crate::params::Section for DivergenceParams {
    fn validate(&self, p: &str) -> Result<()> {
        use crate::params::check;
        check::in_range(
            &check::key(p, "max_abduction"),
            self.max_abduction,
            1e-3,
            1.5,
        )?;
        check::in_range(&check::key(p, "max_rotation"), self.max_rotation, 1e-3, 3.1)?;
        check::in_range(
            &check::key(p, "footprint_margin"),
            self.footprint_margin,
            0.0,
            0.1,
        )
    }
}

/// Consecutive minimum-step hits after which the run is declared diverged.
pub const MAX_CONSECUTIVE_MIN_STEP_HITS: u32 = 5_000;

/// A model, its state and scratch, the contact stage and the integrator.
pub struct Simulation {
    /// Static model.
    pub model: Model,
    /// Mutable state.
    pub state: State,
    /// Scratch of the last evaluation.
    pub data: Data,
    /// Contact stage (None: no contact, for tests of the free body).
    pub contact: Option<Box<dyn ContactStage>>,
    /// The nodes the wear accumulators refer to.
    pub wear_nodes: Vec<WearNode>,
    /// Size of the last accepted step [s].
    pub last_step: f64,
    /// What the model's construction found doubtful (implant import repairs, placement),
    /// one line each; runs print them as warnings.
    pub warnings: Vec<String>,
    /// Thinnest insert under any node [m] (the divergence bound on penetration).
    min_thickness: f64,
    /// The insert's footprint: X and Z bounds of the tibial grid [m] (min, max).
    footprint: ([f64; 2], [f64; 2]),
    integrator: Rkf45,
    consecutive_min_hits: u32,
    /// Grid nodes whose Maxwell arm is not relaxed to zero ([`State::relaxed`] > 0).
    arm_active: Vec<u32>,
    /// Grid nodes with a bristle deflection ([`State::bristle`]).
    bristle_active: Vec<u32>,
}

impl Simulation {
    /// A simulation at rest at the origin pose (`X = 0`, `q = 0`) with the given
    /// contact stage.
    pub fn new(model: Model, contact: Option<Box<dyn ContactStage>>) -> Simulation {
        let mut integrator =
            Rkf45::new(&model.params.integrator, DIM).with_weights(model.scales.weights());
        integrator.set_component_names(STATE_NAMES);
        let wear_nodes = contact.as_ref().map(|c| c.wear_nodes()).unwrap_or_default();
        let arms = model.params.contact.maxwell_ratio > 0.0;
        let state = State {
            t: 0.0,
            y: [0.0; DIM],
            wear: vec![NodeAccumulator::default(); wear_nodes.len()],
            relaxed: if arms {
                vec![0.0; wear_nodes.len()]
            } else {
                Vec::new()
            },
            bristle: Vec::new(),
            energy: EnergyBudget::default(),
        };
        Simulation {
            model,
            state,
            data: Data::default(),
            contact,
            min_thickness: wear_nodes
                .iter()
                .map(|n| n.thickness)
                .fold(f64::INFINITY, f64::min),
            footprint: footprint(&wear_nodes),
            wear_nodes,
            warnings: Vec::new(),
            last_step: 0.0,
            integrator,
            consecutive_min_hits: 0,
            arm_active: Vec::new(),
            bristle_active: Vec::new(),
        }
    }

    /// The simulation the parameters describe: model, the elastic-foundation contact
    /// on the built-in implant or the STLs, friction, ligaments. The femur starts at the
    /// contact model's rest pose (extension, first touch at the bottom of the dishes).
    pub fn from_params(params: &SimParams) -> Result<Simulation> {
        let model = Model::new(params)?;
        Simulation::with_contact_model(params, model, Arc::new(contact_model(params)?))
    }

    /// [`Simulation::from_params`] with the contact model taken from `cache` (built
    /// there if it holds none for these parameters): the same simulation, without
    /// building the implant again.
    pub fn from_params_cached(params: &SimParams, cache: &ContactCache) -> Result<Simulation> {
        let model = Model::new(params)?;
        Simulation::with_contact_model(params, model, cache.model(params)?)
    }

    fn with_contact_model(
        params: &SimParams,
        model: Model,
        contact: Arc<ContactModel>,
    ) -> Result<Simulation> {
        let contact = EfContact::shared(contact);
        let rest = contact.model.rest_state();
        let mut warnings = contact.model.warnings().to_vec();
        warnings.extend(ligament_placement_warning(params, rest.position.y));
        let mut sim = Simulation::new(model, Some(Box::new(contact)));
        sim.warnings = warnings;
        sim.state.set(
            rest.position,
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
        );
        Ok(sim)
    }

    /// Place the femur at rest on the insert under the gait's load at the current time:
    /// flexion from the input, abduction and rotation zero, and the height (Y) at which
    /// the contact and ligament forces balance the axial load (bisection on the static
    /// force balance). Starting there avoids an impact transient.
    ///
    /// With the restraint or a prescribed AP/IE motion (ISO 14243), the neutral position
    /// they are measured from is found first (`gait.neutral`, [`Model::neutral`]) and
    /// the femur starts there (or on its prescription).
    pub fn rest_on_insert(&mut self, input: &dyn Input) -> Result<()> {
        let t = self.state.t;
        let FlexionState {
            angle: phi,
            rate: phi_d,
            ..
        } = input.flexion(t);
        let mut y = self.state.y;
        y[3] = phi;
        y[4] = 0.0;
        y[5] = 0.0;
        y[6..9].fill(0.0);
        y[9] = phi_d;
        y[10] = 0.0;
        y[11] = 0.0;
        let iso = self.model.restraint.is_some() || input.motion(t).is_some();
        self.model.neutral = [0.0, 0.0];
        if iso && self.model.params.gait.neutral == crate::gait::Neutral::Settled {
            y[1] = self.rest_height(input, t, &y)?;
            self.model.neutral = self.settle_neutral(input, t, y)?;
        }
        if let Some(m) = motion_at(&self.model, input, t) {
            y[0] = m.ap;
            y[5] = m.ie;
            y[6] = m.ap_rate;
            y[11] = m.ie_rate;
        } else if iso {
            y[0] = self.model.neutral[0];
            y[5] = self.model.neutral[1];
        }
        y[1] = self.rest_height(input, t, &y)?;
        self.state.y = y;
        self.relax_arms(input)
    }

    /// The height Y at which the contact and ligament forces balance the input's axial
    /// load at `t` with the rest of the pose `y` held, at rest (bisection).
    fn rest_height(&mut self, input: &dyn Input, t: f64, y: &[f64; DIM]) -> Result<f64> {
        let y0 = y[1];
        let load = input.load(t).force.y;
        // net vertical force as a function of the height offset; zero velocities so the
        // contact damping does not enter
        let net = |dy: f64, sim: &mut Simulation| -> Result<f64> {
            let mut yy = *y;
            yy[1] = y0 + dy;
            yy[9] = 0.0;
            let model = &sim.model;
            let input0 = Static { inner: input };
            // the arms relaxed: the static balance of a load that has stood
            evaluate(
                model,
                sim.contact.as_deref_mut(),
                NodeMemory::default(),
                &mut sim.data,
                &input0,
                t,
                &yy,
            )?;
            Ok(load + sim.data.contact.force.y + sim.data.ligament.force.y)
        };
        // find a bracket: above, no contact (net < 0 under a downward load)
        let (mut lo, mut hi) = (-2e-3, 5e-4);
        if net(hi, self)? > 0.0 {
            hi = 5e-3;
        }
        if net(lo, self)? < 0.0 {
            lo = -5e-3;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if net(mid, self)? > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(y0 + 0.5 * (lo + hi))
    }

    /// The neutral position `[X, ψ]` of ISO 14243: the femur's static equilibrium at the
    /// flexion of `t` under the input's axial load and ab/adduction moment there, with
    /// no anterior–posterior force or internal–external torque, no restraint, no
    /// prescribed motion and no friction (the lowest point of the dishes). Solved by a
    /// damped Newton iteration on X, Y, Z, θ, ψ with a finite-difference Jacobian from
    /// the pose `y` (steps capped at 1 mm and 1°). The state is left as it was.
    fn settle_neutral(&mut self, input: &dyn Input, t: f64, y: [f64; DIM]) -> Result<[f64; 2]> {
        let load = input.load(t);
        let axial = Wrench {
            force: Vector3::new(0.0, load.force.y, 0.0),
            moment: Vector3::new(load.moment.x, 0.0, 0.0),
        };
        let held = Held {
            angle: input.flexion(t).angle,
            load: axial,
        };
        let restraint = self.model.restraint.take();
        let friction = std::mem::replace(
            &mut self.model.friction,
            Friction::from_params(&FrictionParams {
                model: crate::friction::ModelName::None,
                ..self.model.params.friction.clone()
            })?,
        );
        let neutral = std::mem::take(&mut self.model.neutral);
        let result = self.newton_equilibrium(&held, t, y);
        self.model.restraint = restraint;
        self.model.friction = friction;
        self.model.neutral = neutral;
        if let Some(c) = self.contact.as_deref_mut() {
            c.forget();
        }
        let u = result?;
        Ok([u[0], u[4]])
    }

    /// Unknowns `u = [X, Y, Z, θ, ψ]`; residual: the net force and the generalised
    /// moments on θ and ψ at rest.
    fn newton_equilibrium(
        &mut self,
        input: &dyn Input,
        t: f64,
        y0: [f64; DIM],
    ) -> Result<nalgebra::SVector<f64, 5>> {
        use nalgebra::{SMatrix, SVector};
        let mut y = y0;
        y[6..12].fill(0.0);
        let pose = |u: &SVector<f64, 5>| {
            let mut yy = y;
            yy[0] = u[0];
            yy[1] = u[1];
            yy[2] = u[2];
            yy[4] = u[3];
            yy[5] = u[4];
            yy
        };
        let residual = |sim: &mut Simulation, u: &SVector<f64, 5>| -> Result<SVector<f64, 5>> {
            let yy = pose(u);
            evaluate(
                &sim.model,
                sim.contact.as_deref_mut(),
                NodeMemory::default(),
                &mut sim.data,
                input,
                t,
                &yy,
            )?;
            let d = &sim.data;
            let f = d.external.force + d.contact.force + d.ligament.force;
            let m = d.external.moment + d.contact.moment + d.ligament.moment;
            let q = Vector3::new(yy[3], yy[4], yy[5]);
            let g = kinematics::h_global(&q).transpose() * m;
            Ok(SVector::<f64, 5>::new(f.x, f.y, f.z, g[1], g[2]))
        };
        let mut u = SVector::<f64, 5>::new(y[0], y[1], y[2], y[4], y[5]);
        let steps = [1e-6, 1e-6, 1e-6, 1e-5, 1e-5];
        let caps = [1e-3, 1e-3, 1e-3, 1f64.to_radians(), 1f64.to_radians()];
        let mut r = residual(self, &u)?;
        let scale = r.norm().max(1.0);
        for _ in 0..60 {
            if r.norm() < 1e-6 * scale {
                break;
            }
            let mut j = SMatrix::<f64, 5, 5>::zeros();
            for k in 0..5 {
                let mut up = u;
                up[k] += steps[k];
                let rp = residual(self, &up)?;
                j.set_column(k, &((rp - r) / steps[k]));
            }
            let Some(mut du) = j.lu().solve(&(-r)) else {
                break;
            };
            let over = (0..5).map(|k| du[k].abs() / caps[k]).fold(1.0, f64::max);
            du /= over;
            // halve the step until the residual falls
            let mut accepted = false;
            for _ in 0..12 {
                let trial = u + du;
                let rt = residual(self, &trial)?;
                if rt.norm() < r.norm() {
                    (u, r) = (trial, rt);
                    accepted = true;
                    break;
                }
                du *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        Ok(u)
    }

    /// Relax every Maxwell arm at the current pose (`r = δ` where a node is pressed in,
    /// 0 elsewhere), as under a load that has stood for long, and evaluate there.
    pub fn relax_arms(&mut self, input: &dyn Input) -> Result<()> {
        if self.state.relaxed.is_empty() {
            return self.evaluate(input);
        }
        let relaxed = std::mem::take(&mut self.state.relaxed);
        self.evaluate(input)?;
        self.state.relaxed = relaxed;
        self.state.relaxed.fill(0.0);
        self.arm_active.clear();
        if let Some(c) = &self.contact {
            for n in c.contacts() {
                if n.depth < 0.0 {
                    self.state.relaxed[n.index as usize] = -n.depth;
                    self.arm_active.push(n.index);
                }
            }
        }
        self.evaluate(input)
    }

    /// Start again from state `y` at time `t` without rebuilding the model: the scratch
    /// data, the contact's coherence lists, the step-size controller (back to
    /// `max_step`) and the divergence counter are reset, the Maxwell arms start unloaded
    /// (the pose jumped, their history no longer applies); the wear accumulators and the
    /// integrator's counters are kept. Cheap (no geometry is rebuilt), for a node that
    /// restarts after a divergence or a clock jump.
    pub fn restart(&mut self, y: [f64; DIM], t: f64) {
        self.state.y = y;
        self.state.t = t;
        self.data = Data::default();
        self.last_step = 0.0;
        self.consecutive_min_hits = 0;
        self.state.relaxed.fill(0.0);
        self.arm_active.clear();
        self.state.bristle.fill(Vector3::zeros());
        self.bristle_active.clear();
        self.state.energy = EnergyBudget::default();
        self.integrator
            .set_next_step(self.model.params.integrator.max_step);
        if let Some(c) = self.contact.as_deref_mut() {
            c.forget();
        }
    }

    /// Run the contact evaluation on `threads` threads: 1 (the default) or 2, where a
    /// second thread takes half of the contact detection and one condyle's pressures
    /// and friction ([`ContactScratch::set_threads`]). The results are bit-identical;
    /// only the wall time changes. Returns the threads in use (1 without a contact
    /// stage that splits). Other counts are a parameter error naming `threads`.
    pub fn set_threads(&mut self, threads: usize) -> Result<usize> {
        match self.contact.as_deref_mut() {
            Some(c) => c.set_threads(threads),
            None => crate::parallel::check_threads(threads).map(|_| 1),
        }
    }

    /// Take a second thread for the contact whenever `budget` has a core free (checked
    /// at each evaluation; bit-identical results), and give the core back when the
    /// simulation is dropped: how a study's last cases use the cores the finished ones
    /// left.
    pub fn share_cores(&mut self, budget: crate::parallel::CoreBudget) {
        if let Some(c) = self.contact.as_deref_mut() {
            c.share_cores(budget);
        }
    }

    /// Integrator counters.
    pub fn stats(&self) -> StepStats {
        self.integrator.stats()
    }

    /// Every counter of the run: integrator steps, detection work, the last step.
    pub fn counters(&self) -> Counters {
        Counters {
            steps: self.integrator.stats(),
            detection: self.contact.as_ref().and_then(|c| c.detection_stats()),
            last_step: self.last_step,
        }
    }

    /// Step size the integrator will try next [s].
    pub fn next_step(&self) -> f64 {
        self.integrator.next_step()
    }

    /// Evaluate the pipeline at the current state (fills [`Simulation::data`]).
    pub fn evaluate(&mut self, input: &dyn Input) -> Result<()> {
        let y = self.state.y;
        evaluate(
            &self.model,
            self.contact.as_deref_mut(),
            NodeMemory {
                relaxed: &self.state.relaxed,
                bristle: &self.state.bristle,
                elapsed: 0.0,
            },
            &mut self.data,
            input,
            self.state.t,
            &y,
        )
    }

    /// One accepted adaptive step, never beyond `t_limit`; accumulates wear and checks
    /// for divergence.
    pub fn step(&mut self, input: &dyn Input, t_limit: f64) -> Result<StepReport> {
        let t0 = self.state.t;
        self.size_bristles();
        self.data.stage_powers.clear();
        let report = {
            let mut sys = System {
                model: &self.model,
                contact: self.contact.as_deref_mut(),
                relaxed: &self.state.relaxed,
                bristle: &self.state.bristle,
                t0,
                data: &mut self.data,
                input,
            };
            self.integrator
                .step(&mut sys, &mut self.state.t, &mut self.state.y, t_limit)
                .map_err(Error::from)?
        };
        if self.model.prescribed_flexion {
            let f = input.flexion(self.state.t);
            let (phi, phi_d) = (f.angle, f.rate);
            self.state.y[3] = phi;
            self.state.y[9] = phi_d;
        }
        if let Some(m) = motion_at(&self.model, input, self.state.t) {
            // the prescribed AP position and IE rotation, like the flexion, never drift
            self.state.y[0] = m.ap;
            self.state.y[6] = m.ap_rate;
            self.state.y[5] = m.ie;
            self.state.y[11] = m.ie_rate;
        }
        // work from all the accepted attempt's stages, with the integrator's weights
        let h = self.state.t - t0;
        self.last_step = h;
        let b = self.model.params.integrator.solution.weights();
        self.state
            .energy
            .add_step(&self.data.stage_powers, t0, self.state.t, b);
        // wear from the step's last stage evaluation (midpoint rule)
        if self.model.params.wear.enabled {
            if let Some(c) = &self.contact {
                let acc = &mut self.state.wear;
                for n in c.contacts() {
                    if let Some(a) = acc.get_mut(n.index as usize) {
                        a.add(n.pressure, &n.slip_velocity, n.traction.norm() * n.area, h);
                    }
                }
            }
        }
        self.relax_step(h);
        if !self.state.bristle.is_empty() {
            if let Some(c) = self.contact.as_deref_mut() {
                c.advance_bristles(&mut self.state.bristle, &mut self.bristle_active, h);
            }
        }
        self.check_divergence(&report)?;
        Ok(report)
    }

    /// One bristle per grid node under a dynamic friction law, none otherwise (a law
    /// switched at run time starts relaxed).
    fn size_bristles(&mut self) {
        let want = if self.model.friction.is_dynamic() {
            self.wear_nodes.len()
        } else {
            0
        };
        if self.state.bristle.len() != want {
            self.state.bristle = vec![Vector3::zeros(); want];
            self.bristle_active.clear();
        }
    }

    /// The Maxwell arms over an accepted step of length `h`: `ṙ = (δ − r)/τ_M` solved
    /// exactly with the node's penetration δ held at its value in the step's last stage
    /// evaluation (as the wear), δ = 0 where a node is out of contact.
    fn relax_step(&mut self, h: f64) {
        if self.state.relaxed.is_empty() {
            return;
        }
        // r₁ = r₀·a + δ·(1 − a): every arm decays, then those pressed in gain δ·(1 − a)
        let a = (-h / self.model.params.contact.maxwell_time).exp();
        let r = &mut self.state.relaxed;
        // arms that have relaxed below 1e-12 m (a stress K_M·r under 0.1 Pa) leave the list
        self.arm_active.retain(|&i| {
            let v = &mut r[i as usize];
            *v *= a;
            if *v < 1e-12 {
                *v = 0.0;
                false
            } else {
                true
            }
        });
        if let Some(c) = &self.contact {
            for n in c.contacts() {
                let delta = -n.depth;
                if delta <= 0.0 {
                    continue;
                }
                let v = &mut r[n.index as usize];
                if *v == 0.0 {
                    self.arm_active.push(n.index);
                }
                *v += delta * (1.0 - a);
            }
        }
    }

    /// Integrate to exactly `t_end`.
    pub fn advance_to(&mut self, input: &dyn Input, t_end: f64) -> Result<()> {
        while self.state.t < t_end {
            self.step(input, t_end)?;
        }
        Ok(())
    }

    fn check_divergence(&mut self, report: &StepReport) -> Result<()> {
        if report.min_step_hit {
            self.consecutive_min_hits += 1;
        } else {
            self.consecutive_min_hits = 0;
        }
        let s = &self.state;
        let describe = |s: &State| {
            let x = s.x() * 1e3;
            let q = s.q().map(f64::to_degrees);
            format!(
                "femur at X = ({:.3}, {:.3}, {:.3}) mm, flexion {:.2}°, abduction {:.2}°, rotation {:.2}°",
                x.x, x.y, x.z, q.x, q.y, q.z
            )
        };
        if self.consecutive_min_hits > MAX_CONSECUTIVE_MIN_STEP_HITS {
            return Err(Error::Diverged {
                t: s.t,
                message: format!(
                    "the minimum step was hit {} times in a row; {}",
                    self.consecutive_min_hits,
                    describe(s)
                ),
            });
        }
        let lim = &self.model.params.divergence;
        let q = s.q();
        if q.y.abs() > lim.max_abduction {
            return Err(Error::Diverged {
                t: s.t,
                message: format!(
                    "abduction–adduction {:.1}° is past the bound divergence.max_abduction = {:.1}°; {}",
                    q.y.to_degrees(),
                    lim.max_abduction.to_degrees(),
                    describe(s)
                ),
            });
        }
        if q.z.abs() > lim.max_rotation {
            return Err(Error::Diverged {
                t: s.t,
                message: format!(
                    "internal–external rotation {:.1}° is past the bound divergence.max_rotation = {:.1}°; {}",
                    q.z.to_degrees(),
                    lim.max_rotation.to_degrees(),
                    describe(s)
                ),
            });
        }
        let (x, m) = (s.x(), lim.footprint_margin);
        let ([x0, x1], [z0, z1]) = self.footprint;
        if x.x < x0 - m || x.x > x1 + m || x.z < z0 - m || x.z > z1 + m {
            return Err(Error::Diverged {
                t: s.t,
                message: format!(
                    "the femur left the insert's footprint (X {:.1} to {:.1} mm, Z {:.1} to {:.1} mm, divergence.footprint_margin = {:.1} mm); {}",
                    x0 * 1e3,
                    x1 * 1e3,
                    z0 * 1e3,
                    z1 * 1e3,
                    m * 1e3,
                    describe(s)
                ),
            });
        }
        let thickness = self.min_thickness;
        for (i, c) in self.data.condyles.iter().enumerate() {
            if c.max_depth > thickness {
                return Err(Error::Diverged {
                    t: s.t,
                    message: format!(
                        "{} penetration {:.3} mm exceeds the insert thickness {:.3} mm; {}",
                        if i == 0 { "medial" } else { "lateral" },
                        c.max_depth * 1e3,
                        thickness * 1e3,
                        describe(s)
                    ),
                });
            }
        }
        Ok(())
    }

    /// Total mechanical energy of the femur relative to the external load's potential,
    /// for a constant external force `f_ext` and no external moment: kinetic energy
    /// − f_ext·X [J] (contact and ligament potentials not included).
    pub fn kinetic_energy(&self) -> f64 {
        let s = &self.state;
        0.5 * self.model.mass * s.xd().norm_squared()
            + dynamics::rotational_energy(&self.model.inertia, &s.q(), &s.qd())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Free;
    impl Input for Free {
        fn flexion(&self, _t: f64) -> FlexionState {
            FlexionState::default()
        }
        fn load(&self, _t: f64) -> Wrench {
            Wrench::default()
        }
    }

    fn free_body() -> Simulation {
        let mut p = SimParams::default();
        p.ligaments.enabled = false;
        p.friction.model = crate::friction::ModelName::None;
        let mut m = Model::new(&p).unwrap();
        m.prescribed_flexion = false;
        // a tumbling body passes any knee's bounds: unbounded here
        m.params.divergence.max_abduction = f64::INFINITY;
        m.params.divergence.max_rotation = f64::INFINITY;
        // An asymmetric body (three distinct moments) tumbling freely.
        m.inertia = Vector3::new(0.4516, 0.0213, 0.30);
        Simulation::new(m, None)
    }

    #[test]
    fn a_run_past_a_physiological_bound_stops_and_names_it() {
        // internal–external rotation at 1 rad/s passes 30° after ~0.52 s
        let mut sim = free_body();
        sim.model.inertia = Vector3::new(0.4516, 0.0213, 0.4516);
        sim.model.params.divergence = DivergenceParams::default();
        sim.state.set(
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 1.0),
        );
        let e = sim.advance_to(&Free, 2.0).unwrap_err().to_string();
        assert!(e.contains("divergence.max_rotation"), "{e}");
        assert!((0.5..0.56).contains(&sim.state.t), "{}", sim.state.t);
        // ab/adduction likewise, with its own bound
        let mut sim = free_body();
        sim.model.params.divergence = DivergenceParams {
            max_abduction: 0.05,
            ..DivergenceParams::default()
        };
        sim.state.set(
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::new(0.0, 0.2, 0.0),
        );
        let e = sim.advance_to(&Free, 2.0).unwrap_err().to_string();
        assert!(e.contains("divergence.max_abduction"), "{e}");
    }

    #[test]
    fn torque_free_asymmetric_body_keeps_energy_and_angular_momentum() {
        let mut sim = free_body();
        // spin mostly about the intermediate axis: the unstable, tumbling case
        sim.state.set(
            Vector3::zeros(),
            Vector3::new(0.1, 0.2, -0.1),
            Vector3::new(0.01, 0.0, 0.0),
            Vector3::new(0.3, 0.05, 2.0),
        );
        let e0 = sim.kinetic_energy();
        let l0 = dynamics::angular_momentum(&sim.model.inertia, &sim.state.q(), &sim.state.qd());
        sim.advance_to(&Free, 2.0).unwrap();
        let e1 = sim.kinetic_energy();
        let l1 = dynamics::angular_momentum(&sim.model.inertia, &sim.state.q(), &sim.state.qd());
        assert!(((e1 - e0) / e0).abs() < 1e-6, "energy {e0} -> {e1}");
        assert!(
            (l1 - l0).norm() / l0.norm() < 1e-6,
            "momentum {l0:?} -> {l1:?}"
        );
        // uniform translation
        assert!((sim.state.x().x - 0.02).abs() < 1e-12);
        assert!(sim.stats().accepted > 10);
    }
}

/// An input frozen at zero flexion rate (for static balances).
struct Static<'a> {
    inner: &'a dyn Input,
}

impl Input for Static<'_> {
    fn flexion(&self, t: f64) -> FlexionState {
        FlexionState {
            angle: self.inner.flexion(t).angle,
            ..FlexionState::default()
        }
    }
    fn load(&self, t: f64) -> Wrench {
        self.inner.load(t)
    }
    fn motion(&self, t: f64) -> Option<MotionState> {
        self.inner.motion(t).map(|m| MotionState {
            ap: m.ap,
            ie: m.ie,
            ..MotionState::default()
        })
    }
}

/// A held flexion and a constant load (the neutral-position solve).
struct Held {
    angle: f64,
    load: Wrench,
}

impl Input for Held {
    fn flexion(&self, _t: f64) -> FlexionState {
        FlexionState {
            angle: self.angle,
            ..FlexionState::default()
        }
    }
    fn load(&self, _t: f64) -> Wrench {
        self.load
    }
}

/// Every counter of a simulation, as rapier gathers its counters in one struct: the
/// integrator's steps and the contact detection's work. `simulate --summary`
/// (`steps`, `detection`), the node's `/diagnostics` and the benches read them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Counters {
    /// Integrator: accepted and rejected steps, minimum-step hits, evaluations.
    pub steps: StepStats,
    /// Contact detection: full passes, list rebuilds, exact queries, nodes tested
    /// (None without a contact stage that counts).
    pub detection: Option<DetectionStats>,
    /// Size of the last accepted step [s].
    pub last_step: f64,
}

/// The X and Z bounds of the nodes [m]: `([x_min, x_max], [z_min, z_max])`; infinite
/// without nodes (no contact stage: nothing to leave).
fn footprint(nodes: &[WearNode]) -> ([f64; 2], [f64; 2]) {
    let mut b = (
        [f64::INFINITY, f64::NEG_INFINITY],
        [f64::INFINITY, f64::NEG_INFINITY],
    );
    for n in nodes {
        b.0 = [b.0[0].min(n.position.x), b.0[1].max(n.position.x)];
        b.1 = [b.1[0].min(n.position.z), b.1[1].max(n.position.z)];
    }
    if nodes.is_empty() {
        b = (
            [f64::NEG_INFINITY, f64::INFINITY],
            [f64::NEG_INFINITY, f64::INFINITY],
        );
    }
    b
}

impl Input for crate::gait::Gait {
    fn flexion(&self, t: f64) -> FlexionState {
        let s = self.at(t);
        FlexionState {
            angle: s.flexion,
            rate: s.flexion_rate,
            acceleration: s.flexion_accel,
        }
    }
    fn load(&self, t: f64) -> Wrench {
        let s = self.at(t);
        Wrench {
            force: s.force,
            moment: s.moment,
        }
    }
    fn motion(&self, t: f64) -> Option<MotionState> {
        self.motion_at(t)
    }
}
