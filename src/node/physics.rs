//! What the real-time node needs from the physics: the [`NodePhysics`] trait and the
//! plain data it exchanges ([`Snapshot`], [`WearSnapshot`], [`PhysicsStats`],
//! [`Surface`]) plus the input side ([`InputSource`]).
//!
//! The node owns one `Box<dyn NodePhysics>` on its physics thread and calls, in a loop:
//! [`NodePhysics::advance_to`] in small increments (never beyond the newest input, never
//! more than one publishing period at a time), [`NodePhysics::snapshot`] at every
//! publishing instant, [`NodePhysics::completed_cycle`] after every increment. Nothing
//! here knows about ROS.
//!
//! Frames and units (SPEC §1): the global frame is the tibia frame `tibia` (fixed to
//! the insert: X anterior, Y superior, Z medial–lateral); the femur frame `femur` sits
//! at the femoral component's reference point (the femur origin). SI units everywhere:
//! m, s, rad, N, N·m, Pa, m², m³. Time `t` is simulation time in seconds since the node
//! started (the node maps it to ROS stamps).

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::Result;

/// The prescribed flexion at one instant: the rheonomic constraint φ(t) and its first
/// two time derivatives (the node interpolates them C² from the flexion messages).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlexionState {
    /// Flexion angle φ [rad] (0 = extension, positive = flexion).
    pub angle: f64,
    /// Flexion rate φ̇ [rad/s].
    pub rate: f64,
    /// Flexion acceleration φ̈ [rad/s²].
    pub acceleration: f64,
}

/// The external load on the femur at one instant: every load except contact and
/// ligaments (muscles, hip reaction, gravity, inertia), as a musculoskeletal model
/// exports it. Both vectors in frame `tibia`, the moment about the femur origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadState {
    /// Resultant force on the femur [N], frame `tibia`.
    pub force: Vector3<f64>,
    /// Resultant moment on the femur about the femur origin [N·m], frame `tibia`.
    pub moment: Vector3<f64>,
}

/// Where the physics reads its inputs from during [`NodePhysics::advance_to`]: the node
/// passes an interpolant over the recent input messages, valid over the whole interval
/// being advanced (the node never asks for a time beyond the newest input unless it
/// reports that it holds the last one).
pub trait InputSource {
    /// Flexion φ, φ̇, φ̈ at simulation time `t` [s].
    fn flexion(&self, t: f64) -> FlexionState;
    /// External load at simulation time `t` [s].
    fn load(&self, t: f64) -> LoadState;
}

/// The contact of one condyle, summed over its grid nodes in contact. Frame `tibia`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CondyleSnapshot {
    /// Resultant contact force on the femur [N].
    pub force: Vector3<f64>,
    /// Resultant contact moment on the femur about the femur origin [N·m].
    pub moment: Vector3<f64>,
    /// Contact area: sum of the areas of the nodes in contact [m²].
    pub area: f64,
    /// Largest nodal contact pressure [Pa].
    pub max_pressure: f64,
    /// Pressure-weighted mean of the contact node positions [m].
    pub centre_of_pressure: Vector3<f64>,
    /// Grid nodes in contact.
    pub node_count: u32,
}

/// One tibial grid node in contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactNode {
    /// Node position [m], frame `tibia`.
    pub position: [f32; 3],
    /// Contact pressure [Pa].
    pub pressure: f32,
    /// 0 medial, 1 lateral.
    pub condyle: u8,
}

/// Index of the medial condyle in [`Snapshot::condyles`].
pub const MEDIAL: usize = 0;
/// Index of the lateral condyle in [`Snapshot::condyles`].
pub const LATERAL: usize = 1;

/// The state of the joint at one instant, as the node publishes it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// Simulation time [s].
    pub t: f64,
    /// Femur origin in the tibia frame [m].
    pub position: Vector3<f64>,
    /// Orientation of the femur frame in the tibia frame (rotates femur coordinates into
    /// tibia coordinates), `R = R_z(φ)·R_x(θ)·R_y(ψ)`.
    pub orientation: UnitQuaternion<f64>,
    /// Generalised rotations `[φ flexion, θ abduction, ψ internal–external]` [rad].
    pub q: [f64; 3],
    /// Velocity of the femur origin [m/s], frame `tibia`.
    pub linear_velocity: Vector3<f64>,
    /// Angular velocity of the femur [rad/s], frame `tibia` (global components).
    pub angular_velocity: Vector3<f64>,
    /// Contact per condyle, `[medial, lateral]` ([`MEDIAL`], [`LATERAL`]).
    pub condyles: [CondyleSnapshot; 2],
    /// Resultant friction force on the femur [N], frame `tibia`.
    pub friction_force: Vector3<f64>,
    /// Resultant friction moment on the femur about the femur origin [N·m], frame `tibia`.
    pub friction_moment: Vector3<f64>,
    /// The nodes in contact; filled only when the snapshot was asked `with_pressures`.
    pub contact_nodes: Vec<ContactNode>,
    /// Generalised constraint force on φ, the moment that keeps flexion on its
    /// prescribed path [N·m].
    pub flexion_moment: f64,
}

