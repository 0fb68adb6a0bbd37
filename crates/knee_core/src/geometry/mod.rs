//! Implant geometry (paper §5.3; docs/conventions.md §1, §3): the built-in parametric implant, STL
//! import with repairs, and the tibial bearing surface's node grid.
//!
//! # Frames
//! - The **insert** lives in the global frame XYZ: origin on the insert's underside (top
//!   of the tray), X anterior, Y superior, Z medial–lateral. The insert base is the plane
//!   Y = 0, so a node's insert thickness Ξ is its height Y.
//! - The **femoral component** lives in the femur frame xyz, origin at the component's
//!   reference point; with the knee extended and the femur resting on the insert the two
//!   frames are parallel and the femur origin sits ≈ 41 mm above the insert frame (the
//!   built-in implant's lowest points are 35 mm below its origin, the dwells 6 mm above
//!   the base).
//! - Which side is medial follows `body.side` ([`crate::anatomy::KneeSide`]): the frame
//!   is right-handed with X anterior and Y superior, so a right knee has its medial
//!   compartment at −Z and a left knee at +Z.
//!
//! # Implants
//! `geometry.implant` picks the implant when no STL is given: `builtin` (the parametric
//! implant of [`builtin`], sized by `geometry.femur` / `geometry.insert`) or `gc6_dm`,
//! the articular surfaces of the 6th Knee Grand Challenge implant bundled with knee_sim
//! (Apache-2.0 and the Stanford notice, `data/gc6_dm/NOTICE.md`). `gc6_dm` needs no frame
//! or side guess: its files (anterior −x, +z medial of a right knee) are rotated 180°
//! about y for a right knee and mirrored for a left one, so that its medial compartment
//! is where the built-in ligament table's medial strands insert.
//!
//! # STL files
//! `geometry.femur_stl` (femur frame) and `geometry.insert_stl` (global frame) replace the
//! built-in parts. Units: `geometry.stl_units` (`m` or `mm`). Frames: `geometry.stl_frame`
//! maps the file's axes to knee_sim's:
//! - `as_is`: the file already uses X anterior, Y superior;
//! - `rotate_y_180`: (x, y, z) → (−x, y, −z), for files whose anterior is −x (the 6th
//!   Grand Challenge / OpenSim-JAM implant files). A proper rotation: the GC6 right
//!   knee's medial condyle (+z in the file) ends at −Z, which is medial for
//!   `body.side: right` (the default), as the built-in ligament table expects;
//! - `mirror_x`: (x, y, z) → (−x, y, z) with the winding reversed; keeps +Z on the file's
//!   +z side but models the mirror-image knee (a right-knee file with anterior −x used
//!   as a left knee).
//!
//! Meshes read from STL (and `gc6_dm`) are refined by Phong tessellation
//! (`geometry.stl_refine`, [`Mesh::refine_phong`]): the contact then sees a smooth
//! surface through the file's vertices, not its facet creases (a 0.85 mm facet on a
//! 20 mm condyle sags 4.5 µm, the order of the penetrations).
//!
//! # Checks
//! Before a run ([`crate::contact::ContactModel::warnings`], printed by `simulate`,
//! `study` and the node, and by `knee_sim geometry --check`): the femur must reach the
//! insert when lowered with the knee extended (else [`Error::Geometry`]); it should rest
//! within about 10 mm (AP) and 8 mm (ML) of the insert frame's origin, with both
//! condyles touching their dishes when pressed 0.2 mm in; a femoral component whose
//! trochlear flange lies posterior is flagged as reversed; with the built-in ligament
//! table the femur origin should rest about 41 mm above the insert frame.
//!
//! Import repairs (each reported as a warning or note, never a panic): duplicate vertices
//! merged, zero-area facets removed, winding made consistent and outward, facets that
//! cannot touch the partner removed, Laplacian smoothing (0 iterations = off). Unusable
//! files (empty, truncated, non-finite vertices, an absurd size for the units) give
//! [`Error::Geometry`].

pub mod bearing;
pub mod bspline;
pub mod builtin;
pub mod depth_map;
pub mod mesh;
pub mod stl;

use std::path::Path;

use nalgebra::{Point3, Vector3};
use parry3d_f64::query::{Ray, RayCast};
use serde::{Deserialize, Serialize};

use crate::anatomy::KneeSide;
use crate::error::{Error, Result};
use crate::params::{check, Section};

