/// gepdem GEP model.
#[allow(clippy::all)]
pub fn tensile_strength_mpa(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    sb_rmul.powi(2).ln() + sb_ref_str_mpa.powi(2).ln() + 1.0 / (sb_rmul * sb_ref_str_mpa).log10().powi(6)
}
