//! The built-in parametric posterior-cruciate-retaining (PCR) implant.
//!
//! Dimensions default to the 6th Grand Challenge "DM" implant as measured by circle fits
//! of its meshes' sagittal and frontal sections; every one is a parameter.
//!
//! # Femoral component (femur frame xyz: x anterior, y superior, z medial–lateral)
//! Two condyles, each a closed shell: a frontal cross-section swept along a sagittal
//! J-curve.
//! - J-curve (in the condyle's sagittal plane): three tangent-continuous circular arcs
//!   measured from the lowest point, angle α positive posteriorly: the distal arc
//!   (radius `distal_radius`) from α = −`anterior_arc` to 0, the posterior-distal arc
//!   (`posterior_distal_radius`) from 0 to `posterior_distal_arc`, the posterior arc
//!   (`posterior_radius`) from there to `posterior_arc_end`. All three share the normal
//!   at their junctions, so the curve is G¹ and convex.
//! - Frontal profile ([`FrontalProfile`]): from the outer side inward, an edge fillet
//!   (`edge_radius`), the crest arc (`frontal_radius`, flat by default) about the crest
//!   line, the intercondylar flank (`flank_radius`) from `flank_offset` inward of the crest
//!   line, and an edge fillet into the inner side wall; tangent-continuous and convex;
//!   total width `condyle_width`; shell thickness `thickness` (the inner face is the
//!   J-curve offset inward).
//! - The lowest points lie `lowest_point_depth` below the femur origin, at x =
//!   `lowest_point_x` and z = ±`condyle_spacing`/2.
//!
//! # Tibial insert (global frame XYZ on the insert underside: X anterior, Y superior)
//! A solid on the XZ plane (base at Y = 0) whose top is a height field (see
//! [`insert_height`]): two dished compartments, each the sum of a sagittal circular sag
//! (radius `sagittal_radius`) and a frontal one (`frontal_radius`, flat by default) about
//! its dwell point (height `dwell_height`, X = `dwell_x`, Z = ±`dwell_spacing`/2), and
//! between them the central eminence: concave flanks of radius `eminence_radius` that
//! leave the dishes `eminence_start` from the midline and rise to `eminence_height`;
//! capped at `max_height`. Footprint: a superellipse (exponent 4) of `ap_length` ×
//! `ml_width` with a rounded posterior notch for the PCL (`notch_width` × `notch_depth`,
//! see [`footprint_radius`]).
//!
//! # Why this frontal shape
//! The frontal (coronal) shape decides how the femur is held in medial–lateral
//! translation, ab/adduction and internal–external rotation, and how the load spreads.
//! The defaults follow the 6th Grand Challenge implant's meshes, measured by circle fits
//! of frontal sections: the femoral crest is straight to within a few µm over 12 mm
//! (fitted radii 10–100 m) from about 18.7 to 31 mm off the midline; each condyle's
//! inner flank is convex with a radius of 15.4–15.9 mm; the insert's dishes are straight
//! medial–lateral to within 0.05 mm from the eminence to the rim; the eminence's flanks
//! are concave, 15.6–19.7 mm in radius, leave the dishes 17.5–19.5 mm off the midline and
//! rise 5.4–7.9 mm (posterior to anterior). Flank and eminence are nearly congruent
//! (their gap grows as ≈ 0.003·d²/mm over the distance d from where they meet), which
//! holds the femur medial–laterally; the flat crest on the flat dish makes each condyle's
//! contact a line-contact patch the crest's width across, which with the sagittal pair
//! 38.7/58 mm (relative radius 116 mm) and the elastic foundation (Λ ≈ 2.14 GPa over
//! Ξ = 6 mm) gives ≈ 18 MPa at 1 kN per condyle, as OpenSim's elastic foundation and
//! this model give on the real meshes under 2 kN. (Earlier defaults, a 60 mm femoral and
//! a 150 mm insert frontal radius with a 2 mm ridge between the dishes, conformed half as
//! well: ≈ 30 MPa at 1 kN, and no medial–lateral restraint without friction.)

use std::f64::consts::PI;

use nalgebra::{Point3, Vector2};
use serde::{Deserialize, Serialize};

use super::mesh::Mesh;
use crate::error::Result;
use crate::params::{check, Section};

