/// gepdem GEP model.
#[allow(clippy::all)]
pub fn mode_ii_fracture_energy_n_per_mm(sb_kratio: f64, beta: f64, sb_ref_str_mpa: f64) -> f64 {
    0.7017904408281384 * (sb_ref_str_mpa - beta).exp() - 0.7017904408281384 / beta - 0.7017904408281384 * beta + 0.7017904408281384 * sb_ref_str_mpa.atan() + 1.3924493331991048
}
