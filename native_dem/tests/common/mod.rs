//! The Table 4 soft bond (SI units), shared by the solver tests.

use native_dem::laws::{BondLaw, BreakRule, SoftBondParams};

pub fn table4(rule: BreakRule) -> SoftBondParams {
    SoftBondParams {
        emod_pa: 1.0e6,
        kratio: 3.6,
        rmul: 1.8,
        ref_strength_pa: 2.1e6,
        beta: 0.25,
        friction_angle_rad: 30f64.to_radians(),
        softening_factor: 100.0,
        cut: 0.9,
        compression_ratio: SoftBondParams::PAPER_COMPRESSION_RATIO,
        tension_stiffening: SoftBondParams::PAPER_TENSION_STIFFENING,
        break_rule: rule,
        law: BondLaw::Soft,
        dilatation_sensitivity: 0.0,
    }
}
