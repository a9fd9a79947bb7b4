//! Strain-rate dependence: a polymer adhesive is stiffer and stronger the
//! faster it is strained, while the model is calibrated at one rate, the bulk
//! tensile test's. A thin bond line at the same cross-head speed is strained
//! far faster (v/t instead of v/L), so the joints see a stiffer, stronger
//! adhesive. The effect scales the adhesive bonds' E_m and f_r by
//! (ε̇/ε̇_ref)^n, ε̇ the test's nominal strain rate and ε̇_ref the rate the
//! model was calibrated at (`material.calibration_rate_per_s`, recorded
//! by the calibration from its tests; "auto" is the parameter set's own UT,
//! `ut.grip_speed_m_s / ut.length_mm`). A UT run faster than the calibration
//! is therefore stiffer too, so a tension series at several rates can be
//! diagnosed; at the calibration's own rate the factor is 1.

use super::effect::{adhesive_materials, Effect, EffectParameter, EffectSite};
use crate::scene::Scene;

pub struct StrainRate;

const PARAMETER: EffectParameter = EffectParameter {
    name: "rate_exponent",
    unit: "-",
    min: 0.0,
    max: 0.3,
    neutral: 0.0,
    screening: 0.1,
    detectable: (0.03, 0.3),
};

/// The nominal strain rate (1/s) of the parameter set's UT.
pub fn ut_strain_rate(parameters: &crate::config::Parameters) -> f64 {
    parameters.ut.nominal_strain_rate()
}

/// The rate (1/s) the model was calibrated at: what the effect scales from.
pub fn reference_strain_rate(parameters: &crate::config::Parameters) -> f64 {
    parameters.material.calibration_rate_per_s.value().unwrap_or_else(|| ut_strain_rate(parameters))
}

/// The factor on stiffness and strength at `rate` (1/s).
pub fn rate_factor(exponent: f64, rate_1_s: f64, reference_1_s: f64) -> f64 {
    if rate_1_s > 0.0 && reference_1_s > 0.0 {
        (rate_1_s / reference_1_s).powf(exponent)
    } else {
        1.0
    }
}

impl Effect for StrainRate {
    fn name(&self) -> &'static str {
        "strain_rate"
    }

    fn summary(&self) -> &'static str {
        "adhesive stiffness and strength scale as (strain rate / the rate the model was calibrated at)^n"
    }

    fn parameter(&self) -> &'static EffectParameter {
        &PARAMETER
    }

    fn apply(&self, value: f64, scene: &mut Scene, site: &EffectSite) {
        let factor = rate_factor(value, site.strain_rate_1_s, reference_strain_rate(site.parameters));
        for k in adhesive_materials(scene) {
            let bond = &mut scene.bond_materials[k];
            bond.emod_pa *= factor;
            bond.ref_strength_pa *= factor;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_is_one_at_the_reference_rate_and_grows_with_rate() {
        assert_eq!(rate_factor(0.1, 5.0, 5.0), 1.0);
        assert!((rate_factor(0.1, 50.0, 5.0) - 10f64.powf(0.1)).abs() < 1e-12);
        assert_eq!(rate_factor(0.0, 500.0, 5.0), 1.0);
    }

    #[test]
    fn the_reference_is_the_recorded_calibration_rate_not_the_test_being_run() {
        let mut p = crate::config::defaults();
        // Unrecorded: the parameter set's own UT, so its UT is unchanged.
        assert_eq!(reference_strain_rate(&p), ut_strain_rate(&p));
        p.material.calibration_rate_per_s = crate::config::AutoOr::Value(0.01);
        // A UT run five times faster than the calibration sees 5^n, whatever its own speed.
        p.ut.grip_speed_m_s = 0.05 * p.ut.length_mm * 1e-3;
        let factor = rate_factor(0.2, ut_strain_rate(&p), reference_strain_rate(&p));
        assert!((factor - 5f64.powf(0.2)).abs() < 1e-12, "{factor}");
        p.ut.grip_speed_m_s *= 3.0;
        assert_eq!(reference_strain_rate(&p), 0.01);
    }
}
