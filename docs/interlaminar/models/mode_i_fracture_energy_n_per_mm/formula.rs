/// gepdem GEP model.
#[allow(clippy::all)]
pub fn mode_i_fracture_energy_n_per_mm(sb_kratio: f64, beta: f64, sb_ref_str_mpa: f64) -> f64 {
    0.8936192794205392 * 10f64.powf(beta.atan().powi(2)).tanh().powi(4) + 0.8936192794205392 * 10f64.powf(beta.log10() + sb_ref_str_mpa.sqrt() - beta) + 0.8936192794205392 * (2.0 * (beta.powi(2) * (sb_ref_str_mpa.sqrt() - beta))).tanh().exp() + 0.8936192794205392 * beta.powi(16).atan().tanh() - 2.0609102000882755
}
