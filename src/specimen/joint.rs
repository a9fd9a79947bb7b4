//! Joint specimens: an adhesive layer (random packing, like the bulk
//! specimen) bonded to adherends. The interlaminar models of the paper's
//! Fig. 10 hold the layer between two rigid adherend rows moved as grips.

use native_dem::packing::{self, ExpansiveSpec};

use crate::adherend::{self, AdherendMaterial};
use crate::config::Parameters;
use crate::scene::{Scene, SceneBond, SceneParticle};
// The bond indices are the specimens' convention (see `BondRole`); joint
// scenes are where they are used, so they are reachable from here too.
use crate::specimen::bond_packing;
pub use crate::specimen::{
    ADHEREND_BOTTOM_BOND, ADHEREND_TOP_BOND, ADHESIVE_BOND, INTERFACE_BOTTOM_BOND, INTERFACE_TOP_BOND,
};

pub const ADHEREND_BOTTOM: &str = "adherend_bottom";
pub const ADHEREND_TOP: &str = "adherend_top";
pub const ADHESIVE: &str = "adhesive";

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

/// The adhesive layer alone, `length × thickness` from the origin, with its
/// soft bond as material 0 and the two interface bonds as materials 1 and 2.
/// Returns the scene and the layer's r_min (m).
fn adhesive_layer(
    parameters: &Parameters,
    length: f64,
    bottom: &AdherendMaterial,
    top: &AdherendMaterial,
    seed: u64,
) -> Result<(Scene, f64), JointError> {
    let j = &parameters.joint;
    let thickness = j.adhesive_thickness_mm * 1e-3;
    if thickness >= length {
        let length_mm = (length * 1e6).round() / 1e3;
        return Err(JointError::ThickerThanLong { thickness_mm: j.adhesive_thickness_mm, length_mm });
    }
    let mut material = parameters.material.clone();
    material.rmin_mm = layer_rmin_mm(parameters)?;
    let rmin = material.rmin_mm * 1e-3;
    let layer = crate::specimen::packings::expansive(&ExpansiveSpec {
        width_m: length,
        height_m: thickness,
        rmin_m: rmin,
        rmax_m: rmin * material.alpha_a,
        porosity: material.porosity,
        seed,
    });
    let mut scene = bond_packing(&layer, &material, parameters.packing.bond_gap_fraction * rmin);
    if scene.bonds.is_empty() {
        return Err(JointError::Empty("the adhesive layer".into()));
    }
    let adhesive_bond = scene.bond_materials[0];
    scene.bond_materials.push(adherend::interface_bond(&adhesive_bond, &bottom.interface));
    scene.bond_materials.push(adherend::interface_bond(&adhesive_bond, &top.interface));
    Ok((scene, rmin))
}