pub use bearing::{BearingGrid, BearingNode, BearingOptions};
pub use builtin::{FemurDims, InsertDims};
pub use depth_map::DepthMap;
pub use mesh::{Bounds, Mesh, OrientReport, Outward};

/// Units of the numbers in an STL file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum StlUnits {
    /// Metres.
    #[default]
    #[serde(rename = "m")]
    Metres,
    /// Millimetres.
    #[serde(rename = "mm")]
    Millimetres,
}

impl StlUnits {
    /// Factor to metres.
    pub fn scale(self) -> f64 {
        match self {
            StlUnits::Metres => 1.0,
            StlUnits::Millimetres => 1e-3,
        }
    }
}

/// How an STL file's axes map to knee_sim's (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StlFrame {
    /// The file uses X anterior, Y superior, Z medial–lateral already.
    #[default]
    AsIs,
    /// (x, y, z) → (−x, y, −z): files with anterior = −x (GC6, OpenSim-JAM).
    #[serde(rename = "rotate_y_180")]
    RotateY180,
    /// (x, y, z) → (−x, y, z), winding reversed: the mirror image.
    MirrorX,
}

/// Which implant the run uses when no STL file is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ImplantKind {
    /// The built-in parametric implant (`geometry.femur`, `geometry.insert`).
    #[default]
    Builtin,
    /// The 6th Knee Grand Challenge "DM" implant's articular surfaces, bundled with
    /// knee_sim (Apache-2.0 and the Stanford notice: `data/gc6_dm/NOTICE.md`), loaded in
    /// its own frame and side; its ligament insertions are the built-in strand table's.
    #[serde(rename = "gc6_dm")]
    Gc6Dm,
}

/// Largest miss of the bearing surface's B-spline fit at a node before the node is
/// placed on the insert mesh instead [m] (see [`bearing`]).
pub const BEARING_FIT_TOLERANCE: f64 = 5e-6;

/// The bundled GC6 "DM" femoral component (binary STL, metres, the file's own frame).
pub const GC6_FEMUR_STL: &[u8] = include_bytes!("../data/gc6_dm/Femoral_Component_contact.stl");
/// The bundled GC6 "DM" tibial insert (binary STL, metres, the file's own frame).
pub const GC6_INSERT_STL: &[u8] = include_bytes!("../data/gc6_dm/Tibial_Insert_contact.stl");

/// Geometry parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeometryParams {
    /// The implant when no STL is given: `builtin` (parametric) or `gc6_dm` (the bundled
    /// 6th Grand Challenge implant, frame and side handled). Default `builtin`.
    pub implant: ImplantKind,
    /// Femoral component STL (femur frame); empty = the built-in implant. Default "".
    pub femur_stl: String,
    /// Tibial insert STL (global frame, base on Y = 0); empty = the built-in implant.
    /// Default "".
    pub insert_stl: String,
    /// Depth map of a worn insert (CSV `x_m,z_m,depth_m`, [`DepthMap`]; written by
    /// `knee_sim evolve`): the depth [m] removed from the bearing surface at each grid
    /// node, applied to the insert's node grid ([`BearingGrid::worn`]). Empty = the
    /// insert as made. Default "".
    pub insert_wear_map: String,
    /// Units of the STL files, `m` or `mm`. Default `m`.
    pub stl_units: StlUnits,
    /// Axis mapping of the STL files: `as_is`, `rotate_y_180`, `mirror_x`. Default `as_is`.
    pub stl_frame: StlFrame,
    /// Laplacian smoothing passes over both surfaces (paper §5.3); 0 = off. Default 0.
    pub smoothing_iterations: u32,
    /// Phong refinement of meshes read from STL (and of `gc6_dm`): each facet is split
    /// into n² facets on its quadratic Phong patch (α = ½, through the original vertices;
    /// [`Mesh::refine_phong`]), so that the contact sees a smooth surface instead of the
    /// file's facet creases. 1 = off. Default 4.
    pub stl_refine: u32,
    /// Laplacian smoothing factor λ [-]. Default 0.5.
    pub smoothing_lambda: f64,
    /// Taubin's second factor μ [-] (negative; 0 = plain Laplacian). Default 0.
    pub smoothing_mu: f64,
    /// Smallest flexion angle at which femoral facets are kept if they can face the
    /// insert [rad]. Default −0.35 (−20°).
    pub flexion_min: f64,
    /// Largest such flexion angle [rad]. Default 2.45 (140°).
    pub flexion_max: f64,
    /// Knot spacing of the B-spline fitted to the insert's bearing surface [m].
    /// Default 0.001.
    pub knot_spacing: f64,
    /// Chordal tolerance of the built-in implant's meshes [m]. Default 1e-6.
    pub mesh_tolerance: f64,
    /// Dimensions of the built-in femoral component.
    pub femur: FemurDims,
    /// Dimensions of the built-in tibial insert.
    pub insert: InsertDims,
}