/// Damage by one wear method.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WearMethodSnapshot {
    /// Largest linear wear depth, medial condyle [m].
    pub max_linear_medial: f64,
    /// Largest linear wear depth, lateral condyle [m].
    pub max_linear_lateral: f64,
    /// Volumetric wear of the insert [m³].
    pub volumetric: f64,
}

/// One damaged tibial node.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DamagedNode {
    /// Node position [m], frame `tibia`.
    pub position: [f32; 3],
    /// Linear wear depth by methods `[i, ii, iii]` [m].
    pub wear: [f32; 3],
    /// Creep depth [m].
    pub creep: f32,
}

/// Wear and creep after a completed gait cycle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WearSnapshot {
    /// Gait cycles the estimates refer to (simulated or extrapolated) [-].
    pub cycles: f64,
    /// Per wear method `[i, ii, iii]`.
    pub methods: [WearMethodSnapshot; 3],
    /// Largest creep depth [m].
    pub max_creep: f64,
    /// Every node with wear or creep.
    pub nodes: Vec<DamagedNode>,
}

/// Integrator bookkeeping since the start (or the last [`NodePhysics::reset`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhysicsStats {
    /// Accepted integrator steps.
    pub accepted_steps: u64,
    /// Rejected integrator steps (error above tolerance).
    pub rejected_steps: u64,
    /// Steps taken at the minimum step size `integrator.min_step`.
    pub min_step_hits: u64,
    /// Size of the last accepted step [s].
    pub last_step: f64,
    /// Contact mesh size in use [m] (changes when [`NodePhysics::coarsen`] succeeds).
    pub mesh_size: f64,
}

/// A rigid surface for display (visualization_msgs/MarkerArray), as a triangle soup.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Surface {
    /// Marker namespace, e.g. `femoral_component`, `tibial_insert`.
    pub name: String,
    /// Frame the vertices are in: `femur` (moves with /tf) or `tibia`.
    pub frame_id: String,
    /// Triangles, three vertices each [m].
    pub triangles: Vec<[[f32; 3]; 3]>,
    /// Display colour RGBA, each in [0, 1].
    pub color: [f32; 4],
}

/// The physics behind the real-time node. Implemented by the simulation (and, in the
/// tests, by a clearly-labelled test double). Called from one thread only.
pub trait NodePhysics: Send {
    /// Current simulation time [s].
    fn time(&self) -> f64;

    /// Integrate from [`NodePhysics::time`] to `t` [s] (`t` ≥ time; the node advances
    /// by at most one publishing period per call), reading flexion and load from
    /// `input`. Returns [`crate::Error::Diverged`] when the state left its physical
    /// domain; the node then calls [`NodePhysics::reset`].
    fn advance_to(&mut self, t: f64, input: &dyn InputSource) -> Result<()>;

    /// The state now. `with_pressures` asks for [`Snapshot::contact_nodes`] too (the
    /// node asks for them at `pressure_rate` only).
    fn snapshot(&mut self, with_pressures: bool) -> Snapshot;

    /// `Some` once after each completed gait cycle, with the damage so far.
    fn completed_cycle(&mut self) -> Option<WearSnapshot>;

    /// Start again from the initial state at simulation time `t` [s] (after a
    /// divergence or a backward jump of /clock). Wear accumulated so far may be kept.
    fn reset(&mut self, t: f64);

    /// Apply a run-time parameter change, already validated by `Params::with`
    /// (`name` dotted, e.g. `friction.mu_c`; `value` as YAML gives it). Called between
    /// two increments. Only the names the node lets change at run time arrive here:
    /// `friction.*` (those the physics must act on), `publish_rate`, `pressure_rate`.
    fn set_parameter(&mut self, name: &str, value: &serde_yaml_ng::Value) -> Result<()>;

    /// Switch to the next coarser contact mesh (overrun policy `coarsen`). False when
    /// already at the coarsest.
    fn coarsen(&mut self) -> bool;

    /// Integrator bookkeeping.
    fn stats(&self) -> PhysicsStats;

    /// The implant surfaces, published once (transient-local) for display.
    fn surfaces(&self) -> Vec<Surface>;
}
