//! # knee_sim
//!
//! Forward-dynamic simulation of the tibiofemoral joint of a total knee replacement:
//! a femur with six degrees of freedom (flexion prescribed) on a fixed polyethylene
//! insert, elastic-foundation (Kelvin–Voigt) contact, friction, ligaments, wear and
//! creep. The physics follows Askari & Andersen, *On the effect of friction on
//! tibiofemoral joint kinematics*, Appl. Sci. 2021, with the fixes of the project's
//! specification.
//!
//! The library is the physics, one module per physical concept; ROS 2, MCAP and the
//! command line live at the edge (`record`, the `knee_sim` binary) and never inside it.
//!
//! Conventions (SPEC §1): global frame XYZ fixed to the tibial insert (X anterior,
//! Y superior, Z medial–lateral); femur frame xyz at the femoral component's reference
//! point; rotation `R = R_z(φ)·R_x(θ)·R_y(ψ)`. SI units everywhere at interfaces.

pub mod analysis;
pub mod contact;
pub mod creep;
pub mod dynamics;
pub mod error;
pub mod friction;
pub mod gait;
pub mod geometry;
pub mod integrator;
pub mod kinematics;
pub mod ligament;
pub mod msgs;
pub mod node;
pub mod params;
pub mod plot;
pub mod record;
pub mod sim;
pub mod study;
pub mod topics;
pub mod wear;

pub use error::{Error, Result};
pub use params::Params;