/// Dimensions of the built-in femoral component [m, rad].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FemurDims {
    /// Distal (anterior-distal) sagittal radius [m]. Default 0.0387.
    pub distal_radius: f64,
    /// Posterior-distal sagittal radius [m]. Default 0.0273.
    pub posterior_distal_radius: f64,
    /// Posterior sagittal radius (high flexion) [m]. Default 0.018.
    pub posterior_radius: f64,
    /// How far the distal arc runs anterior of the lowest point [rad]. Default 1.0472 (60°).
    pub anterior_arc: f64,
    /// End of the posterior-distal arc, posterior of the lowest point [rad]. Default 1.309 (75°).
    pub posterior_distal_arc: f64,
    /// End of the posterior arc, posterior of the lowest point [rad]. Default 2.7925 (160°).
    pub posterior_arc_end: f64,
    /// Frontal (coronal) radius of the articular crest [m]. Default 10 (flat: the GC6
    /// femoral crest is straight to within 4 µm over 12 mm, a fitted radius of 10–100 m).
    pub frontal_radius: f64,
    /// Frontal radius of the inner (intercondylar) flank of each condyle [m], which
    /// bears on the insert's eminence. Default 0.0155 (GC6: 15.4–15.9 mm). A value
    /// equal to `frontal_radius` gives a condyle without a flank.
    pub flank_radius: f64,
    /// Distance from the crest line (z = ±`condyle_spacing`/2) inward to where the flank
    /// leaves the crest [m]. Default 0.0023: the flank starts 18.75 mm from the midline
    /// (GC6: 18.6–18.7 mm), just outside the insert's `eminence_start` (18.8 mm), so that
    /// the nearly congruent flank and eminence clear each other at rest.
    pub flank_offset: f64,
    /// Radius of the fillets at the condyle edges [m]. Default 0.005.
    pub edge_radius: f64,
    /// Total medial–lateral width of one condyle [m]. Default 0.028.
    pub condyle_width: f64,
    /// Medial–lateral distance between the condyles' lowest points [m]. Default 0.0421.
    pub condyle_spacing: f64,
    /// Depth of the lowest points below the femur origin [m]. Default 0.035.
    pub lowest_point_depth: f64,
    /// Anterior position of the lowest points in the femur frame [m]. Default 0.
    pub lowest_point_x: f64,
    /// Shell thickness of the component [m]. Default 0.008.
    pub thickness: f64,
}

impl Default for FemurDims {
    fn default() -> Self {
        FemurDims {
            distal_radius: 0.0387,
            posterior_distal_radius: 0.0273,
            posterior_radius: 0.018,
            anterior_arc: 60f64.to_radians(),
            posterior_distal_arc: 75f64.to_radians(),
            posterior_arc_end: 160f64.to_radians(),
            frontal_radius: 10.0,
            flank_radius: 0.0155,
            flank_offset: 0.0023,
            edge_radius: 0.005,
            condyle_width: 0.028,
            condyle_spacing: 0.0421,
            lowest_point_depth: 0.035,
            lowest_point_x: 0.0,
            thickness: 0.008,
        }
    }
}

/// Dimensions of the built-in tibial insert [m].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InsertDims {
    /// Height of the dwell points above the insert base [m]. Default 0.006.
    pub dwell_height: f64,
    /// Sagittal radius of each dish [m]. Default 0.058.
    pub sagittal_radius: f64,
    /// Frontal radius of each dish [m]. Default 10 (flat: the GC6 dishes are straight
    /// medial–lateral to within 0.05 mm from the eminence to the rim).
    pub frontal_radius: f64,
    /// Medial–lateral distance between the dwell points [m]. Default 0.0493.
    pub dwell_spacing: f64,
    /// Anterior position of the dwell points [m]. Default 0.
    pub dwell_x: f64,
    /// Anterior–posterior length of the footprint [m]. Default 0.0528.
    pub ap_length: f64,
    /// Medial–lateral width of the footprint [m]. Default 0.0795.
    pub ml_width: f64,
    /// Height cap of the top surface [m]. Default 0.0154.
    pub max_height: f64,
    /// Width of the posterior (PCL) notch [m]. Default 0.016.
    pub notch_width: f64,
    /// Depth of the posterior notch [m]. Default 0.010.
    pub notch_depth: f64,
    /// Distance from the midline at which the eminence's flanks leave the dishes [m].
    /// Default 0.0188 (GC6: 17.5–19.5 mm).
    pub eminence_start: f64,
    /// Frontal radius of the eminence's concave flanks [m]. Default 0.017 (GC6:
    /// 15.6–19.7 mm).
    pub eminence_radius: f64,
    /// Height of the eminence's top above the dishes [m]; 0 = no eminence but the
    /// dishes' own ridge. Default 0.0062 (GC6: 5.4–7.9 mm from posterior to anterior).
    pub eminence_height: f64,
    /// Blend length that rounds the ridge between the dishes, the edges of the
    /// eminence's top and the height cap [m] (see [`insert_height`]). Default 0.0015.
    pub eminence_blend: f64,
}

impl Default for InsertDims {
    fn default() -> Self {
        InsertDims {
            dwell_height: 0.006,
            sagittal_radius: 0.058,
            frontal_radius: 10.0,
            dwell_spacing: 0.0493,
            dwell_x: 0.0,
            ap_length: 0.0528,
            ml_width: 0.0795,
            max_height: 0.0154,
            notch_width: 0.016,
            notch_depth: 0.010,
            eminence_start: 0.0188,
            eminence_radius: 0.017,
            eminence_height: 0.0062,
            eminence_blend: 0.0015,
        }
    }
}

