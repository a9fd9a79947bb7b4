//! Gene expression programming (Ferreira), one concept per file:
//! * [`symbols`]: the protected function set and the symbols of a gene;
//! * [`karva`]: reading a gene's K-expression into a tree and evaluating it.
//!
//! Still to come (issue 4): chromosomes with a linking function, the genetic
//! operators, GEP-RNC constants, selection, constant optimisation, the
//! Pareto front, simplification and the exports.

pub mod karva;
pub mod symbols;
