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

/// A curve that ends at its highest stress while its tangent is still at
/// least this share of its secant there ended rising: the specimen had not
/// failed (a test stopped short, or a loading–unloading cycle's loading
/// branch). A specimen that tore, even outside the gauge, ends flat or
/// falling. Small, because an elastomer's curve is very concave before it
/// stiffens: VHB 4910 at stretch 1.5 has a tangent of 15 % of its secant.
pub const STILL_RISING_TANGENT_SHARE: f64 = 0.05;

/// Whether the curve ends while still rising (see [`STILL_RISING_TANGENT_SHARE`]):
/// its highest stress lies in the last tenth of its strain range, and the
/// tangent over that tenth is at least that share of the secant σ/ε at the end.
pub fn ends_rising(strain: &[f64], stress_mpa: &[f64]) -> bool {
    let Some(&end_strain) = strain.last() else { return false };
    let start = strain.first().copied().unwrap_or(0.0);
    let Some((peak_k, &peak)) = stress_mpa.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) else { return false };
    let from = end_strain - 0.1 * (end_strain - start);
    if !(end_strain > start && end_strain > 0.0 && peak > 0.0 && strain[peak_k] >= from) {
        return false;
    }
    let tail: Vec<(f64, f64)> =
        strain.iter().zip(stress_mpa).filter(|(&e, _)| e >= from).map(|(&e, &s)| (e, s)).collect();
    least_squares_slope(&tail).is_some_and(|tangent| tangent >= STILL_RISING_TANGENT_SHARE * peak / end_strain)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_curve_that_ends_rising_has_not_failed_and_one_that_ends_flat_has() {
        let strain: Vec<f64> = (0..=100).map(|k| k as f64 * 0.02).collect();
        // Hyperelastic-like loading to ε = 2: still rising at the end.
        let rising: Vec<f64> = strain.iter().map(|e| 0.1 * e + 0.02 * e * e).collect();
        assert!(ends_rising(&strain, &rising));
        // Softening to a plateau at the end (a tear outside the gauge stops the strain there).
        let flat: Vec<f64> = strain.iter().map(|e| 1.0 - (-3.0 * e).exp()).collect();
        assert!(!ends_rising(&strain, &flat));
        // An elastomer before it stiffens: concave, its tangent 15 % of its secant, still rising.
        let concave: Vec<f64> = strain.iter().map(|e| e.powf(0.15)).collect();
        assert!(ends_rising(&strain, &concave));
        // Past a peak.
        let fallen: Vec<f64> = strain.iter().map(|e| e * (2.5 - e)).collect();
        assert!(!ends_rising(&strain, &fallen));
    }
}
