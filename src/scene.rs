//! A specimen as plain data that no engine owns: particles, bonds and named
//! groups. Every engine is handed the same scene and must simulate exactly it.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use native_dem::dim::Vect;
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

    /// Drops the particles flagged in `remove`, with their bonds, and renumbers
    /// the rest (bonds and groups) in their original order.
    pub fn remove_particles(&mut self, remove: &[bool]) {
        let mut new_index = vec![u32::MAX; self.particles.len()];
        let mut kept = Vec::with_capacity(self.particles.len());
        for (i, p) in self.particles.drain(..).enumerate() {
            if !remove.get(i).copied().unwrap_or(false) {
                new_index[i] = kept.len() as u32;
                kept.push(p);
            }
        }
        self.particles = kept;
        self.bonds.retain_mut(|b| {
            let (i, j) = (new_index[b.i as usize], new_index[b.j as usize]);
            (b.i, b.j) = (i, j);
            i != u32::MAX && j != u32::MAX
        });
        for members in self.groups.values_mut() {
            members.retain_mut(|m| {
                *m = new_index[*m as usize];
                *m != u32::MAX
            });
        }
    }

    /// Renumbers the particles in order of their coordinate along the longer
    /// side of the scene (ties by their old number), and the bonds in order
    /// of their lower-numbered particle; groups and bonds follow, and each
    /// bond keeps its direction.
    ///
    /// Why: a solver on several threads cuts a scene into slabs along its
    /// longer side and gives each thread a run of particle numbers. In this
    /// order the two are the same discs, so a thread's stages touch memory
    /// its own core last wrote. Built part by part, a joint's numbering
    /// left half its discs in one thread's run and the other's slab.
    pub fn renumber_along_longer_side(&mut self) {
        let position: Vec<Vect> = self.particles.iter().map(|p| Vect::from(p.position_m)).collect();
        let order = native_dem::packing::order_along_longer_side(&position);
        let mut new_index = vec![0u32; order.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old as usize] = new as u32;
        }
        self.particles = order.iter().map(|&old| self.particles[old as usize].clone()).collect();
        for b in &mut self.bonds {
            (b.i, b.j) = (new_index[b.i as usize], new_index[b.j as usize]);
        }
        self.bonds.sort_by_key(|b| (b.i.min(b.j), b.i.max(b.j)));
        for members in self.groups.values_mut() {
            for m in members.iter_mut() {
                *m = new_index[*m as usize];
            }
            members.sort_unstable();
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removing_particles_renumbers_bonds_and_groups_and_drops_their_bonds() {
        let particle = |x: f64| SceneParticle { position_m: [x, 0.0], radius_m: 0.5, density_kg_m3: 1.0 };
        let mut scene = Scene {
            particles: (0..4).map(|i| particle(i as f64)).collect(),
            bonds: vec![
                SceneBond { i: 0, j: 1, material: 0 },
                SceneBond { i: 1, j: 2, material: 0 },
                SceneBond { i: 2, j: 3, material: 0 },
            ],
            groups: [("end".to_string(), vec![0, 3])].into_iter().collect(),
            ..Scene::default()
        };
        scene.remove_particles(&[false, true, false, false]);
        assert_eq!(scene.particles.iter().map(|p| p.position_m[0]).collect::<Vec<_>>(), vec![0.0, 2.0, 3.0]);
        assert_eq!(scene.bonds.iter().map(|b| [b.i, b.j]).collect::<Vec<_>>(), vec![[1, 2]]);
        assert_eq!(scene.group("end"), &[0, 2]);
    }

    /// A tall scene numbered out of order comes out in order of height, and
    /// every bond and group names the same discs as before.
    #[test]
    fn renumbering_along_the_longer_side_keeps_every_bond_and_group() {
        let particle = |x: f64, y: f64| SceneParticle { position_m: [x, y], radius_m: 0.5, density_kg_m3: 1.0 };
        let heights = [3.0, 0.0, 5.0, 1.0, 4.0, 2.0];
        let original = Scene {
            particles: heights.iter().enumerate().map(|(k, &y)| particle((k % 2) as f64, y)).collect(),
            bonds: vec![
                SceneBond { i: 0, j: 4, material: 1 },
                SceneBond { i: 5, j: 3, material: 0 },
                SceneBond { i: 2, j: 1, material: 0 },
            ],
            groups: [("top".to_string(), vec![2, 4]), ("odd".to_string(), vec![1, 3, 5])].into_iter().collect(),
            ..Scene::default()
        };
        let mut scene = original.clone();
        scene.renumber_along_longer_side();
        let height = |s: &Scene, i: u32| s.particles[i as usize].position_m[1];
        assert!(scene.particles.windows(2).all(|w| w[0].position_m[1] <= w[1].position_m[1]));
        let ends = |s: &Scene| -> Vec<(f64, f64, u16)> {
            let mut ends: Vec<_> = s.bonds.iter().map(|b| (height(s, b.i), height(s, b.j), b.material)).collect();
            ends.sort_by(|a, b| a.partial_cmp(b).unwrap());
            ends
        };
        assert_eq!(ends(&scene), ends(&original), "each bond joins the same discs, in the same direction");
        assert!(scene.bonds.windows(2).all(|w| w[0].i.min(w[0].j) <= w[1].i.min(w[1].j)));
        for (name, members) in &original.groups {
            let mut before: Vec<f64> = members.iter().map(|&i| height(&original, i)).collect();
            let after: Vec<f64> = scene.group(name).iter().map(|&i| height(&scene, i)).collect();
            before.sort_by(f64::total_cmp);
            assert_eq!(after, before, "group {name}");
        }
    }
}