impl Section for FemurDims {
    fn validate(&self, p: &str) -> Result<()> {
        let k = |f: &str| check::key(p, f);
        check::in_range(&k("distal_radius"), self.distal_radius, 0.005, 0.2)?;
        check::in_range(
            &k("posterior_distal_radius"),
            self.posterior_distal_radius,
            0.005,
            0.2,
        )?;
        check::in_range(&k("posterior_radius"), self.posterior_radius, 0.005, 0.2)?;
        check::in_range(&k("anterior_arc"), self.anterior_arc, 0.05, 1.5)?;
        check::in_range(
            &k("posterior_distal_arc"),
            self.posterior_distal_arc,
            0.05,
            2.5,
        )?;
        check::in_range(
            &k("posterior_arc_end"),
            self.posterior_arc_end,
            self.posterior_distal_arc,
            3.0,
        )?;
        check::in_range(&k("frontal_radius"), self.frontal_radius, 0.005, 100.0)?;
        check::in_range(
            &k("edge_radius"),
            self.edge_radius,
            0.0005,
            self.frontal_radius.min(0.02),
        )?;
        check::in_range(
            &k("condyle_width"),
            self.condyle_width,
            2.0 * self.edge_radius + 0.002,
            0.06,
        )?;
        check::in_range(
            &k("condyle_spacing"),
            self.condyle_spacing,
            self.condyle_width,
            0.12,
        )?;
        check::in_range(
            &k("lowest_point_depth"),
            self.lowest_point_depth,
            0.005,
            0.1,
        )?;
        check::in_range(&k("lowest_point_x"), self.lowest_point_x, -0.05, 0.05)?;
        check::in_range(
            &k("flank_radius"),
            self.flank_radius,
            self.edge_radius + 0.001,
            self.frontal_radius,
        )?;
        check::in_range(
            &k("flank_offset"),
            self.flank_offset,
            0.0,
            0.5 * self.condyle_width - self.edge_radius,
        )?;
        if FrontalProfile::new(self).is_none() {
            return Err(crate::Error::param(
                k("flank_radius"),
                format!(
                    "{} with flank_offset {} and edge_radius {}: the flank arc cannot reach the \
                     inner edge of a {} m wide condyle; use a smaller flank_offset or a larger \
                     flank_radius",
                    self.flank_radius, self.flank_offset, self.edge_radius, self.condyle_width
                ),
            ));
        }
        let rmin = self
            .distal_radius
            .min(self.posterior_distal_radius)
            .min(self.posterior_radius);
        check::in_range(
            &k("thickness"),
            self.thickness,
            edge_drop(self) + 0.0005,
            0.9 * rmin,
        )?;
        Ok(())
    }
}

impl Section for InsertDims {
    fn validate(&self, p: &str) -> Result<()> {
        let k = |f: &str| check::key(p, f);
        check::in_range(&k("dwell_height"), self.dwell_height, 0.001, 0.05)?;
        check::in_range(&k("ap_length"), self.ap_length, 0.01, 0.15)?;
        check::in_range(&k("ml_width"), self.ml_width, 0.02, 0.2)?;
        check::in_range(
            &k("sagittal_radius"),
            self.sagittal_radius,
            0.55 * self.ap_length,
            100.0,
        )?;
        check::in_range(
            &k("frontal_radius"),
            self.frontal_radius,
            0.55 * self.ml_width,
            100.0,
        )?;
        check::in_range(
            &k("dwell_spacing"),
            self.dwell_spacing,
            0.0,
            0.9 * self.ml_width,
        )?;
        check::in_range(
            &k("dwell_x"),
            self.dwell_x,
            -0.25 * self.ap_length,
            0.25 * self.ap_length,
        )?;
        check::in_range(
            &k("max_height"),
            self.max_height,
            self.dwell_height + 0.001,
            0.08,
        )?;
        check::in_range(
            &k("notch_width"),
            self.notch_width,
            0.0,
            0.5 * self.ml_width,
        )?;
        check::in_range(
            &k("notch_depth"),
            self.notch_depth,
            0.0,
            0.4 * self.ap_length,
        )?;
        check::in_range(&k("eminence_blend"), self.eminence_blend, 1e-5, 0.01)?;
        check::in_range(&k("eminence_height"), self.eminence_height, 0.0, 0.05)?;
        check::in_range(&k("eminence_radius"), self.eminence_radius, 0.002, 1.0)?;
        check::in_range(
            &k("eminence_start"),
            self.eminence_start,
            0.0,
            0.5 * self.ml_width,
        )?;
        let (r, hgt) = (self.eminence_radius, self.eminence_height);
        let reach = if hgt < r {
            (2.0 * r * hgt - hgt * hgt).sqrt()
        } else {
            f64::INFINITY
        };
        if reach > self.eminence_start {
            return Err(crate::Error::param(
                k("eminence_height"),
                format!(
                    "{hgt}: flanks of radius {r} m starting {} m from the midline reach at most \
                     {} m high at the midline; lower eminence_height or raise eminence_start \
                     or eminence_radius",
                    self.eminence_start,
                    if self.eminence_start < r {
                        r - (r * r - self.eminence_start.powi(2)).sqrt()
                    } else {
                        r
                    }
                ),
            ));
        }
        Ok(())
    }
}

