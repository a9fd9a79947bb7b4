//! The Table 4 soft bond (SI units) and the bonded blocks built from it,
//! shared by the solver tests.

use native_dem::laws::{BondHistory, BreakRule, SoftBond, SoftBondParams};
use native_dem::{Bonds, Particles};

pub fn table4(rule: BreakRule) -> SoftBondParams {
    SoftBondParams { break_rule: rule, ..SoftBondParams::table4() }
}

/// Bonds between the discs closer than `reach`, every seventh such pair
/// left unbonded so that contacts form as well.
#[allow(dead_code)] // not every test file builds a block
pub fn bond_most_neighbours(p: &Particles, params: &SoftBondParams, reach: f64) -> Bonds {
    let mut bonds = Bonds::default();
    let mut neighbours = 0;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let distance = (p.position[j] - p.position[i]).norm();
            if distance >= reach {
                continue;
            }
            neighbours += 1;
            if neighbours % 7 != 3 {
                bonds.pair.push([i as u32, j as u32]);
                bonds.law.push(SoftBond::new(params, p.radius[i], p.radius[j], distance));
                bonds.history.push(BondHistory::default());
                bonds.dashpot.push(0.0);
            }
        }
    }
    bonds
}
