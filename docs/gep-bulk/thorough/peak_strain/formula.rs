/// gepdem GEP model.
#[allow(clippy::all)]
pub fn peak_strain(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    0.2596628944769483 * ((rmin_mm + alpha_a).powi(4).atan() * sb_ref_str_mpa / sb_emod_mpa) + 0.19253999487844997 * sb_kratio.log10().powi(2) + 0.19253999487844997 * (alpha_a.powi(4).atan() * (sb_ref_str_mpa / sb_emod_mpa + 1.176866887488703)) - 0.24233336876190448
}
