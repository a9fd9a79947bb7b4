/// gepdem GEP model.
#[allow(clippy::all)]
pub fn tensile_strength_mpa(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    0.17990051152782432 / 10f64.powf(sb_rmul) + 0.35980102305564865 * (sb_rmul * sb_ref_str_mpa) + 0.17990051152782432 * ((sb_rmul + alpha_a.powi(3).atan().log10()) * sb_ref_str_mpa) + 0.17990051152782432 * (sb_ref_str_mpa * (beta + sb_kratio.atan()).log10().powi(2)) - 0.11623689354073541
}
