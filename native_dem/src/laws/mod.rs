//! Interaction laws, one per file. Each is plain data plus an `update` that
//! turns kinematic increments into forces; the step pipeline never looks inside.

pub mod linear_contact;
pub mod soft_bond;

pub use linear_contact::{ContactResponse, LinearContact};
pub use soft_bond::{BondHistory, BondResponse, BondState, BreakRule, SoftBond, SoftBondParams};
