//! Compression stiffening: a nearly incompressible adhesive resists being
//! squeezed far more than being stretched, but a soft bond is as stiff in
//! compression as in tension. The paper's ENF shows it: particles under the
//! load nose squeeze into each other. The effect multiplies the adhesive
//! bonds' normal stiffness in compression by the ratio (the law's
//! `compression_ratio`); tension, shear and bending are unchanged.
//! For scale: an isotropic solid's bulk-to-Young's modulus ratio is
//! 1/(3(1−2ν)), 8.3 at ν = 0.48 and 17 at ν = 0.49.

use super::effect::{adhesive_materials, Effect, EffectParameter, EffectSite};
use crate::scene::Scene;

pub struct CompressionStiffening;

const PARAMETER: EffectParameter = EffectParameter {
    name: "compression_stiffness_ratio",
    unit: "-",
    min: 1.0,
    max: 30.0,
    neutral: 1.0,
    screening: 10.0,
    detectable: (2.45, 30.0),
};

impl Effect for CompressionStiffening {
    fn name(&self) -> &'static str {
        "compression_stiffening"
    }

    fn summary(&self) -> &'static str {
        "adhesive bonds stiffer in compression than in tension (near-incompressibility)"
    }

    fn parameter(&self) -> &'static EffectParameter {
        &PARAMETER
    }

    fn apply(&self, value: f64, scene: &mut Scene, _site: &EffectSite) {
        for k in adhesive_materials(scene) {
            scene.bond_materials[k].compression_ratio *= value;
        }
    }
}