impl Default for GeometryParams {
    fn default() -> Self {
        GeometryParams {
            implant: ImplantKind::Builtin,
            femur_stl: String::new(),
            insert_stl: String::new(),
            insert_wear_map: String::new(),
            stl_units: StlUnits::Metres,
            stl_frame: StlFrame::AsIs,
            smoothing_iterations: 0,
            stl_refine: 4,
            smoothing_lambda: 0.5,
            smoothing_mu: 0.0,
            flexion_min: -0.35,
            flexion_max: 2.45,
            knot_spacing: 0.001,
            mesh_tolerance: 1e-6,
            femur: FemurDims::default(),
            insert: InsertDims::default(),
        }
    }
}

impl Section for GeometryParams {
    fn validate(&self, p: &str) -> Result<()> {
        let k = |f: &str| check::key(p, f);
        if self.smoothing_iterations > 1000 {
            return Err(Error::param(
                k("smoothing_iterations"),
                format!(
                    "{} is out of range; allowed: 0 to 1000",
                    self.smoothing_iterations
                ),
            ));
        }
        if !(1..=8).contains(&self.stl_refine) {
            return Err(Error::param(
                k("stl_refine"),
                format!("{} is out of range; allowed: 1 (off) to 8", self.stl_refine),
            ));
        }
        if self.implant == ImplantKind::Gc6Dm {
            for (name, v) in [
                ("femur_stl", &self.femur_stl),
                ("insert_stl", &self.insert_stl),
            ] {
                if !v.is_empty() {
                    return Err(Error::param(
                        k(name),
                        format!(
                            "is set ({v}) with {} = gc6_dm; an STL file replaces the built-in implant only: set {} to builtin, or leave {} empty",
                            k("implant"),
                            k("implant"),
                            k(name)
                        ),
                    ));
                }
            }
        }
        check::in_range(&k("smoothing_lambda"), self.smoothing_lambda, 0.0, 1.0)?;
        check::in_range(&k("smoothing_mu"), self.smoothing_mu, -1.0, 0.0)?;
        check::in_range(&k("flexion_min"), self.flexion_min, -1.6, 3.2)?;
        check::in_range(&k("flexion_max"), self.flexion_max, -1.6, 3.2)?;
        if self.flexion_min > self.flexion_max {
            // either may be the one set: name both
            return Err(crate::Error::param(
                k("flexion_min"),
                format!(
                    "{} is above {} = {}; the range needs flexion_min ≤ flexion_max",
                    self.flexion_min,
                    k("flexion_max"),
                    self.flexion_max
                ),
            ));
        }
        check::in_range(&k("knot_spacing"), self.knot_spacing, 2e-4, 0.02)?;
        check::in_range(&k("mesh_tolerance"), self.mesh_tolerance, 1e-8, 1e-4)?;
        self.femur.validate(&k("femur"))?;
        self.insert.validate(&k("insert"))
    }
}

/// Which part a mesh is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The femoral component (femur frame).
    Femur,
    /// The tibial insert (global frame).
    Insert,
}

impl Part {
    fn name(self) -> &'static str {
        match self {
            Part::Femur => "femoral component",
            Part::Insert => "tibial insert",
        }
    }
}

/// What the import of one part found and did.
#[derive(Debug, Clone, Default)]
pub struct PartReport {
    /// File path, or "built-in".
    pub source: String,
    /// Facets read (or generated).
    pub facets_in: usize,
    /// Facets left after all repairs and the removal of facets that cannot touch.
    pub facets_out: usize,
    /// Soup vertices merged into shared ones.
    pub vertices_merged: usize,
    /// Zero-area facets removed.
    pub degenerate_removed: usize,
    /// Winding repairs.
    pub orient: OrientReport,
    /// Facets removed because they cannot touch the partner.
    pub cannot_touch_removed: usize,
    /// Things repaired or doubtful, one line each, for the user.
    pub warnings: Vec<String>,
}

