//! # knee_core
//!
//! The physics of knee_sim: forward-dynamic simulation of the tibiofemoral joint of a
//! total knee replacement — a femur with six degrees of freedom (flexion prescribed) on
//! a fixed polyethylene insert, elastic-foundation (Kelvin–Voigt) contact, friction,
//! ligaments, wear and creep. It follows Askari & Andersen, *On the effect of friction
//! on tibiofemoral joint kinematics*, Appl. Sci. 2021, with the fixes of the project's
//! specification.
//!
//! This crate is the physics alone, one module per physical concept. It depends on no
//! ROS 2, MCAP, plotting or command-line crate (`cargo tree -p knee_core -e normal`
//! shows it); recordings, messages and parameter files are `knee_io`, the node is
//! `knee_ros`, the studies `knee_study`.
//!
//! | module | concept |
//! |---|---|
//! | [`anatomy`] | knee side and condyles |
//! | [`kinematics`] | z-x-y Euler angles, `R`, `H`, `H*` (eq. 16–20, 28–30) |
//! | [`geometry`] | the implant: built-in parametric parts or STLs, the tibial grid |
//! | [`contact`] | elastic-foundation contact: detection, pressures, resultants |
//! | [`friction`] | the friction laws of §2 and the study cases of Table 1 |
//! | [`ligament`] | Blankevoort strands with wrapping (eq. 32–34) |
//! | [`dynamics`] | Newton–Euler with the rheonomic flexion constraint |
//! | [`integrator`] | adaptive RKF45 |
//! | [`gait`] | gait inputs: built-in profile, CSV, OpenSim `.sto`, C² flexion curves |
//! | [`sim`] | model / state / data, the staged pipeline, the [`sim::Driver`] of every run |
//! | [`wear`], [`creep`] | Archard methods i–iii with cross-shear; Lee–Pienkowski creep |
//! | [`evolve`] | wear-driven geometry update: wear and creep taken off the insert interval by interval |
//! | [`analysis`] | FFT spectra, phase portraits |
//!
//! Conventions (docs/conventions.md §1): global frame XYZ fixed to the tibial insert (X anterior,
//! Y superior, Z medial–lateral); femur frame xyz at the femoral component's reference
//! point; rotation `R = R_z(φ)·R_x(θ)·R_y(ψ)`. SI units everywhere at interfaces; the
//! empirical laws convert at their own boundary.

pub mod analysis;
pub mod anatomy;
pub mod contact;
pub mod creep;
pub mod dynamics;
pub mod error;
pub mod evolve;
pub mod friction;
pub mod gait;
pub mod geometry;
pub mod integrator;
pub mod kinematics;
pub mod ligament;
pub mod limits;
pub mod parallel;
pub mod params;
pub mod restraint;
pub mod sim;
pub mod wear;

pub use error::{Error, Result};
pub use sim::SimParams;
