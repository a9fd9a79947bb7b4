//! Joint specimens: an adhesive layer (random packing, like the bulk
//! specimen) bonded to adherends. The interlaminar models of the paper's
//! Fig. 10 hold the layer between two rigid adherend rows moved as grips.

use native_dem::packing::{self, ExpansiveSpec};

use crate::adherend::{self, AdherendMaterial};
use crate::config::Parameters;
use crate::scene::{Scene, SceneBond, SceneParticle};
use crate::specimen::bond_packing;

pub const ADHEREND_BOTTOM: &str = "adherend_bottom";
pub const ADHEREND_TOP: &str = "adherend_top";
pub const ADHESIVE: &str = "adhesive";

/// Bond materials of a joint scene, by index.
pub const ADHESIVE_BOND: u16 = 0;
pub const INTERFACE_BOTTOM_BOND: u16 = 1;
pub const INTERFACE_TOP_BOND: u16 = 2;

/// Below this the layer would take millions of particles: the geometry is wrong, not the resolution.
const MIN_RMIN_MM: f64 = 0.002;
/// The packing's radii come out a little above the nominal uniform mean
/// (rmin(1+α)/2) once it is compacted to its porosity: leave room for that.
const LAYER_MARGIN: f64 = 1.05;
/// Adhesive particles within this fraction of r_min of an adherend particle's surface bond to it.
const INTERFACE_GAP_FRACTION: f64 = 0.5;

#[derive(Debug, thiserror::Error)]
pub enum JointError {
    #[error(transparent)]
    Adherend(#[from] adherend::AdherendError),
    #[error(
        "an adhesive layer {thickness_mm} mm thick cannot hold joint.min_layers = {layers} particle layers: it would need r_min = {rmin_mm:.4} mm (below {MIN_RMIN_MM} mm)"
    )]
    TooThin { thickness_mm: f64, layers: u32, rmin_mm: f64 },
    #[error("the adhesive layer ({thickness_mm} mm) is not thinner than its bond line ({length_mm} mm)")]
    ThickerThanLong { thickness_mm: f64, length_mm: f64 },
    #[error("the adhesive packing of {0} produced no bonded particles")]
    Empty(String),
}

/// The particle radius the adhesive layer uses: the bulk r_min, shrunk where
/// needed so that `min_layers` mean diameters fit in the thickness (paper §4.4).
pub fn layer_rmin_mm(parameters: &Parameters) -> Result<f64, JointError> {
    let j = &parameters.joint;
    let m = &parameters.material;
    let mean_diameter_per_rmin = (1.0 + m.alpha_a) * LAYER_MARGIN;
    let fit = j.adhesive_thickness_mm / (j.min_layers as f64 * mean_diameter_per_rmin);
    let rmin = m.rmin_mm.min(fit);
    if rmin < MIN_RMIN_MM {
        return Err(JointError::TooThin { thickness_mm: j.adhesive_thickness_mm, layers: j.min_layers, rmin_mm: rmin });
    }
    Ok(rmin)
}

/// The adhesive layer of the interlaminar models: `bond_length × thickness`,
/// between one row of adherend particles below and one above, each row a
/// rigid grip. Groups: [`ADHEREND_BOTTOM`], [`ADHEREND_TOP`], [`ADHESIVE`].
pub fn layer_between_rigid_adherends(parameters: &Parameters, seed: u64) -> Result<Scene, JointError> {
    let j = &parameters.joint;
    let (length, thickness) = (j.bond_length_mm * 1e-3, j.adhesive_thickness_mm * 1e-3);
    if thickness >= length {
        return Err(JointError::ThickerThanLong { thickness_mm: j.adhesive_thickness_mm, length_mm: j.bond_length_mm });
    }
    let (bottom_name, top_name) = j.adherend_names();
    let (bottom, top) = (adherend::material(bottom_name)?, adherend::material(top_name)?);
    let mut material = parameters.material.clone();
    material.rmin_mm = layer_rmin_mm(parameters)?;
    let rmin = material.rmin_mm * 1e-3;
    let layer = packing::expansive(&ExpansiveSpec {
        width_m: length,
        height_m: thickness,
        rmin_m: rmin,
        rmax_m: rmin * material.alpha_a,
        porosity: material.porosity,
        seed,
    });
    let mut scene = bond_packing(&layer, &material, parameters.packing.bond_gap_fraction * rmin);
    if scene.bonds.is_empty() {
        return Err(JointError::Empty("the interlaminar layer".into()));
    }
    let adhesive_bond = scene.bond_materials[0];
    scene.bond_materials.push(adherend::interface_bond(&adhesive_bond, &bottom.interface));
    scene.bond_materials.push(adherend::interface_bond(&adhesive_bond, &top.interface));
    let adhesive: Vec<u32> = (0..scene.particles.len() as u32).collect();
    let bottom_row = add_row(&mut scene, length, -rmin, rmin, &bottom);
    let top_row = add_row(&mut scene, length, thickness + rmin, rmin, &top);
    bond_to_row(&mut scene, &adhesive, &bottom_row, INTERFACE_BOTTOM_BOND, INTERFACE_GAP_FRACTION * rmin);
    bond_to_row(&mut scene, &adhesive, &top_row, INTERFACE_TOP_BOND, INTERFACE_GAP_FRACTION * rmin);
    scene.groups.insert(ADHESIVE.into(), adhesive);
    scene.groups.insert(ADHEREND_BOTTOM.into(), bottom_row);
    scene.groups.insert(ADHEREND_TOP.into(), top_row);
    Ok(scene)
}

/// A row of touching adherend discs of radius `r` centred at height `y` over `[0, length]`.
fn add_row(scene: &mut Scene, length: f64, y: f64, r: f64, material: &AdherendMaterial) -> Vec<u32> {
    let count = ((length / (2.0 * r)).floor() as usize).max(1);
    let first = scene.particles.len() as u32;
    for k in 0..count {
        scene.particles.push(SceneParticle {
            position_m: [r + 2.0 * r * k as f64, y],
            radius_m: r,
            density_kg_m3: material.density_kg_m3,
        });
    }
    (first..first + count as u32).collect()
}

/// Bonds each adhesive particle to every row particle within `gap` of touching it.
fn bond_to_row(scene: &mut Scene, adhesive: &[u32], row: &[u32], material: u16, gap: f64) {
    let mut bonds = Vec::new();
    for &i in adhesive {
        let pi = &scene.particles[i as usize];
        for &g in row {
            let pg = &scene.particles[g as usize];
            let d =
                ((pi.position_m[0] - pg.position_m[0]).powi(2) + (pi.position_m[1] - pg.position_m[1]).powi(2)).sqrt();
            if d < pi.radius_m + pg.radius_m + gap {
                bonds.push(SceneBond { i, j: g, material });
            }
        }
    }
    scene.bonds.extend(bonds);
}