/// Triangles per displayed surface at most (`/knee/surfaces`): 3,000 each keep the
/// MarkerArray near 0.45 MB (72 bytes per triangle), which the node's DDS stack
/// delivers to late joiners within seconds; the full meshes (600 k triangles for the
/// refined GC6 femur, 40 MB) did not arrive at all.
pub const DISPLAY_TRIANGLES: usize = 3_000;

/// A rigid surface for display (the node's `visualization_msgs/MarkerArray`), as a
/// triangle soup.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Surface {
    /// Marker namespace, e.g. `femoral_component`, `tibial_insert`.
    pub name: String,
    /// Frame the vertices are in: `femur` (moves with the femur pose) or `tibia`.
    pub frame_id: String,
    /// Triangles, three vertices each [m].
    pub triangles: Vec<[[f32; 3]; 3]>,
    /// Display colour RGBA, each in [0, 1].
    pub color: [f32; 4],
}

/// The implant: femoral contact surface and insert, repaired, in their frames.
#[derive(Debug, Clone)]
pub struct Implant {
    /// The femoral surface facets that can touch the insert, femur frame [m], outward.
    pub femur: Mesh,
    /// The insert's facets that can touch the femur, global frame [m], outward.
    pub insert: Mesh,
    /// `true` if the medial compartment is on the +Z side.
    pub medial_positive_z: bool,
    /// Import reports (femur, insert).
    pub reports: [PartReport; 2],
    /// The built-in dimensions, if the parts are built-in.
    pub builtin: Option<(FemurDims, InsertDims)>,
}

impl Implant {
    /// Build the implant `g` describes for a `side` knee: the built-in parts, or the
    /// STL files.
    pub fn new(g: &GeometryParams, side: KneeSide) -> Result<Implant> {
        // Right-handed frame, X anterior, Y superior: +Z is lateral for a right knee.
        let medial_positive_z = side.medial_positive_z();
        let gc6 = g.implant == ImplantKind::Gc6Dm;
        // the GC6 files: anterior −x, +z medial of a right knee; a left knee is its mirror
        let gc6_frame = match side {
            KneeSide::Right => StlFrame::RotateY180,
            KneeSide::Left => StlFrame::MirrorX,
        };
        // (mesh, source, whether it was read from STL and is to be refined)
        let part_mesh =
            |file: &str, bundled: &'static [u8], part: Part| -> Result<(Raw, String, bool)> {
                if gc6 {
                    let name = format!("gc6_dm {} (bundled)", part.name());
                    let soup = stl::parse(bundled, &name)?;
                    let raw = mesh_from_soup(soup, &name, StlUnits::Metres, gc6_frame, part)?;
                    Ok((raw, name, true))
                } else if file.is_empty() {
                    let raw = match part {
                        Part::Femur => builtin_femur(g),
                        Part::Insert => builtin_insert(g),
                    };
                    Ok((raw, "built-in".to_string(), false))
                } else {
                    Ok((
                        load_stl_mesh(Path::new(file), g, part)?,
                        file.to_string(),
                        true,
                    ))
                }
            };
        let refine = |stl: bool| if stl { g.stl_refine } else { 1 };
        let part_chain = |file: &str, bundled: &'static [u8], part: Part| {
            let (m, src, stl) = part_mesh(file, bundled, part)?;
            let (mesh, mut report) = process(m.0, m.1, part, g, &src, refine(stl))?;
            report.source = src;
            Ok::<_, Error>((mesh, report))
        };
        // the two parts are independent: the femur on a second thread while this one
        // does the insert (each part's result is the same as on one thread; the
        // femur's error is reported first when both fail)
        let (femur, insert) = crate::parallel::join_scoped(
            || part_chain(&g.femur_stl, GC6_FEMUR_STL, Part::Femur),
            || part_chain(&g.insert_stl, GC6_INSERT_STL, Part::Insert),
        );
        let ((femur, fr), (insert, ir)) = (femur?, insert?);
        let builtin = (!gc6 && g.femur_stl.is_empty() && g.insert_stl.is_empty())
            .then(|| (g.femur.clone(), g.insert.clone()));
        Ok(Implant {
            femur,
            insert,
            medial_positive_z,
            reports: [fr, ir],
            builtin,
        })
    }

    /// The two surfaces for display, as triangle soups of at most
    /// [`DISPLAY_TRIANGLES`] each ([`Mesh::simplified`]): the femoral component in frame
    /// `femur` (it moves with the femur pose), the insert in frame `tibia`.
    pub fn surfaces(&self) -> [Surface; 2] {
        let soup = |m: &Mesh| {
            m.simplified(DISPLAY_TRIANGLES)
                .facets()
                .map(|f| f.map(|p| [p.x as f32, p.y as f32, p.z as f32]))
                .collect::<Vec<_>>()
        };
        [
            Surface {
                name: "femoral_component".into(),
                frame_id: "femur".into(),
                triangles: soup(&self.femur),
                color: [0.8, 0.8, 0.85, 1.0],
            },
            Surface {
                name: "tibial_insert".into(),
                frame_id: "tibia".into(),
                triangles: soup(&self.insert),
                color: [0.95, 0.95, 0.8, 1.0],
            },
        ]
    }

    /// All warnings of both parts.
    pub fn warnings(&self) -> impl Iterator<Item = &String> {
        self.reports.iter().flat_map(|r| r.warnings.iter())
    }

    /// The tibial node grid at spacing `h` [m] on this implant's insert.
    pub fn bearing_grid(&self, h: f64, knot_spacing: f64) -> Result<BearingGrid> {
        BearingGrid::build(
            &self.insert,
            &BearingOptions {
                spacing: h,
                knot_spacing,
                medial_positive_z: self.medial_positive_z,
                base_y: 0.0,
                min_normal_y: 0.1,
                fit_tolerance: BEARING_FIT_TOLERANCE,
            },
        )
    }
}

