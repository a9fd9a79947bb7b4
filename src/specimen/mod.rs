//! Building specimens as scenes: packings, bonds and named groups.

pub mod packings;

use std::collections::BTreeMap;

use native_dem::packing::{self, ExpansiveSpec, Packing};

use crate::config::{Material, PackingConfig, PackingKind};
use crate::scene::{ContactMaterial, Scene, SceneBond, SceneParticle};

/// What a bond material is in every scene the specimens build: the index
/// convention of `bond_materials` (the adhesive first, then the interlaminar
/// interfaces, then the adherend lattices, then fixtures such as rollers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BondRole {
    Adhesive,
    Interface,
    Adherend,
    Fixture,
}

/// Bond materials of a joint scene, by index.
pub const ADHESIVE_BOND: u16 = 0;
pub const INTERFACE_BOTTOM_BOND: u16 = 1;
pub const INTERFACE_TOP_BOND: u16 = 2;
/// Bond materials of a bonded joint beyond the adhesive and its two interfaces.
pub const ADHEREND_BOTTOM_BOND: u16 = 3;
pub const ADHEREND_TOP_BOND: u16 = 4;

impl BondRole {
    pub fn of(material: usize) -> BondRole {
        match material as u16 {
            0 => BondRole::Adhesive,
            INTERFACE_BOTTOM_BOND | INTERFACE_TOP_BOND => BondRole::Interface,
            ADHEREND_BOTTOM_BOND | ADHEREND_TOP_BOND => BondRole::Adherend,
            _ => BondRole::Fixture,
        }
    }
}

/// A `width × height` block of bonded adhesive particles, lower-left corner at the origin.
pub fn bonded_block(material: &Material, packing_cfg: &PackingConfig, width_m: f64, height_m: f64, seed: u64) -> Scene {
    let rmin = material.rmin_mm * 1e-3;
    let packing = match packing_cfg.kind {
        PackingKind::Random => packings::expansive(&ExpansiveSpec {
            width_m,
            height_m,
            rmin_m: rmin,
            rmax_m: rmin * material.alpha_a,
            porosity: material.porosity,
            seed,
        }),
        PackingKind::Hexagonal => std::sync::Arc::new(packing::hexagonal(width_m, height_m, rmin)),
    };
    bond_packing(&packing, material, packing_cfg.bond_gap_fraction * rmin)
}

/// Bonds every pair closer than `gap_m`, all with the material's soft bond.
pub fn bond_packing(packing: &Packing, material: &Material, gap_m: f64) -> Scene {
    let particles = packing
        .position
        .iter()
        .zip(&packing.radius)
        .map(|(p, &r)| SceneParticle { position_m: [p.x, p.y], radius_m: r, density_kg_m3: material.density_kg_m3 })
        .collect();
    let bonds = packing.touching_pairs(gap_m).into_iter().map(|[i, j]| SceneBond { i, j, material: 0 }).collect();
    let soft = material.soft_bond();
    Scene {
        particles,
        bonds,
        bond_materials: vec![soft],
        contact: Some(ContactMaterial { stiffness_from: soft, friction: material.contact_friction }),
        groups: BTreeMap::new(),
    }
}

/// Indices of the particles for which `keep` holds.
pub fn select(scene: &Scene, keep: impl Fn(&SceneParticle) -> bool) -> Vec<u32> {
    scene.particles.iter().enumerate().filter(|(_, p)| keep(p)).map(|(i, _)| i as u32).collect()
}

pub mod joint;
