//! Large-strain stiffening: elastomeric adhesives stiffen as their chains
//! straighten, so the stress–strain curve turns up at large strain, which a
//! linear soft bond cannot do. The effect sets the adhesive bonds' tension
//! stiffening h (the law's `tension_stiffening`): the axial stress becomes
//! k_n·u·(1 + h·u/L₀). The bonds' softening onset stays at the same stretch,
//! so they are stronger as well as stiffer at large strain.

use super::effect::{adhesive_materials, Effect, EffectParameter, EffectSite};
use crate::scene::Scene;

pub struct LargeStrainStiffening;

const PARAMETER: EffectParameter = EffectParameter {
    name: "stiffening_coefficient",
    unit: "-",
    min: 0.0,
    max: 5.0,
    neutral: 0.0,
    screening: 1.5,
    detectable: (0.25, 5.0),
};

impl Effect for LargeStrainStiffening {
    fn name(&self) -> &'static str {
        "large_strain_stiffening"
    }

    fn summary(&self) -> &'static str {
        "adhesive bonds stiffen in tension as they stretch: stress k·u·(1 + h·u/L0)"
    }

    fn parameter(&self) -> &'static EffectParameter {
        &PARAMETER
    }

    fn apply(&self, value: f64, scene: &mut Scene, _site: &EffectSite) {
        for k in adhesive_materials(scene) {
            scene.bond_materials[k].tension_stiffening += value;
        }
    }
}
