/// gepdem GEP model.
#[allow(clippy::all)]
pub fn secant_modulus_mpa(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    (2.0 * (sb_emod_mpa * sb_rmul) + sb_rmul).exp().log10() + (sb_emod_mpa / alpha_a).atan() + (beta.powi(8).atan() - sb_kratio * alpha_a + sb_rmul).atan()
}
