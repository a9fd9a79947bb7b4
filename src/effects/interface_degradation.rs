//! Degraded adhesion: a contaminated, poorly primed or aged surface lets go
//! below the strengths measured on good specimens (the paper's Table 5). The
//! effect multiplies the interface bonds' tensile strength and cohesion by
//! the factor (β, their ratio, is kept), on both faces, for cohesive and
//! adhesive interfaces alike; stiffness is unchanged.

use super::effect::{materials_in, Effect, EffectParameter, EffectSite};
use crate::scene::Scene;
use crate::specimen::BondRole;

pub struct InterfaceDegradation;

const PARAMETER: EffectParameter = EffectParameter {
    name: "interface_strength_factor",
    unit: "-",
    min: 0.1,
    max: 1.0,
    neutral: 1.0,
    screening: 0.5,
    detectable: (0.1, 0.91),
};

impl Effect for InterfaceDegradation {
    fn name(&self) -> &'static str {
        "interface_degradation"
    }

    fn summary(&self) -> &'static str {
        "adhesive-adherend interface strength times a factor below 1"
    }

    fn parameter(&self) -> &'static EffectParameter {
        &PARAMETER
    }

    fn apply(&self, value: f64, scene: &mut Scene, _site: &EffectSite) {
        for k in materials_in(scene, BondRole::Interface) {
            scene.bond_materials[k].ref_strength_pa *= value;
        }
    }
}