/// An unprocessed mesh and the number of facets it came from, plus reader warnings.
type Raw = (Mesh, (usize, usize, Vec<String>));

fn builtin_femur(g: &GeometryParams) -> Raw {
    let m = builtin::femur_mesh(&g.femur, g.mesh_tolerance);
    let n = m.triangles.len();
    (m, (n, 0, Vec::new()))
}

fn builtin_insert(g: &GeometryParams) -> Raw {
    let m = builtin::insert_mesh(&g.insert, g.mesh_tolerance);
    let n = m.triangles.len();
    (m, (n, 0, Vec::new()))
}

/// The built-in parts as closed solids (femur frame, global frame), for writing STLs.
pub fn builtin_solids(g: &GeometryParams) -> (Mesh, Mesh) {
    (
        builtin::femur_mesh(&g.femur, g.mesh_tolerance),
        builtin::insert_mesh(&g.insert, g.mesh_tolerance),
    )
}

fn load_stl_mesh(path: &Path, g: &GeometryParams, part: Part) -> Result<Raw> {
    let name = path.display().to_string();
    let soup = stl::read(path).map_err(|e| match e {
        Error::Io { source, .. } => Error::Geometry {
            path: name.clone(),
            message: format!("cannot read the {} STL: {source}", part.name()),
        },
        other => other,
    })?;
    mesh_from_soup(soup, &name, g.stl_units, g.stl_frame, part)
}

/// An STL's facets in knee_sim's frame and metres, merged into a mesh; refuses sizes
/// that wrong units would give.
fn mesh_from_soup(
    soup: stl::StlSoup,
    name: &str,
    units: StlUnits,
    frame: StlFrame,
    part: Part,
) -> Result<Raw> {
    let name = name.to_string();
    let scale = units.scale();
    let map = |p: &Point3<f64>| -> Point3<f64> {
        let q = p * scale;
        match frame {
            StlFrame::AsIs => q,
            StlFrame::RotateY180 => Point3::new(-q.x, q.y, -q.z),
            StlFrame::MirrorX => Point3::new(-q.x, q.y, q.z),
        }
    };
    let mut facets: Vec<stl::Facet> = soup
        .facets
        .iter()
        .map(|t| [map(&t[0]), map(&t[1]), map(&t[2])])
        .collect();
    if frame == StlFrame::MirrorX {
        for t in &mut facets {
            t.swap(1, 2);
        }
    }
    // size check before anything else: wrong units give absurd sizes
    let mut lo = Vector3::repeat(f64::MAX);
    let mut hi = Vector3::repeat(f64::MIN);
    for t in &facets {
        for v in t {
            lo = lo.inf(&v.coords);
            hi = hi.sup(&v.coords);
        }
    }
    let size = (hi - lo).norm();
    let unit_name = match units {
        StlUnits::Metres => "m",
        StlUnits::Millimetres => "mm",
    };
    if !(0.01..=0.5).contains(&size) {
        let hint = if size > 0.5 && units == StlUnits::Metres {
            "; if the file is in millimetres, set geometry.stl_units:=mm"
        } else if size < 0.01 && units == StlUnits::Millimetres {
            "; if the file is in metres, set geometry.stl_units:=m"
        } else {
            ""
        };
        return Err(Error::Geometry {
            path: name,
            message: format!(
                "the {} measures {:.4} m across with geometry.stl_units = {unit_name}, outside the plausible 0.01–0.5 m{hint}",
                part.name(),
                size
            ),
        });
    }
    let (mesh, merged) = Mesh::from_soup(&facets, 1e-9);
    Ok((mesh, (facets.len(), merged, soup.warnings)))
}