/// One circular arc of the sagittal J-curve: centre (x, y) in the sagittal plane,
/// radius, and the range of the lowest-point angle α it covers.
#[derive(Debug, Clone, Copy)]
struct Arc {
    centre: Vector2<f64>,
    radius: f64,
    a0: f64,
    a1: f64,
}

/// The sagittal J-curve of a condyle, lowest point at the origin of the sagittal plane.
/// A point at angle α on an arc is `centre + R·(−sin α, −cos α)` (α > 0 posterior).
#[derive(Debug, Clone)]
pub struct JCurve {
    arcs: [Arc; 3],
}

impl JCurve {
    /// The curve of `d`, lowest point at (0, 0).
    pub fn new(d: &FemurDims) -> JCurve {
        let dir = |a: f64| Vector2::new(-a.sin(), -a.cos());
        let distal = Arc {
            centre: Vector2::new(0.0, d.distal_radius),
            radius: d.distal_radius,
            a0: -d.anterior_arc,
            a1: 0.0,
        };
        let pd = Arc {
            centre: Vector2::new(0.0, d.posterior_distal_radius),
            radius: d.posterior_distal_radius,
            a0: 0.0,
            a1: d.posterior_distal_arc,
        };
        let pj = pd.centre + pd.radius * dir(pd.a1);
        let post = Arc {
            centre: pj - d.posterior_radius * dir(pd.a1),
            radius: d.posterior_radius,
            a0: d.posterior_distal_arc,
            a1: d.posterior_arc_end,
        };
        JCurve {
            arcs: [distal, pd, post],
        }
    }

    /// Point and outward unit normal at lowest-point angle α (clamped to the curve).
    pub fn at(&self, alpha: f64) -> (Vector2<f64>, Vector2<f64>) {
        let arc = self
            .arcs
            .iter()
            .find(|a| alpha <= a.a1)
            .unwrap_or(&self.arcs[2]);
        let a = alpha.clamp(self.arcs[0].a0, self.arcs[2].a1);
        let n = Vector2::new(-a.sin(), -a.cos());
        (arc.centre + arc.radius * n, n)
    }

    /// Sample angles: each arc with chords whose sag is at most `tol` (chord
    /// `√(8·R·tol)`, at most 1 mm).
    fn samples(&self, tol: f64) -> Vec<f64> {
        let mut out = vec![self.arcs[0].a0];
        for arc in &self.arcs {
            let span = arc.a1 - arc.a0;
            let dtheta = arc_step(arc.radius, tol);
            let n = (span / dtheta).ceil().max(1.0) as usize;
            for i in 1..=n {
                out.push(arc.a0 + span * i as f64 / n as f64);
            }
        }
        out
    }
}

/// Angular step of an arc of radius `r` whose chords sag at most `tol` and are at most
/// 1 mm long [rad].
fn arc_step(r: f64, tol: f64) -> f64 {
    (8.0 * tol / r).sqrt().min(1e-3 / r)
}

/// The frontal (coronal) profile of a condyle's articular surface, in (u, v): u along
/// +z from the crest line, v along the J-curve's outward normal (0 at the crest,
/// negative inward), for a condyle whose intercondylar side is −u (the +z condyle; the
/// −z condyle uses it mirrored).
///
/// From the outer side inward: an edge fillet (`edge_radius`) from the outer side wall
/// at u = +w/2 (w = `condyle_width`), the crest arc (`frontal_radius`, centred on the
/// crest line) down to u = −`flank_offset`, the flank arc (`flank_radius`) tangent to it
/// there, and an edge fillet into the inner side wall at u = −w/2. Every junction is
/// tangent-continuous and the profile is convex.
#[derive(Debug, Clone, Copy)]
pub struct FrontalProfile {
    rc: f64,
    rfl: f64,
    re: f64,
    /// crest-arc angle at the outer fillet (b > 0) and at the flank (b ≤ 0)
    b_outer: f64,
    b_flank: f64,
    /// flank centre, flank angle at the inner fillet, inner fillet centre
    c_flank: Vector2<f64>,
    b_inner: f64,
    c_inner: Vector2<f64>,
    c_outer: Vector2<f64>,
}

/// The outward normal of an arc at angle `b` from −v toward +u.
fn arc_normal(b: f64) -> Vector2<f64> {
    Vector2::new(b.sin(), b.cos())
}

impl FrontalProfile {
    /// The profile of `d`; None when the flank cannot reach the inner edge (validation
    /// reports it).
    pub fn new(d: &FemurDims) -> Option<FrontalProfile> {
        let (rc, re) = (d.frontal_radius, d.edge_radius);
        let rfl = d.flank_radius.min(rc);
        let half = 0.5 * d.condyle_width;
        let centre = Vector2::new(0.0, -rc);
        let ua = (half - re) / (1.0 - re / rc);
        let b_outer = (ua / rc).asin();
        let c_outer = centre + (rc - re) * arc_normal(b_outer);
        let b_flank = -(d.flank_offset / rc).asin();
        let c_flank = centre + (rc - rfl) * arc_normal(b_flank);
        let sb = (-half + re - c_flank.x) / (rfl - re);
        if !(sb > -1.0 && sb < b_flank.sin()) {
            return None;
        }
        let b_inner = sb.asin();
        let c_inner = c_flank + (rfl - re) * arc_normal(b_inner);
        Some(FrontalProfile {
            rc,
            rfl,
            re,
            b_outer,
            b_flank,
            c_flank,
            b_inner,
            c_inner,
            c_outer,
        })
    }

