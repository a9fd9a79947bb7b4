//! Adherend plasticity: the elastic adherend lattices cannot yield, but a
//! thin aluminium arm does (the paper's ENF near 4 mm, an SLJ's adherends at
//! the overlap ends). The effect gives the adherend lattice bonds a yield
//! stress on their edge stress (axial plus bending, so arms yield in bending
//! at their surfaces), after which they carry a nearly constant stress:
//! the soft-bond law's softening branch, made almost flat. The yield stress
//! is the bonds' edge stress, close to, not equal to, the continuum yield
//! stress. The top of the range means elastic: the effect is then off.

use super::{materials_in, Effect, EffectParameter, EffectSite};
use crate::scene::Scene;
use crate::specimen::BondRole;

pub struct AdherendPlasticity;

const PARAMETER: EffectParameter = EffectParameter {
    name: "adherend_yield_stress_mpa",
    unit: "MPa",
    min: 20.0,
    max: 1000.0,
    neutral: 1000.0,
    // An ENF's 3 mm aluminium arms reach bond edge stresses near 90 MPa;
    // a lap joint's 1.6 mm adherends stay near 40 MPa and barely yield.
    screening: 60.0,
};

/// ζ = k_n/k_u of the plastic branch: the stress falls by 1/ζ of the elastic
/// slope, 0.01 % here, perfectly plastic for any purpose.
const PLASTIC_SOFTENING_FACTOR: f64 = 1e4;
/// The bond would give out once softened to this fraction of the yield
/// stress, after ζ·(1−γ) = 5000 yield stretches: never, in a joint test. A
/// lattice bond that broke would hand its load to the soft contact law and
/// let the adherend's discs overlap, which a metal adherend does not do.
const PLASTIC_CUT: f64 = 0.5;

impl Effect for AdherendPlasticity {
    fn name(&self) -> &'static str {
        "adherend_plasticity"
    }

    fn summary(&self) -> &'static str {
        "adherend bonds yield at a stress and then flow at nearly constant stress"
    }

    fn parameter(&self) -> &'static EffectParameter {
        &PARAMETER
    }

    fn apply(&self, value: f64, scene: &mut Scene, _site: &EffectSite) {
        if value >= PARAMETER.max {
            return;
        }
        for k in materials_in(scene, BondRole::Adherend) {
            let bond = &mut scene.bond_materials[k];
            let cohesion = 0.5 * bond.ref_strength_pa / bond.beta;
            bond.ref_strength_pa = 2.0 * value * 1e6;
            // Shear keeps its (elastic) strength: only the yield in tension and bending is added.
            bond.beta = 0.5 * bond.ref_strength_pa / cohesion;
            bond.softening_factor = PLASTIC_SOFTENING_FACTOR;
            bond.cut = PLASTIC_CUT;
            bond.break_rule = native_dem::laws::BreakRule::Gamma;
        }
    }
}
