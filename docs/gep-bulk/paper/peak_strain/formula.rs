/// gepdem GEP model.
#[allow(clippy::all)]
pub fn peak_strain(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    2.0 * rmin_mm + sb_ref_str_mpa * alpha_a.atan().powi(4) / (sb_emod_mpa * alpha_a.sqrt())
}
