//! Adherend plasticity: the elastic adherend lattices cannot yield, but a
//! thin aluminium arm does (the paper's ENF near 4 mm, an SLJ's adherends at
//! the overlap ends). The effect gives the adherend lattice bonds a yield
//! stress on their edge stress (axial plus bending, so arms yield in bending
//! at their surfaces), after which they carry a nearly constant stress:
//! the soft-bond law's softening branch, made almost flat. The yield stress
//! is the bonds' edge stress, close to, not equal to, the continuum yield
//! stress. The top of the range means elastic: the effect is then off.

use super::effect::{materials_in, Effect, EffectParameter, EffectSite};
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
    // Measured on the bench's grid (1000, 951, 902, 804, 657, 412, 20 MPa):
    // only 20 MPa moved a phase; between 412 and 20 nothing was run.
    detectable: (20.0, 20.0),
};

/// The bond would give out once softened to this fraction of the yield
/// stress. A lattice bond that broke would hand its load to the soft contact
/// law and let the adherend's discs overlap, which a metal adherend does not do,
/// so the plastic branch is made to last exactly as far as the elastic bond's
/// own (unreached) strength: see [`plastic_softening_factor`]. So close to 1
/// because that strength is only a few times a metal's yield stress (the
/// lattice's tensile strength is 0.05·E): over the whole branch the stress
/// then falls by 1 % of the yield stress, nearly perfectly plastic.
const PLASTIC_CUT: f64 = 0.99;

/// ζ = k_n/k_u of the plastic branch that ends at the elastic bond's onset
/// stretch: ζ = (σ_e − σ_y)/((1 − γ)·σ_y). The stress then falls by 1/ζ of
/// the elastic slope, 1 − γ of σ_y in all. Ending it there matters beyond
/// breakage: the integrator bounds
/// each disc's rotational inertia by the longest stretch its bonds can reach
/// intact, and a shorter plastic branch would change that bound, and with
/// it the run's dynamics, even at a yield stress the test never reaches.
/// Switching the effect on must change the material, not the inertia. The
/// timestep grows a little: a yielding bond carries less tension, and the
/// timestep bound allows for the largest tension a bond can carry.
fn plastic_softening_factor(elastic_tensile_strength_pa: f64, yield_stress_pa: f64) -> f64 {
    (elastic_tensile_strength_pa - yield_stress_pa).max(0.0) / ((1.0 - PLASTIC_CUT) * yield_stress_pa)
}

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

    /// 2: the plastic branch ends at the elastic bond's onset stretch, so the
    /// effect no longer changes the rotational inertia factors. 3: the
    /// lattice's strength is 0.1·E, and the branch falls by 1 % of the yield
    /// stress over its length.
    fn revision(&self) -> u32 {
        3
    }

    fn apply(&self, value: f64, scene: &mut Scene, _site: &EffectSite) {
        if value >= PARAMETER.max {
            return;
        }
        for k in materials_in(scene, BondRole::Adherend) {
            let bond = &mut scene.bond_materials[k];
            let elastic_tensile_strength = 0.5 * bond.ref_strength_pa;
            let cohesion = elastic_tensile_strength / bond.beta;
            let yield_stress = value * 1e6;
            if yield_stress >= elastic_tensile_strength {
                // The lattice lets go before it would yield: nothing to add.
                continue;
            }
            bond.ref_strength_pa = 2.0 * yield_stress;
            // Shear keeps its (elastic) strength: only the yield in tension and bending is added.
            bond.beta = yield_stress / cohesion;
            bond.softening_factor = plastic_softening_factor(elastic_tensile_strength, yield_stress);
            bond.cut = PLASTIC_CUT;
            bond.break_rule = native_dem::laws::BreakRule::Gamma;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plastic_branch_is_flat_and_ends_where_the_elastic_bond_would_have_started_to_soften() {
        // Aluminium's lattice (tensile strength 0.05·70 GPa) at 120 MPa.
        let (elastic, yield_stress) = (3.5e9, 1.2e8);
        let zeta = plastic_softening_factor(elastic, yield_stress);
        assert!(1.0 / zeta < 1e-3, "the plastic branch falls by {:e} of the elastic slope", 1.0 / zeta);
        // onset + ζ(1 − γ)σ_y, in units of 1/k_n, equals the elastic onset σ_e.
        let end = yield_stress + zeta * (1.0 - PLASTIC_CUT) * yield_stress;
        assert!((end / elastic - 1.0).abs() < 1e-12);
    }

    /// PPA's lattice (17.6 GPa) lets go at 0.05·E = 880 MPa: a 990 MPa yield
    /// stress leaves it as it is, while aluminium's (3.5 GPa) yields there.
    #[test]
    fn a_yield_stress_above_the_lattice_strength_leaves_the_bond_alone() {
        let parameters = crate::config::defaults();
        let materials = crate::adherend::materials();
        let ppa = materials["ppa"].lattice_bond().unwrap();
        let aluminium = materials["aluminium"].lattice_bond().unwrap();
        let mut scene = Scene::default();
        scene.bond_materials = vec![aluminium; crate::specimen::ADHEREND_TOP_BOND as usize + 1];
        scene.bond_materials[crate::specimen::ADHEREND_BOTTOM_BOND as usize] = ppa;
        let site = EffectSite { test: "slj", parameters: &parameters, seed: 1, strain_rate_1_s: 1.0 };
        AdherendPlasticity.apply(990.0, &mut scene, &site);
        assert_eq!(scene.bond_materials[crate::specimen::ADHEREND_BOTTOM_BOND as usize], ppa);
        let yielded = scene.bond_materials[crate::specimen::ADHEREND_TOP_BOND as usize];
        assert!((yielded.ref_strength_pa - 2.0 * 990e6).abs() < 1.0, "{}", yielded.ref_strength_pa);
    }
}
