/// gepdem GEP model.
#[allow(clippy::all)]
pub fn peak_strain(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    0.42950579986674875 * (sb_kratio.log10() * alpha_a / sb_emod_mpa) + 0.42950579986674875 * (sb_ref_str_mpa * alpha_a / sb_emod_mpa) + 0.42950579986674875 * (0.10207994239152265 * (10f64.powf(alpha_a) * sb_ref_str_mpa / sb_ref_str_mpa.atan())).atan() + 0.42950579986674875 * (sb_emod_mpa * 1.0 / alpha_a.tanh().sqrt()).atan() - 1.1208838916181918
}