    /// How far the profile drops from the crest to the start of the side walls, the
    /// deeper of the two sides [m].
    pub fn edge_drop(&self) -> f64 {
        (-self.c_outer.y).max(-self.c_inner.y)
    }

    /// The profile's v at `u` (|u| ≤ w/2) [m].
    pub fn v_at(&self, u: f64) -> f64 {
        let on = |c: Vector2<f64>, r: f64| c.y + (r * r - (u - c.x).powi(2)).max(0.0).sqrt();
        let p_outer = Vector2::new(self.rc * self.b_outer.sin(), 0.0);
        let p_flank = self.c_flank + self.rfl * arc_normal(self.b_flank);
        let p_inner = self.c_flank + self.rfl * arc_normal(self.b_inner);
        if u > p_outer.x {
            on(self.c_outer, self.re)
        } else if u >= p_flank.x {
            on(Vector2::new(0.0, -self.rc), self.rc)
        } else if u >= p_inner.x {
            on(self.c_flank, self.rfl)
        } else {
            on(self.c_inner, self.re)
        }
    }

    /// The profile's points from the outer side wall (u = +w/2) to the inner one
    /// (u = −w/2); chords sag at most `tol` (and are at most 1 mm long); a vertex on the
    /// crest line (u = 0) when the crest reaches it.
    fn points(&self, tol: f64) -> Vec<Vector2<f64>> {
        let mut out = Vec::new();
        let arc = |c: Vector2<f64>, r: f64, b0: f64, b1: f64, out: &mut Vec<_>| {
            let n = (((b0 - b1).abs() / arc_step(r, tol)).ceil() as usize).max(2);
            for i in 0..n {
                let b = b0 + (b1 - b0) * i as f64 / n as f64;
                out.push(c + r * arc_normal(b));
            }
        };
        use std::f64::consts::FRAC_PI_2;
        arc(self.c_outer, self.re, FRAC_PI_2, self.b_outer, &mut out);
        let centre = Vector2::new(0.0, -self.rc);
        // the crest in two parts, so that the crest line is a vertex
        if self.b_flank < 0.0 {
            arc(centre, self.rc, self.b_outer, 0.0, &mut out);
            arc(centre, self.rc, 0.0, self.b_flank, &mut out);
        } else {
            arc(centre, self.rc, self.b_outer, self.b_flank, &mut out);
        }
        if self.b_inner < self.b_flank {
            arc(self.c_flank, self.rfl, self.b_flank, self.b_inner, &mut out);
        }
        arc(self.c_inner, self.re, self.b_inner, -FRAC_PI_2, &mut out);
        out.push(self.c_inner + self.re * arc_normal(-FRAC_PI_2));
        out
    }
}

/// How far the frontal profile drops from the crest to the start of the side walls [m]
/// (the deeper side; infinite when the profile cannot be built).
pub fn edge_drop(d: &FemurDims) -> f64 {
    FrontalProfile::new(d).map_or(f64::INFINITY, |p| p.edge_drop())
}

/// Frontal cross-section of a condyle as a closed convex polygon in (u, v) (see
/// [`FrontalProfile`]; `inner_minus`: the intercondylar side is −u),
/// counter-clockwise seen along the sweep direction (see [`femur_mesh`]).
fn frontal_section(d: &FemurDims, tol: f64, inner_minus: bool) -> Vec<Vector2<f64>> {
    let prof = FrontalProfile::new(d).expect("validated femur dimensions");
    let half = 0.5 * d.condyle_width;
    let mut outer = prof.points(tol);
    if !inner_minus {
        // mirror u and keep the order from +u to −u
        outer = outer
            .iter()
            .rev()
            .map(|p| Vector2::new(-p.x, p.y))
            .collect();
    }
    // then down the −u side wall, across the inner face, up the +u side wall
    // (validation keeps the inner face below the edge drop, see `edge_drop`)
    let t = -d.thickness;
    let mut poly = outer;
    poly.push(Vector2::new(-half, t));
    poly.push(Vector2::new(half, t));
    poly
}

