//! Comparing engines on the same virtual experiment: per-property relative
//! differences against the first engine, and whether each is within tolerance.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::virtual_tests::TestOutcome;

/// Default relative tolerances. The UT properties have their own, the moduli
/// tightest; a peak traction is a strength and takes f_t's; fracture energies
/// and joint loads fall under [`OTHER_TOLERANCE`].
pub const DEFAULT_TOLERANCES: [(&str, f64); 6] = [
    ("initial_modulus_mpa", 0.01),
    ("secant_modulus_mpa", 0.01),
    ("tensile_strength_mpa", 0.03),
    ("peak_strain", 0.05),
    ("energy_to_failure_mj_m3", 0.05),
    ("peak_traction_mpa", 0.03),
];
/// Tolerance of every other property a test reports.
pub const OTHER_TOLERANCE: f64 = 0.05;
/// Properties that only say where the run ended or how a curve looks, not compared.
/// The failure-surface shares are not compared as numbers (0 against 0.001
/// is no disagreement); the `failure_mode` label they lead to is.
const NOT_COMPARED: [&str; 6] = [
    "grip_strain_at_failure",
    "failure_in_gauge",
    "poisson_ratio",
    "plateau_fraction",
    "interface_failure_fraction",
    "adhesive_failure_fraction",
];

/// The tolerance of each property of a test with `property_names`.
pub fn tolerances_for(property_names: &[&str]) -> BTreeMap<String, f64> {
    property_names
        .iter()
        .filter(|p| !NOT_COMPARED.contains(p))
        .map(|p| {
            let t = DEFAULT_TOLERANCES.iter().find(|(k, _)| k == p).map_or(OTHER_TOLERANCE, |(_, t)| *t);
            (p.to_string(), t)
        })
        .collect()
}

#[derive(Clone, Debug, Serialize)]
pub struct Difference {
    pub property: String,
    pub engine: String,
    pub reference: Option<f64>,
    pub value: Option<f64>,
    /// (value − reference)/reference; `None` if either is missing.
    pub relative: Option<f64>,
    pub tolerance: f64,
    pub within: bool,
}

/// Differences of `other` from `reference` for every property with a tolerance.
pub fn compare(
    reference: &TestOutcome,
    engine: &str,
    other: &TestOutcome,
    tolerances: &BTreeMap<String, f64>,
) -> Vec<Difference> {
    tolerances
        .iter()
        .map(|(property, &tolerance)| {
            let a = reference.properties.get(property).copied().flatten();
            let b = other.properties.get(property).copied().flatten();
            let relative = a.zip(b).map(|(a, b)| (b - a) / a);
            // Both engines failing to reach a property is agreement; one reaching it is not.
            let within = match (a, b) {
                (None, None) => true,
                _ => relative.is_some_and(|r| r.abs() <= tolerance),
            };
            Difference {
                property: property.clone(),
                engine: engine.to_string(),
                reference: a,
                value: b,
                relative,
                tolerance,
                within,
            }
        })
        .chain(reference.labels.iter().map(|(label, a)| Difference {
            property: label.clone(),
            engine: engine.to_string(),
            reference: None,
            value: None,
            relative: None,
            tolerance: 0.0,
            within: other.labels.get(label) == Some(a),
        }))
        .collect()
}