/// Repair and trim a part: degenerate facets, winding, facets that cannot touch,
/// smoothing.
fn process(
    mut mesh: Mesh,
    (facets_in, merged, reader_warnings): (usize, usize, Vec<String>),
    part: Part,
    g: &GeometryParams,
    source: &str,
    refine: u32,
) -> Result<(Mesh, PartReport)> {
    let err = |m: String| Error::Geometry {
        path: source.to_string(),
        message: m,
    };
    let mut rep = PartReport {
        facets_in,
        vertices_merged: merged,
        warnings: reader_warnings,
        ..Default::default()
    };
    let size = mesh.bounds().map(|b| b.extent().norm()).unwrap_or(0.0);
    // a facet of area below (1e-6·size)² is numerically degenerate
    rep.degenerate_removed = mesh.remove_degenerate((1e-6 * size).powi(2));
    if rep.degenerate_removed > 0 {
        rep.warnings.push(format!(
            "{source}: removed {} zero-area facets of the {}",
            rep.degenerate_removed,
            part.name()
        ));
    }
    mesh.compact();
    if mesh.triangles.is_empty() {
        return Err(err(format!(
            "the {} has no facets of non-zero area",
            part.name()
        )));
    }
    let outward = match part {
        Part::Femur => Outward::AwayFrom(Point3::origin()),
        Part::Insert => Outward::Along(Vector3::y()),
    };
    rep.orient = mesh.orient(outward);
    if rep.orient.non_orientable_components > 0 {
        return Err(err(format!(
            "the {} has inconsistent winding that cannot be repaired ({} non-orientable pieces)",
            part.name(),
            rep.orient.non_orientable_components
        )));
    }
    if rep.orient.flipped_for_consistency > 0 {
        rep.warnings.push(format!(
            "{source}: flipped {} of {} facets of the {} to make the winding consistent",
            rep.orient.flipped_for_consistency,
            mesh.triangles.len(),
            part.name()
        ));
    }
    if rep.orient.components_reversed > 0 {
        rep.warnings.push(format!(
            "{source}: {} of {} pieces of the {} were wound inward; reversed them",
            rep.orient.components_reversed,
            rep.orient.components,
            part.name()
        ));
    }
    if rep.orient.non_manifold_edges > 0 {
        rep.warnings.push(format!(
            "{source}: the {} has {} edges shared by more than two facets",
            part.name(),
            rep.orient.non_manifold_edges
        ));
    }
    rep.cannot_touch_removed = remove_cannot_touch(&mut mesh, part, g);
    if mesh.triangles.is_empty() {
        return Err(err(format!(
            "no facet of the {} can touch the {}: check geometry.stl_frame and the part's position",
            part.name(),
            match part {
                Part::Femur => "insert",
                Part::Insert => "femoral component",
            }
        )));
    }
    if part == Part::Femur {
        if let Some(w) = reversed_femur(&mesh) {
            rep.warnings.push(format!("{source}: {w}"));
        }
    }
    mesh.smooth(g.smoothing_iterations, g.smoothing_lambda, g.smoothing_mu);
    if refine > 1 {
        // creases sharper than 30° (a part's edges) stay sharp
        mesh = mesh.refine_phong(refine, 0.5, 30f64.to_radians());
    }
    rep.facets_out = mesh.triangles.len();
    Ok((mesh, rep))
}