/// The femoral component as a closed, outward-wound mesh in the femur frame [m].
/// `tol` bounds the sag of the chords that approximate the arcs [m].
pub fn femur_mesh(d: &FemurDims, tol: f64) -> Mesh {
    let jc = JCurve::new(d);
    let alphas = jc.samples(tol);
    let mut mesh = Mesh::default();
    for sign in [1.0, -1.0] {
        // the +z condyle's intercondylar side is −z
        let section = frontal_section(d, tol, sign > 0.0);
        let m = section.len() as u32;
        let zc = sign * 0.5 * d.condyle_spacing;
        let base = mesh.vertices.len() as u32;
        for &a in &alphas {
            let (c, n) = jc.at(a);
            for s in &section {
                // sagittal position: crest point + v·n; lowest point at (lowest_point_x, −depth)
                let x = d.lowest_point_x + c.x + s.y * n.x;
                let y = -d.lowest_point_depth + c.y + s.y * n.y;
                mesh.vertices.push(Point3::new(x, y, zc + s.x));
            }
        }
        let ns = alphas.len() as u32;
        for i in 0..ns - 1 {
            for k in 0..m {
                let a = base + i * m + k;
                let b = base + i * m + (k + 1) % m;
                let c = a + m;
                let e = b + m;
                mesh.triangles.push([a, c, e]);
                mesh.triangles.push([a, e, b]);
            }
        }
        // end caps: fans over the convex section
        let first = base;
        let last = base + (ns - 1) * m;
        for k in 1..m - 1 {
            mesh.triangles.push([first, first + k, first + k + 1]);
            mesh.triangles.push([last, last + k + 1, last + k]);
        }
    }
    if mesh.signed_volume() < 0.0 {
        mesh.reverse();
    }
    mesh
}

/// Height of the insert's top surface above the base at (x, z) [m] (the analytic
/// surface the insert mesh samples; inside the footprint).
///
/// h = `dwell_height` + S(R_s, x − `dwell_x`) + S(R_f, ρ(z) − `dwell_spacing`/2) + E(z),
/// capped smoothly at `max_height`, where S(R, u) = R − √(R² − u²) is the sag of a
/// circle, ρ(z) = √(z² + k²) rounds the ridge between the two dishes on the midline
/// (k = `eminence_blend`; exact to k²/(2·|z|) elsewhere) and the eminence
/// E(z) = smin(S(R_e, s − |z|), H) for |z| < s (s = `eminence_start`,
/// R_e = `eminence_radius`, H = `eminence_height`), 0 outside: concave flanks tangent to
/// the dishes, a flat top. smin(a, b) = min(a, b) − max(k − |a − b|, 0)²/(4k) rounds
/// the top's edges and the cap over the height band k and is exact outside it, so the
/// flanks keep their radius up to H − k.
pub fn insert_height(d: &InsertDims, x: f64, z: f64) -> f64 {
    let sag = |r: f64, u: f64| {
        let u = u.abs().min(0.999 * r);
        r - (r * r - u * u).sqrt()
    };
    let k = d.eminence_blend;
    // smooth minimum with compact support: exact where |a − b| ≥ k, k/4 below
    // min(a, b) where a = b
    let smin = |a: f64, b: f64| {
        let h = (k - (a - b).abs()).max(0.0);
        a.min(b) - h * h / (4.0 * k)
    };
    let s = sag(d.sagittal_radius, x - d.dwell_x);
    let rho = (z * z + k * k).sqrt();
    let dish = sag(d.frontal_radius, rho - 0.5 * d.dwell_spacing);
    let inward = d.eminence_start - z.abs();
    let e = if inward > 0.0 && d.eminence_height > 0.0 {
        smin(sag(d.eminence_radius, inward), d.eminence_height)
    } else {
        0.0
    };
    let h = d.dwell_height + s + dish + e.max(0.0);
    // a smooth cap at max_height
    smin(h, d.max_height)
}

/// Distance from the footprint's centre to its boundary along the direction `phi`
/// (angle from +X toward +Z) [m]: the superellipse, dented posteriorly by the PCL notch.
/// The notch is a raised-cosine dent of depth `notch_depth` whose width at half depth is
/// about `notch_width`; the footprint stays star-shaped about its centre, which the polar
/// mesh of [`insert_mesh`] needs.
pub fn footprint_radius(d: &InsertDims, phi: f64) -> f64 {
    let a = 0.5 * d.ap_length;
    let b = 0.5 * d.ml_width;
    let (c, s) = (phi.cos(), phi.sin());
    let r_se = ((c / a).powi(4) + (s / b).powi(4)).powf(-0.25);
    if d.notch_depth <= 0.0 || d.notch_width <= 0.0 {
        return r_se;
    }
    let beta = (2.0 * (0.5 * d.notch_width / a).min(1.0).asin()).min(PI / 3.0);
    // angular distance from the posterior direction (φ = π)
    let dphi = (phi.rem_euclid(2.0 * PI) - PI).abs();
    if dphi >= beta {
        return r_se;
    }
    let w = (0.5 * PI * dphi / beta).cos();
    r_se - d.notch_depth * w * w
}

