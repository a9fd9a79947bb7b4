//! What every unmodelled effect is: the [`Effect`] interface, its one
//! parameter, the site it is applied at, and the bond materials an effect
//! may edit. The registry that names the effects is in the parent module.

use serde::Serialize;

use crate::config::Parameters;
use crate::scene::Scene;
use crate::specimen::BondRole;

/// The one parameter of an effect, with its unit and admissible range.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct EffectParameter {
    pub name: &'static str,
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
    /// The value at which the effect is off (the base model).
    pub neutral: f64,
    /// A clearly active value, where the diagnosis measures the sensitivity.
    pub screening: f64,
    /// The magnitudes at which some phase of a standard test (the blind
    /// bench's UT, normal, shear, lap joint and short DCB on
    /// data/diagnosis_quick.toml) moves by more than twice the scatter, as
    /// the blind bench measured them (`cargo bench --bench diagnosis_blind`
    /// prints the measurement beside this declaration).
    pub detectable: (f64, f64),
}

/// Where an effect is being applied: the test, its parameters and its seed,
/// and the test's nominal strain rate in the adhesive.
pub struct EffectSite<'a> {
    pub test: &'a str,
    pub parameters: &'a Parameters,
    pub seed: u64,
    pub strain_rate_1_s: f64,
}

pub trait Effect: Sync {
    fn name(&self) -> &'static str;
    /// One line for `gepdem effects`.
    fn summary(&self) -> &'static str;
    fn parameter(&self) -> &'static EffectParameter;
    /// Edits `scene` so that it carries the effect at `value`.
    fn apply(&self, value: f64, scene: &mut Scene, site: &EffectSite);
    /// Raised whenever a change to `apply` alters the curves it gives, so
    /// that runs kept by an earlier version (the run store, `crate::runs`) are
    /// not mistaken for runs of this one.
    fn revision(&self) -> u32 {
        1
    }
}

/// The bond materials that are the adhesive: its own, and an interface that
/// fails cohesively (a copy of the adhesive's bond, `adherend::interface_bond`).
pub fn adhesive_materials(scene: &Scene) -> Vec<usize> {
    let adhesive = scene.bond_materials.first().copied();
    (0..scene.bond_materials.len())
        .filter(|&k| match BondRole::of(k) {
            BondRole::Adhesive => true,
            BondRole::Interface => Some(scene.bond_materials[k]) == adhesive,
            _ => false,
        })
        .collect()
}

/// The bond materials in `role`.
pub fn materials_in(scene: &Scene, role: BondRole) -> Vec<usize> {
    (0..scene.bond_materials.len()).filter(|&k| BondRole::of(k) == role).collect()
}