/// The adhesive layer of the interlaminar models: `bond_length × thickness`,
/// between one row of adherend particles below and one above, each row a
/// rigid grip. Groups: [`ADHEREND_BOTTOM`], [`ADHEREND_TOP`], [`ADHESIVE`].
pub fn layer_between_rigid_adherends(parameters: &Parameters, seed: u64) -> Result<Scene, JointError> {
    let j = &parameters.joint;
    let (length, thickness) = (j.bond_length_mm * 1e-3, j.adhesive_thickness_mm * 1e-3);
    let (bottom_name, top_name) = j.adherend_names();
    let (bottom, top) = (adherend::joint_material(j, bottom_name)?, adherend::joint_material(j, top_name)?);
    let (mut scene, rmin) = adhesive_layer(parameters, length, &bottom, &top, seed)?;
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

/// One adherend of a joint: a hexagonal lattice `length × thickness` from `x0`.
#[derive(Clone, Debug)]
pub struct AdherendSpec {
    pub material: String,
    pub x0_m: f64,
    pub length_m: f64,
    pub thickness_m: f64,
}

/// Two adherends, bottom below y = 0 and top above the adhesive, bonded by
/// the adhesive over `bond_from_m..bond_to_m`.
#[derive(Clone, Debug)]
pub struct JointGeometry {
    pub bottom: AdherendSpec,
    pub top: AdherendSpec,
    pub bond_from_m: f64,
    pub bond_to_m: f64,
    /// Rows of discs through each adherend's thickness.
    pub adherend_rows: usize,
}

/// Disc radius for an adherend of `rows` hexagonal rows whose elastic
/// thickness is `thickness`: each row carries a strip √3·r thick (the
/// lattice modulus is per row pitch, docs/hexagonal-lattice.md), so r =
/// h/(√3·rows). The discs' envelope is (2 − √3)·r ≈ 0.27 r thicker.
pub fn adherend_radius(thickness_m: f64, rows: usize) -> f64 {
    thickness_m / (3f64.sqrt() * rows.max(1) as f64)
}

/// Height of the box that holds `rows` hexagonal rows of discs of radius `r`.
pub fn lattice_envelope(r: f64, rows: usize) -> f64 {
    (2.0 + 3f64.sqrt() * (rows.max(1) - 1) as f64) * r * (1.0 + 1e-9)
}

/// A joint with deformable adherends (hexagonal lattices from their E and ν)
/// and a random-packed adhesive: DCB, ENF and single-lap joints build on it.
/// Groups: [`ADHEREND_BOTTOM`], [`ADHEREND_TOP`], [`ADHESIVE`].
///
/// Each lattice carries a skin on the face it turns to the adhesive: a row
/// of touching discs of the layer's r_min, bonded to the lattice, to which
/// the adhesive bonds exactly as it bonds to the rigid rows of the
/// interlaminar models. The adhesive–adherend interface is then the same in
/// every test, whatever the adherend discs' size: bonding the adhesive
/// straight to discs several times its own size leaves one long bond per
/// face particle, an interface measured 6× more compliant in shear than the
/// interlaminar model's, so the interlaminar calibration would not carry over.
pub fn bonded_joint(parameters: &Parameters, g: &JointGeometry, seed: u64) -> Result<Scene, JointError> {
    let thickness = parameters.joint.adhesive_thickness_mm * 1e-3;
    let j = &parameters.joint;
    let (bottom, top) =
        (adherend::joint_material(j, &g.bottom.material)?, adherend::joint_material(j, &g.top.material)?);
    let (mut scene, rmin) = adhesive_layer(parameters, g.bond_to_m - g.bond_from_m, &bottom, &top, seed)?;
    for p in &mut scene.particles {
        p.position_m[0] += g.bond_from_m;
    }
    scene.bond_materials.push(bottom.lattice_bond()?);
    scene.bond_materials.push(top.lattice_bond()?);
    let adhesive: Vec<u32> = (0..scene.particles.len() as u32).collect();
    let skin = 2.0 * rmin;
    let (mut bottom_ids, bottom_surface) =
        add_lattice(&mut scene, &g.bottom, &bottom, g.adherend_rows, -skin, false, ADHEREND_BOTTOM_BOND);
    let (mut top_ids, top_surface) =
        add_lattice(&mut scene, &g.top, &top, g.adherend_rows, thickness + skin, true, ADHEREND_TOP_BOND);
    let span = (g.bond_from_m, g.bond_to_m);
    let bottom_skin = add_skin(&mut scene, span, -rmin, rmin, &bottom, &bottom_surface, ADHEREND_BOTTOM_BOND);
    let top_skin = add_skin(&mut scene, span, thickness + rmin, rmin, &top, &top_surface, ADHEREND_TOP_BOND);
    bond_to_row(&mut scene, &adhesive, &bottom_skin, INTERFACE_BOTTOM_BOND, INTERFACE_GAP_FRACTION * rmin);
    bond_to_row(&mut scene, &adhesive, &top_skin, INTERFACE_TOP_BOND, INTERFACE_GAP_FRACTION * rmin);
    bottom_ids.extend(bottom_skin);
    top_ids.extend(top_skin);
    scene.groups.insert(ADHESIVE.into(), adhesive);
    scene.groups.insert(ADHEREND_BOTTOM.into(), bottom_ids);
    scene.groups.insert(ADHEREND_TOP.into(), top_ids);
    scene.renumber_along_longer_side();
    Ok(scene)
}

/// The skin of one adherend: touching discs of radius `r` centred at height
/// `y` over the bond line `span` (m), each bonded with the lattice's bond to
/// the two face discs nearest it (never to each other, so that the skin adds
/// no stiffness along the adherend).
fn add_skin(
    scene: &mut Scene,
    span: (f64, f64),
    y: f64,
    r: f64,
    material: &AdherendMaterial,
    face: &[u32],
    bond_material: u16,
) -> Vec<u32> {
    let lattice_r = face.first().map_or(r, |&i| scene.particles[i as usize].radius_m);
    let count = (((span.1 - span.0) / (2.0 * r)).floor() as usize).max(1);
    let first = scene.particles.len() as u32;
    // A skin disc is (R/r)× denser than the adherend: its mass goes as r²
    // but its lattice bond's stiffness only as r, and at the adherend's own
    // density it would set a timestep √(R/r) below the lattice's.
    let density = material.density_kg_m3 * (lattice_r / r).max(1.0);
    for k in 0..count {
        scene.particles.push(SceneParticle {
            position_m: [span.0 + r + 2.0 * r * k as f64, y],
            radius_m: r,
            density_kg_m3: density,
        });
        let skin = first + k as u32;
        let at = scene.particles[skin as usize].position_m;
        let mut nearest: Vec<(f64, u32)> = face
            .iter()
            .map(|&i| {
                let q = scene.particles[i as usize].position_m;
                ((q[0] - at[0]).powi(2) + (q[1] - at[1]).powi(2), i)
            })
            .collect();
        nearest.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, i) in nearest.iter().take(2) {
            scene.bonds.push(SceneBond { i: skin, j: i, material: bond_material });
        }
    }
    (first..first + count as u32).collect()
}

/// Adds an adherend lattice whose face is at height `face_y`: below it
/// (`above` false) or above it. Returns its particles and the row at the face.
fn add_lattice(
    scene: &mut Scene,
    spec: &AdherendSpec,
    material: &AdherendMaterial,
    rows: usize,
    face_y: f64,
    above: bool,
    bond_material: u16,
) -> (Vec<u32>, Vec<u32>) {
    let r = adherend_radius(spec.thickness_m, rows);
    let lattice = packing::hexagonal(spec.length_m, lattice_envelope(r, rows), r);
    let first = scene.particles.len() as u32;
    let top_centre = lattice.position.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
    let bottom_centre = lattice.position.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let shift = if above { face_y + r - bottom_centre } else { face_y - (top_centre + r) };
    for p in &lattice.position {
        scene.particles.push(SceneParticle {
            position_m: [p.x + spec.x0_m, p.y + shift],
            radius_m: r,
            density_kg_m3: material.density_kg_m3,
        });
    }
    for [a, b] in lattice.touching_pairs(1e-6 * r) {
        scene.bonds.push(SceneBond { i: first + a, j: first + b, material: bond_material });
    }
    let ids: Vec<u32> = (first..scene.particles.len() as u32).collect();
    let facing_y = if above { bottom_centre + shift } else { top_centre + shift };
    let surface = ids
        .iter()
        .copied()
        .filter(|&i| (scene.particles[i as usize].position_m[1] - facing_y).abs() < 0.1 * r)
        .collect();
    (ids, surface)
}
