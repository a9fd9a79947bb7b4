//! Uniaxial tension: the bulk properties read off an engineering
//! stress–strain curve (paper §3.1), for a virtual UT and a lab UT alike.

use super::{interpolate_first_crossing, least_squares_slope};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BulkProperties {
    /// f_t: the peak engineering stress (MPa).
    pub tensile_strength_mpa: f64,
    /// ε_p: the engineering strain at f_t.
    pub peak_strain: f64,
    /// E_s: σ(ε = 0.1)/0.1 (MPa); `None` if the curve never reached ε = 0.1 before the peak.
    pub secant_modulus_mpa: Option<f64>,
    /// Least-squares slope (with intercept, which absorbs the start-up transient) over 0 < ε ≤ 0.05 (MPa).
    pub initial_modulus_mpa: Option<f64>,
    /// ∫σ dε over the whole curve (MJ/m³).
    pub energy_to_failure_mj_m3: f64,
}

pub const SECANT_STRAIN: f64 = 0.1;
const INITIAL_STRAIN: f64 = 0.05;

pub fn bulk(strain: &[f64], stress_mpa: &[f64]) -> Option<BulkProperties> {
    let (peak_index, &peak) = stress_mpa.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let secant = interpolate_first_crossing(&strain[..=peak_index], &stress_mpa[..=peak_index], SECANT_STRAIN)
        .map(|s| s / SECANT_STRAIN);
    let initial: Vec<(f64, f64)> = strain
        .iter()
        .zip(stress_mpa)
        .take(peak_index + 1)
        .take_while(|(&e, _)| e <= INITIAL_STRAIN)
        .filter(|(&e, _)| e > 0.0)
        .map(|(&e, &s)| (e, s))
        .collect();
    let energy = strain.windows(2).zip(stress_mpa.windows(2)).map(|(e, s)| 0.5 * (s[0] + s[1]) * (e[1] - e[0])).sum();
    Some(BulkProperties {
        tensile_strength_mpa: peak,
        peak_strain: strain[peak_index],
        secant_modulus_mpa: secant,
        initial_modulus_mpa: least_squares_slope(&initial),
        energy_to_failure_mj_m3: energy,
    })
}
