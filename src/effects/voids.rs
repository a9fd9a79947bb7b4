//! Voids: entrapped air or outgassing leaves pores in a bond line that the
//! model's packing does not have (its own porosity is the packing's, fixed in
//! the calibration). The effect removes the given fraction of the adhesive's
//! particles at random, with their bonds: the particles that belong to no
//! named group other than the adhesive's, so that grips, gauges, skins and
//! adherends stay whole. The choice is seeded by the test's seed.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::effect::{Effect, EffectParameter, EffectSite};
use crate::scene::Scene;
use crate::specimen::joint::ADHESIVE;

pub struct Voids;

const PARAMETER: EffectParameter = EffectParameter {
    name: "void_fraction",
    unit: "-",
    min: 0.0,
    max: 0.3,
    neutral: 0.0,
    screening: 0.1,
    detectable: (0.015, 0.3),
};

/// Keeps the voids apart from the packing's own random stream.
const VOID_STREAM: u64 = 0x766f_6964;

impl Effect for Voids {
    fn name(&self) -> &'static str {
        "voids"
    }

    fn summary(&self) -> &'static str {
        "a fraction of the adhesive's particles removed at random (pores)"
    }

    fn parameter(&self) -> &'static EffectParameter {
        &PARAMETER
    }

    fn apply(&self, value: f64, scene: &mut Scene, site: &EffectSite) {
        let mut grouped = vec![false; scene.particles.len()];
        for (name, members) in &scene.groups {
            if name != ADHESIVE {
                for &i in members {
                    grouped[i as usize] = true;
                }
            }
        }
        let mut candidates: Vec<usize> = (0..scene.particles.len()).filter(|&i| !grouped[i]).collect();
        let count = (value * candidates.len() as f64).round() as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(site.seed ^ VOID_STREAM);
        candidates.shuffle(&mut rng);
        let mut remove = vec![false; scene.particles.len()];
        for &i in &candidates[..count] {
            remove[i] = true;
        }
        scene.remove_particles(&remove);
    }
}
