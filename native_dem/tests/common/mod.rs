//! The Table 4 soft bond (SI units), shared by the solver tests.

use native_dem::laws::{BreakRule, SoftBondParams};

pub fn table4(rule: BreakRule) -> SoftBondParams {
    SoftBondParams { break_rule: rule, ..SoftBondParams::table4() }
}
