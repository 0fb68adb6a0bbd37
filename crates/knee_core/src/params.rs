//! Parameters of the physics: one serde struct per section, one `Default`, validated
//! once.
//!
//! Every physical module owns the struct of its own section (`friction::FrictionParams`,
//! `contact::ContactParams`, …), implements [`Section`] with the range checks of
//! [`check`], and every constructor takes only the sections it needs
//! (`ContactModel::new(&ContactParams, &GeometryParams, KneeSide)`). The sections of one
//! simulation are gathered in [`crate::SimParams`] under the names a ROS user sees:
//! `friction.model`, `contact.mesh_size`, `integrator.tolerance`, … All values are SI
//! (m, s, kg, N, Pa, rad, Hz) unless the name says otherwise; each field's doc gives its
//! unit and default. This module depends on no physics module, so every section can use
//! it.
//!
//! The user-facing parameter tree (these sections plus the node's and the recorder's,
//! read from ROS 2 params files and `-p NAME:=VALUE` overrides) is assembled at the
//! edge, in `knee_io::params`. Out-of-range values give an [`Error::Param`] naming the
//! key and what is allowed.

use crate::error::{Error, Result};

/// A section of the parameter tree: deserialisable, with a default, and able to check
/// its own ranges. `prefix` is the section's dotted name (`"friction"`), used to name
/// keys in errors.
pub trait Section {
    /// Check every value's range; the error names the full key and the allowed range.
    fn validate(&self, prefix: &str) -> Result<()>;
}

/// Range checks shared by every section's `validate`. Messages say what is allowed.
pub mod check {
    use super::*;

    use std::cell::RefCell;

    /// The range a check allows, as [`record`] reports it.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Bound {
        /// Smallest allowed value.
        pub lo: f64,
        /// Largest allowed value (`f64::INFINITY`: unbounded).
        pub hi: f64,
        /// Whether `lo` itself is refused (`positive`: v > 0).
        pub lo_open: bool,
    }

    thread_local! {
        static RECORDING: RefCell<Option<Vec<(String, Bound)>>> = const { RefCell::new(None) };
    }

    fn note(key: &str, bound: Bound) {
        RECORDING.with(|r| {
            if let Some(v) = r.borrow_mut().as_mut() {
                v.push((key.to_string(), bound));
            }
        });
    }

    /// Run `f` (typically a `validate`) and return every range it checked, by key, in
    /// the order checked: the one source of the ranges that parameter descriptions
    /// publish, so they cannot drift from what is enforced.
    pub fn record(f: impl FnOnce()) -> Vec<(String, Bound)> {
        RECORDING.with(|r| *r.borrow_mut() = Some(Vec::new()));
        f();
        RECORDING.with(|r| r.borrow_mut().take().unwrap_or_default())
    }

    fn finite(key: &str, v: f64) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Error::param(
                key,
                format!("must be a finite number, got {v}"),
            ))
        }
    }

    /// `lo ≤ v ≤ hi`.
    pub fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
        note(
            key,
            Bound {
                lo,
                hi,
                lo_open: false,
            },
        );
        finite(key, v)?;
        if v < lo || v > hi {
            return Err(Error::param(
                key,
                format!("{v} is out of range; allowed: {lo} to {hi}"),
            ));
        }
        Ok(())
    }

    /// `v > 0` (and finite).
    pub fn positive(key: &str, v: f64) -> Result<()> {
        note(
            key,
            Bound {
                lo: 0.0,
                hi: f64::INFINITY,
                lo_open: true,
            },
        );
        finite(key, v)?;
        if v <= 0.0 {
            return Err(Error::param(
                key,
                format!("{v} is out of range; allowed: greater than 0"),
            ));
        }
        Ok(())
    }

    /// `v ≥ 0` (and finite).
    pub fn non_negative(key: &str, v: f64) -> Result<()> {
        note(
            key,
            Bound {
                lo: 0.0,
                hi: f64::INFINITY,
                lo_open: false,
            },
        );
        finite(key, v)?;
        if v < 0.0 {
            return Err(Error::param(
                key,
                format!("{v} is out of range; allowed: 0 or greater"),
            ));
        }
        Ok(())
    }

    /// Join a section prefix and a field name: `key("friction", "mu_c")`.
    pub fn key(prefix: &str, field: &str) -> String {
        if prefix.is_empty() {
            field.to_string()
        } else {
            format!("{prefix}.{field}")
        }
    }
}
