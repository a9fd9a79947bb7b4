//! Interaction laws, one per file. Each is plain data plus an `update` that
//! turns kinematic increments into forces; the step pipeline never looks inside.
//! `bond_law.rs` registers the bond laws a parameter file can name.

pub mod bond_law;
pub mod linear_contact;
pub mod soft_bond;
pub mod void_growth_bond;

pub use bond_law::BondLaw;
pub use linear_contact::{ContactResponse, LinearContact};
pub use soft_bond::{BondHistory, BondResponse, BondState, BreakRule, SoftBond, SoftBondParams};