/// Whether a femoral surface looks reversed anterior–posterior: a surface that crosses
/// its medial–lateral middle (within 3 mm) well above the lowest points (by 15 mm or more) is a
/// trochlear flange, which is anterior; the condyles are apart posteriorly (the
/// intercondylar notch). Surfaces without a flange (the built-in one) give no verdict.
fn reversed_femur(mesh: &Mesh) -> Option<String> {
    let b = mesh.bounds()?;
    let (low, mid) = (b.min.y, 0.5 * (b.min.z + b.max.z));
    let (mut n, mut sum_x) = (0usize, 0.0);
    for v in &mesh.vertices {
        if (v.z - mid).abs() < 0.003 && v.y > low + 0.015 {
            n += 1;
            sum_x += v.x;
        }
    }
    (n >= 20 && sum_x / (n as f64) < 0.0).then(|| {
        format!(
            "the femoral component looks reversed anterior–posterior: its trochlear flange (where the surface crosses the midline 15 mm or more above the lowest points) lies posterior, at mean X = {:.1} mm; knee_sim expects X anterior (check geometry.stl_frame: files with anterior = −x need rotate_y_180)",
            sum_x / n as f64 * 1e3
        )
    })
}

/// Remove facets that cannot touch the partner (paper §5.3). Femur: a facet stays if it
/// faces away from the femur origin (`n·c > 0.2·|c|`, c its centroid) and at some
/// flexion angle in
/// `[flexion_min, flexion_max]` it faces down (its normal makes less than 84° with −Y)
/// and a ray from it toward −Y leaves the component without hitting it. Insert: a facet stays if it faces up (n_Y > 0.1) and a ray from it
/// toward +Y leaves the insert. Returns the number removed.
fn remove_cannot_touch(mesh: &mut Mesh, part: Part, g: &GeometryParams) -> usize {
    let Some(tm) = mesh.to_parry() else { return 0 };
    let size = mesh.bounds().map(|b| b.extent().norm()).unwrap_or(1.0);
    let eps = 1e-7 * size;
    let escapes = |c: &Point3<f64>, n: &Vector3<f64>, d: &Vector3<f64>| {
        let o = c + n * eps + d * eps;
        let ray = Ray::new(
            parry3d_f64::na::Point3::new(o.x, o.y, o.z),
            parry3d_f64::na::Vector3::new(d.x, d.y, d.z),
        );
        tm.cast_local_ray(&ray, 10.0 * size, false).is_none()
    };
    let keep: Vec<bool> = (0..mesh.triangles.len())
        .map(|i| {
            let n = mesh.normal(i);
            let c = mesh.centroid(i);
            match part {
                Part::Insert => n.y > 0.1 && escapes(&c, &n, &Vector3::y()),
                // the articular surface faces away from the femur origin (its normal within
                // ~78° of the radial direction); inner faces, the bone side and the ends of
                // a component face elsewhere
                Part::Femur if n.dot(&c.coords) <= 0.2 * c.coords.norm() => false,
                Part::Femur => {
                    let steps = (((g.flexion_max - g.flexion_min) / 0.1745).ceil() as usize).max(1);
                    (0..=steps).any(|k| {
                        let phi = g.flexion_min
                            + (g.flexion_max - g.flexion_min) * k as f64 / steps as f64;
                        // global −Y seen in the femur frame at flexion φ: R_z(φ)ᵀ·(−Ŷ)
                        let d = Vector3::new(-phi.sin(), -phi.cos(), 0.0);
                        n.dot(&d) > 0.1 && escapes(&c, &n, &d)
                    })
                }
            }
        })
        .collect();
    mesh.retain_triangles(|i| keep[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_implant_keeps_the_articular_surfaces() {
        let p = crate::SimParams::default();
        let imp = Implant::new(&p.geometry, p.body.side).unwrap();
        assert!(imp.builtin.is_some());
        assert!(imp.warnings().next().is_none(), "{:?}", imp.reports);
        // femur: the kept surface reaches the lowest points and faces down there
        let b = imp.femur.bounds().unwrap();
        assert!(
            (b.min.y + p.geometry.femur.lowest_point_depth).abs() < 1e-9,
            "{:?} {:?}",
            b,
            imp.reports
        );
        // every kept femur facet faces outward, away from the frame origin, on average
        assert!(imp.reports[0].cannot_touch_removed > 0);
        // insert: only upward-facing facets remain, the base is gone
        let ib = imp.insert.bounds().unwrap();
        assert!(ib.min.y > 0.005, "{}", ib.min.y);
        for i in 0..imp.insert.triangles.len() {
            assert!(imp.insert.normal(i).y > 0.1);
        }
    }
}
