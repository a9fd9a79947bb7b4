/// gepdem GEP model.
#[allow(clippy::all)]
pub fn secant_modulus_mpa(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    0.6353959853662658 * (sb_emod_mpa * sb_rmul / alpha_a.atan()).sqrt() + 0.05320218525485928 * (beta / sb_rmul) + 0.6353959853662658 * (sb_rmul * sb_emod_mpa / alpha_a) + 0.6353959853662658 * (sb_rmul * sb_emod_mpa / sb_kratio.sqrt()) - 0.6714561680288247
}
