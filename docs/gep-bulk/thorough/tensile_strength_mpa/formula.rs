/// gepdem GEP model.
#[allow(clippy::all)]
pub fn tensile_strength_mpa(sb_emod_mpa: f64, sb_kratio: f64, sb_rmul: f64, sb_ref_str_mpa: f64, rmin_mm: f64, alpha_a: f64, beta: f64) -> f64 {
    0.5283171245044634 * (sb_ref_str_mpa * alpha_a.log10()).tanh() + 0.5283171245044634 * ((-0.022871888134515007) * sb_emod_mpa.log10()).tanh() + 0.5283171245044634 * (sb_ref_str_mpa * (rmin_mm.ln() * (sb_ref_str_mpa + sb_kratio)).exp() * sb_rmul) + 0.5283171245044634 * (sb_rmul * sb_ref_str_mpa) - 0.13563674344696164
}