/// The tibial insert as a closed, outward-wound mesh in the global frame [m], base at
/// Y = 0; the top surface's edges sag at most `tol` over the dishes (and are at most
/// 0.5 mm long).
pub fn insert_mesh(d: &InsertDims, tol: f64) -> Mesh {
    let rmin = d.sagittal_radius.min(d.frontal_radius);
    let rmin = if d.eminence_height > 0.0 {
        rmin.min(d.eminence_radius)
    } else {
        rmin
    };
    let spacing = (8.0 * rmin * tol).sqrt().min(5e-4);
    let rmax = 0.5 * d.ap_length.max(d.ml_width);
    let nphi = ((2.0 * PI * rmax / spacing).ceil() as usize).max(64);
    let nr = ((rmax / spacing).ceil() as usize).max(8);
    let mut mesh = Mesh::default();
    // top: centre vertex, then rings s = 1..=nr (s = 1 is the boundary ring)
    let centre_h = insert_height(d, 0.0, 0.0);
    mesh.vertices.push(Point3::new(0.0, centre_h, 0.0));
    let phis: Vec<f64> = (0..nphi)
        .map(|k| 2.0 * PI * k as f64 / nphi as f64)
        .collect();
    let radii: Vec<f64> = phis.iter().map(|&p| footprint_radius(d, p)).collect();
    for r in 1..=nr {
        let s = r as f64 / nr as f64;
        for (k, &p) in phis.iter().enumerate() {
            let rr = s * radii[k];
            let (x, z) = (rr * p.cos(), rr * p.sin());
            mesh.vertices
                .push(Point3::new(x, insert_height(d, x, z), z));
        }
    }
    let ring = |r: usize, k: usize| (1 + (r - 1) * nphi + (k % nphi)) as u32;
    // Winding: seen from above (+Y), going from +X toward +Z is clockwise
    // (X × Z = −Y), so the top triangles list vertices in decreasing φ order.
    for k in 0..nphi {
        mesh.triangles.push([0, ring(1, k + 1), ring(1, k)]);
    }
    for r in 1..nr {
        for k in 0..nphi {
            let (a, b) = (ring(r, k), ring(r, k + 1));
            let (c, e) = (ring(r + 1, k), ring(r + 1, k + 1));
            mesh.triangles.push([a, b, e]);
            mesh.triangles.push([a, e, c]);
        }
    }
    // bottom ring at Y = 0 and centre, then side walls
    let bc = mesh.vertices.len() as u32;
    mesh.vertices.push(Point3::new(0.0, 0.0, 0.0));
    let b0 = mesh.vertices.len() as u32;
    for (k, &p) in phis.iter().enumerate() {
        let rr = radii[k];
        mesh.vertices
            .push(Point3::new(rr * p.cos(), 0.0, rr * p.sin()));
    }
    let bring = |k: usize| b0 + (k % nphi) as u32;
    for k in 0..nphi {
        mesh.triangles.push([bc, bring(k), bring(k + 1)]);
        let (t0, t1) = (ring(nr, k), ring(nr, k + 1));
        let (u0, u1) = (bring(k), bring(k + 1));
        mesh.triangles.push([t0, t1, u1]);
        mesh.triangles.push([t0, u1, u0]);
    }
    if mesh.signed_volume() < 0.0 {
        mesh.reverse();
    }
    mesh
}

