//! The registry of bond laws: every law a bond can follow, by the name a
//! parameter file selects it with (`material.bond_law`). A law is one file in
//! this folder; registering it is one variant here and one arm in
//! [`BondLaw::strength_scale`].
//!
//! Every law shares the soft bond's constants and kinematics (one C ABI, so
//! all three engines run every law); a law changes how the bond's strength
//! envelope responds to what surrounds it.

use serde::{Deserialize, Serialize};

use super::void_growth_bond;

#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BondLaw {
    /// The paper's soft bond (`soft_bond.rs`): a fixed strength envelope.
    #[default]
    Soft = 0,
    /// The soft bond whose envelope shrinks as the material around it
    /// dilates (`void_growth_bond.rs`).
    VoidGrowth = 1,
}

impl BondLaw {
    pub fn name(self) -> &'static str {
        match self {
            BondLaw::Soft => "soft",
            BondLaw::VoidGrowth => "void_growth",
        }
    }

    /// Whether the law reads the dilatation around the bond: engines fit the
    /// discs' deformation only when some bond needs it.
    pub fn needs_dilatation(self) -> bool {
        matches!(self, BondLaw::VoidGrowth)
    }

    /// Factor on the strength envelope (stresses and stretches alike) given the
    /// dilatation J̄ − 1 around the bond.
    #[inline(always)]
    pub fn strength_scale(self, sensitivity: f64, local_dilatation: f64) -> f64 {
        match self {
            BondLaw::Soft => 1.0,
            BondLaw::VoidGrowth => void_growth_bond::strength_scale(sensitivity, local_dilatation),
        }
    }
}
