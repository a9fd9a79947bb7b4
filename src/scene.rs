//! A specimen as plain data that no engine owns: particles, bonds and named
//! groups. Every engine is handed the same scene and must simulate exactly it.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use native_dem::laws::SoftBondParams;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneParticle {
    pub position_m: [f64; 2],
    pub radius_m: f64,
    pub density_kg_m3: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneBond {
    pub i: u32,
    pub j: u32,
    /// Index into [`Scene::bond_materials`].
    pub material: u16,
}

/// How unbonded particles touch: soft-bond stiffness and Coulomb friction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactMaterial {
    pub stiffness_from: SoftBondParams,
    pub friction: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Scene {
    pub particles: Vec<SceneParticle>,
    pub bonds: Vec<SceneBond>,
    pub bond_materials: Vec<SoftBondParams>,
    pub contact: Option<ContactMaterial>,
    /// Named particle sets (grips, gauge points, ...), sorted indices.
    pub groups: BTreeMap<String, Vec<u32>>,
}

impl Scene {
    pub fn group(&self, name: &str) -> &[u32] {
        self.groups.get(name).map(Vec::as_slice).unwrap_or(&[])
    }

    pub fn min_radius_m(&self) -> f64 {
        self.particles.iter().map(|p| p.radius_m).fold(f64::INFINITY, f64::min)
    }

    pub fn mean_radius_m(&self) -> f64 {
        self.particles.iter().map(|p| p.radius_m).sum::<f64>() / self.particles.len().max(1) as f64
    }

    /// Per particle: 1 + the index (in name order) of the first group holding it, 0 for none.
    pub fn group_codes(&self) -> Vec<i32> {
        let mut code = vec![0; self.particles.len()];
        for (k, members) in self.groups.values().enumerate().rev() {
            for &i in members {
                code[i as usize] = k as i32 + 1;
            }
        }
        code
    }
}
