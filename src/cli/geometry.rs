//! `knee_sim geometry`: write the implant's STLs, report the tibial grid, and check a
//! mesh before a run (`--check`).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use knee_core::anatomy::Condyle;
use knee_core::geometry::{self, stl, Implant};

use super::ParamArgs;

/// Distance from the femur within which `--check` reports the height maps' coverage [m].
const COVERAGE_WITHIN: f64 = 1e-4;

/// Arguments of `knee_sim geometry`.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Writes DIR/femoral_component.stl (femur frame) and DIR/tibial_insert.stl \
(global frame), binary, in metres: the built-in parametric implant, or the repaired contact \
surfaces of geometry.femur_stl / geometry.insert_stl when those are set (geometry.implant:=gc6_dm: \
the bundled GC6 implant). Then prints the tibial node grid for contact.mesh_size.

--check (with or without --out) reports what the import found and repaired in each part \
(facets read and kept, merged vertices, zero-area facets, winding repairs, open and \
non-manifold edges), how well the bearing surface's B-spline fits the insert, and the \
placement checks a run makes: the femur must reach the insert when lowered with the knee \
extended (else exit 2), it should rest near the insert frame's origin, and both condyles \
should touch their dishes; a reversed anterior-posterior axis is flagged. simulate, study \
and the node print the same warnings. Last, the height maps' coverage: over seven poses \
(0-60° flexion, ±4° rotation at 15°, pressed 0.1 mm), the share of the nodes near the femur \
that its height maps answer; the rest (mesh creases coarser than contact.map_tolerance, \
surface the maps cannot see) take the exact distance, the detection's slow path.

Examples:
  knee_sim geometry --check -p geometry.implant:=gc6_dm
  knee_sim geometry --check -p geometry.femur_stl:=femur.stl -p geometry.insert_stl:=insert.stl -p geometry.stl_units:=mm
  knee_sim geometry --out geom/
  knee_sim geometry --out geom/ -p contact.mesh_size:=0.0002
  knee_sim geometry --out geom/ -p geometry.femur.frontal_radius:=0.045"
)]
pub struct GeometryArgs {
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", required_unless_present = "check")]
    pub out: Option<PathBuf>,
    /// Check the implant as a run would and print the report (exit 2 if it cannot run).
    #[arg(long)]
    pub check: bool,
    #[command(flatten)]
    pub params: ParamArgs,
}

impl GeometryArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let p = self.params.load()?.sim;
        let implant = Implant::new(&p.geometry, p.body.side)?;
        if !self.check {
            for w in implant.warnings() {
                eprintln!("warning: {w}");
            }
        }
        if let Some(out) = &self.out {
            std::fs::create_dir_all(out)
                .with_context(|| format!("cannot create {}", out.display()))?;
            let (femur, insert) = if implant.builtin.is_some() {
                geometry::builtin_solids(&p.geometry)
            } else {
                (implant.femur.clone(), implant.insert.clone())
            };
            let fpath = out.join("femoral_component.stl");
            let ipath = out.join("tibial_insert.stl");
            stl::write_binary(
                &fpath,
                "knee_sim femoral component, femur frame, metres",
                femur.facets(),
            )?;
            stl::write_binary(
                &ipath,
                "knee_sim tibial insert, global frame, metres",
                insert.facets(),
            )?;
            println!(
                "wrote {} ({} facets) and {} ({} facets)",
                fpath.display(),
                femur.triangles.len(),
                ipath.display(),
                insert.triangles.len()
            );
        }
        let h = p.contact.mesh_size;
        // --check builds the contact model a run builds (grid, maps, placement checks);
        // the grid report reads that model's grid
        let model = if self.check {
            Some(knee_core::contact::ContactModel::from_implant(
                &implant,
                &p.contact,
                p.geometry.knot_spacing,
            )?)
        } else {
            None
        };
        let own_grid;
        let grid = match &model {
            Some(m) => m.grid(),
            None => {
                own_grid = implant.bearing_grid(h, p.geometry.knot_spacing)?;
                &own_grid
            }
        };
        println!("tibial grid, h = {:.3} mm:", h * 1e3);
        for c in Condyle::BOTH {
            let nodes = grid.condyle_nodes(c);
            let area: f64 = nodes.iter().map(|n| n.area).sum();
            let fit = grid.fit[c.index()];
            println!(
                "  {:<8} {:>7} nodes, area {:>8.1} mm², B-spline fit rms {:.2} µm, max {:.1} µm",
                c.name(),
                nodes.len(),
                area * 1e6,
                fit.rms * 1e6,
                fit.max * 1e6
            );
        }
        let mean_area = grid.total_area() / grid.nodes.len() as f64;
        println!(
            "  total    {:>7} nodes, area {:>8.1} mm²; node area {:.4} mm² projected (h²), {:.4} mm² mean on the surface",
            grid.nodes.len(),
            grid.total_area() * 1e6,
            h * h * 1e6,
            mean_area * 1e6
        );
        let on_mesh = grid.nodes_on_mesh[0] + grid.nodes_on_mesh[1];
        println!(
            "  {} nodes stand on the mesh where the fit misses it by more than {:.0} µm; the others within {:.2} µm",
            on_mesh,
            geometry::BEARING_FIT_TOLERANCE * 1e6,
            grid.node_residual_max * 1e6
        );
        if let Some(model) = &model {
            for r in &implant.reports {
                println!("{}:", r.source);
                println!(
                    "  {} facets read, {} kept for contact; {} vertices merged, {} zero-area facets removed, {} facets that cannot touch removed",
                    r.facets_in, r.facets_out, r.vertices_merged, r.degenerate_removed, r.cannot_touch_removed
                );
                println!(
                    "  winding: {} facets flipped for consistency, {} of {} pieces reversed to face outward; {} open edges, {} non-manifold edges",
                    r.orient.flipped_for_consistency,
                    r.orient.components_reversed,
                    r.orient.components,
                    r.orient.boundary_edges,
                    r.orient.non_manifold_edges
                );
            }
            let rest = model.rest_state().position;
            println!(
                "rest pose (knee extended, first touch): femur origin at X = {:.2} mm, Y = {:.2} mm, Z = {:.2} mm",
                rest.x * 1e3,
                rest.y * 1e3,
                rest.z * 1e3
            );
            match model.map_coverage(&model.coverage_poses(), COVERAGE_WITHIN) {
                Some(c) if c.near > 0 => {
                    let pct = |n: usize| 100.0 * n as f64 / c.near as f64;
                    println!(
                        "height maps, 0-60° flexion and ±4° rotation, pressed 0.1 mm: of {} node positions within {:.1} mm of the femur, {:.1} % answered by the maps, {:.1} % at creases coarser than contact.map_tolerance ({:.2} µm) and {:.1} % where the maps have no usable surface (grazing rays, open edges, beyond the mapped range); those take the exact distance, the detection's slow path",
                        c.near,
                        COVERAGE_WITHIN * 1e3,
                        pct(c.precise),
                        pct(c.coarse),
                        p.contact.map_tolerance * 1e6,
                        pct(c.unmapped)
                    );
                }
                Some(_) => println!("height maps: no node near the femur at the coverage poses"),
                None => println!("height maps: off (contact.detection = exact)"),
            }
            let mut warnings = model.warnings().to_vec();
            warnings.extend(knee_core::sim::ligament_placement_warning(&p, rest.y));
            if warnings.is_empty() {
                println!("check: no warnings");
            } else {
                for w in &warnings {
                    println!("warning: {w}");
                }
                println!("check: {} warning(s)", warnings.len());
            }
        }
        Ok(())
    }
}
