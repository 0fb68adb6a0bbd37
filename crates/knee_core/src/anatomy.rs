//! Anatomical names shared by every module: which knee is modelled ([`KneeSide`]) and
//! the two compartments of the joint ([`Condyle`]).
//!
//! Conventions (docs/conventions.md §1): the global frame is fixed to the tibial insert, X anterior,
//! Y superior, Z medial–lateral; the frame is right-handed, so for a right knee +Z points
//! to the subject's right (laterally) and for a left knee medially. Per-condyle arrays
//! (`[T; 2]`) are indexed by [`Condyle::index`]: medial first. Recordings and messages
//! spell a condyle as the integer of that index (`uint8 condyle`: 0 medial, 1 lateral).

use serde::{Deserialize, Serialize};

/// Which knee is modelled; fixes which way +Z points anatomically (docs/conventions.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum KneeSide {
    /// Right knee. The frame is right-handed with X anterior and Y superior, so
    /// +Z = X × Y points to the subject's right: laterally. Default.
    #[default]
    Right,
    /// Left knee: +Z points medially.
    Left,
}

impl KneeSide {
    /// True when the medial compartment lies on the +Z side (a left knee).
    pub fn medial_positive_z(self) -> bool {
        matches!(self, KneeSide::Left)
    }
}

/// A compartment of the tibiofemoral joint: the medial or the lateral condyle of the
/// femoral component and the dish of the insert under it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Condyle {
    /// Medial compartment.
    Medial = 0,
    /// Lateral compartment.
    Lateral = 1,
}

impl Condyle {
    /// Both, medial first (the order of per-condyle arrays).
    pub const BOTH: [Condyle; 2] = [Condyle::Medial, Condyle::Lateral];

    /// 0 for medial, 1 for lateral: the index into per-condyle arrays, and the
    /// `uint8 condyle` of recordings and messages.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The condyle of index 0 (medial) or 1 (lateral); `None` otherwise.
    pub fn from_index(i: usize) -> Option<Condyle> {
        match i {
            0 => Some(Condyle::Medial),
            1 => Some(Condyle::Lateral),
            _ => None,
        }
    }

    /// "medial" / "lateral".
    pub fn name(self) -> &'static str {
        match self {
            Condyle::Medial => "medial",
            Condyle::Lateral => "lateral",
        }
    }
}