/// Femur-frame positions of the two lowest points (+Z condyle first) [m].
pub fn lowest_points(d: &FemurDims) -> [Point3<f64>; 2] {
    let z = 0.5 * d.condyle_spacing;
    let y = -d.lowest_point_depth;
    [
        Point3::new(d.lowest_point_x, y, z),
        Point3::new(d.lowest_point_x, y, -z),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn jcurve_is_tangent_continuous_with_the_given_radii() {
        let d = FemurDims::default();
        let jc = JCurve::new(&d);
        for &a in &[0.0, d.posterior_distal_arc] {
            let (p0, n0) = jc.at(a - 1e-9);
            let (p1, n1) = jc.at(a + 1e-9);
            assert!((p0 - p1).norm() < 1e-9, "position jump at {a}");
            assert!((n0 - n1).norm() < 1e-8, "normal jump at {a}");
        }
        // lowest point at the origin, curvature radius from three close points
        let (p, _) = jc.at(0.0);
        assert!(p.norm() < 1e-15);
        let radius_at = |a: f64| {
            let h = 1e-4;
            let (pa, _) = jc.at(a - h);
            let (pb, _) = jc.at(a);
            let (pc, _) = jc.at(a + h);
            // circumradius
            let (ab, bc, ca) = ((pb - pa).norm(), (pc - pb).norm(), (pa - pc).norm());
            let area2 = ((pb - pa).x * (pc - pa).y - (pb - pa).y * (pc - pa).x).abs();
            ab * bc * ca / (2.0 * area2)
        };
        assert!((radius_at(-0.3) - d.distal_radius).abs() < 1e-6);
        assert!((radius_at(0.6) - d.posterior_distal_radius).abs() < 1e-6);
        assert!((radius_at(2.0) - d.posterior_radius).abs() < 1e-6);
    }

    #[test]
    fn femur_mesh_is_closed_outward_and_has_its_lowest_points_where_specified() {
        let d = FemurDims::default();
        let m = femur_mesh(&d, 1e-5);
        assert_eq!(m.boundary_edge_count(), 0);
        assert!(m.signed_volume() > 0.0);
        let mut c = m.clone();
        let r = c.orient(crate::geometry::mesh::Outward::AwayFrom(Point3::origin()));
        assert_eq!((r.flipped_for_consistency, r.components_reversed), (0, 0));
        assert_eq!(r.components, 2);
        let b = m.bounds().unwrap();
        assert!((b.min.y + d.lowest_point_depth).abs() < 1e-9, "{}", b.min.y);
        let half_w = 0.5 * (d.condyle_spacing + d.condyle_width);
        assert!((b.max.z - half_w).abs() < 1e-9 && (b.min.z + half_w).abs() < 1e-9);
    }

    #[test]
    fn insert_mesh_is_closed_with_dwells_at_the_given_height() {
        let d = InsertDims::default();
        let m = insert_mesh(&d, 1e-4);
        assert_eq!(m.boundary_edge_count(), 0);
        assert!(m.signed_volume() > 0.0);
        let mut c = m.clone();
        let r = c.orient(crate::geometry::mesh::Outward::Along(Vector3::y()));
        assert_eq!((r.flipped_for_consistency, r.components_reversed), (0, 0));
        let zc = 0.5 * d.dwell_spacing;
        // the ridge rounding ρ = √(z² + k²) is exact to k²/(2·z_c) at the dwell
        assert!((insert_height(&d, d.dwell_x, zc) - d.dwell_height).abs() < 1e-6);
        assert!(insert_height(&d, 0.01, zc) > d.dwell_height);
        assert!(insert_height(&d, 0.0, 0.0) > d.dwell_height + 0.001);
        let b = m.bounds().unwrap();
        assert!((b.max.z - 0.5 * d.ml_width).abs() < 1e-4);
        assert!(b.min.y.abs() < 1e-15);
    }
}

#[cfg(test)]
mod profile_tests {
    use super::*;

    /// v(u) of the profile and its slope, by central differences.
    fn slope(p: &FrontalProfile, u: f64) -> f64 {
        let h = 1e-7;
        (p.v_at(u + h) - p.v_at(u - h)) / (2.0 * h)
    }

    #[test]
    fn frontal_profile_is_tangent_continuous_convex_and_has_the_given_radii() {
        let d = FemurDims::default();
        let p = FrontalProfile::new(&d).unwrap();
        let half = 0.5 * d.condyle_width;
        assert!(p.v_at(0.0).abs() < 1e-12);
        // convex: the slope never increases from the inner to the outer side, no jumps
        let n = 4000;
        let mut last = f64::INFINITY;
        let mut prev_v = p.v_at(-half + 1e-6);
        for i in 1..n {
            let u = -half + 1e-6 + (2.0 * half - 2e-6) * i as f64 / n as f64;
            let s = slope(&p, u);
            assert!(s <= last + 1e-6, "slope rises at u = {u}: {last} -> {s}");
            let v = p.v_at(u);
            assert!((v - prev_v).abs() < 2e-4, "jump at u = {u}");
            last = s;
            prev_v = v;
        }
        // curvature radius of the flank 3 mm inward of its start: |v''|^-1 (slopes small)
        let u = -d.flank_offset - 0.003;
        let h = 1e-5;
        let v2 = (p.v_at(u + h) - 2.0 * p.v_at(u) + p.v_at(u - h)) / (h * h);
        let s = slope(&p, u);
        let r = (1.0 + s * s).powf(1.5) / v2.abs();
        assert!((r - d.flank_radius).abs() < 1e-4 * d.flank_radius, "{r}");
        // the crest is flat: within 10 µm of the crest line from the flank to 5 mm out
        for u in [-d.flank_offset, 0.0, 0.005] {
            assert!(p.v_at(u).abs() < 1e-5, "{u}: {}", p.v_at(u));
        }
        // the polygon's points lie on v_at
        for q in p.points(1e-6) {
            if q.x.abs() < half - 1e-9 {
                assert!((q.y - p.v_at(q.x)).abs() < 1e-9, "{q:?}");
            }
        }
    }

    #[test]
    fn eminence_rises_from_the_dish_along_its_radius_to_its_height() {
        let d = InsertDims::default();
        let x = d.dwell_x;
        let dish = insert_height(&d, x, d.eminence_start + 1e-4);
        assert!((dish - d.dwell_height).abs() < 1e-5, "{dish}");
        for inward in [0.002, 0.005, 0.008] {
            let z = d.eminence_start - inward;
            let r = d.eminence_radius;
            let want =
                insert_height(&d, x, d.eminence_start) + r - (r * r - inward * inward).sqrt();
            let got = insert_height(&d, x, z);
            assert!((got - want).abs() < 2e-5, "{inward}: {got} vs {want}");
            // and the same on the other side
            assert!((insert_height(&d, x, -z) - got).abs() < 1e-12);
        }
        let top = insert_height(&d, x, 0.0);
        assert!(
            (top - d.dwell_height - d.eminence_height).abs() < 1e-4,
            "{top}"
        );
        // bad combinations are refused with the key named
        let bad = InsertDims {
            eminence_height: 0.02,
            ..InsertDims::default()
        };
        let e = bad.validate("geometry.insert").unwrap_err().to_string();
        assert!(e.contains("geometry.insert.eminence_height"), "{e}");
        let bad = FemurDims {
            flank_offset: 0.0,
            flank_radius: 0.006,
            ..FemurDims::default()
        };
        let e = bad.validate("geometry.femur").unwrap_err().to_string();
        assert!(e.contains("geometry.femur.flank_radius"), "{e}");
    }
}
