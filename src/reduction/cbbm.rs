//! The compliance-based beam method (CBBM) for DCB and ENF: G and the
//! R-curve from load and load-point displacement alone, with neither the
//! crack tip nor the crack length watched during the test. A virtual DCB or
//! ENF and a lab curve of one go through the same functions here.
//!
//! Per unit width throughout: loads in N/m, displacements in m, G in J/m².

use serde::Serialize;

use super::{least_squares_slope, peak};

/// Poisson's ratio assumed for an adherend whose shear modulus is not given:
/// G = E/(2(1 + ν)), isotropic.
pub const ISOTROPIC_POISSON: f64 = 0.3;

/// The adherend arm's elastic constants as the user knows them. A modulus
/// left out is what CBBM fits: the flexural modulus E_f from the initial
/// compliance, which then also sets the root-rotation correction Δ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ArmModuli {
    /// E₁₁ along the arm (Pa): sets Δ. `None`: Δ follows the fitted E_f.
    pub longitudinal_pa: Option<f64>,
    /// E₂₂ through the thickness (Pa), in Δ's Γ; `None`: equal to E₁₁.
    pub transverse_pa: Option<f64>,
    /// G₁₃ (Pa); `None`: E₁₁/(2(1 + ν)) with ν = [`ISOTROPIC_POISSON`].
    pub shear_pa: Option<f64>,
}

impl ArmModuli {
    /// An isotropic arm of known E and G.
    pub fn isotropic(e_pa: f64, g_pa: f64) -> Self {
        ArmModuli { longitudinal_pa: Some(e_pa), transverse_pa: None, shear_pa: Some(g_pa) }
    }

    /// (E₁₁, E₂₂, G₁₃) with what is missing taken from `fitted` E_f.
    fn resolved(&self, fitted_pa: f64) -> (f64, f64, f64) {
        let e11 = self.longitudinal_pa.unwrap_or(fitted_pa);
        let e22 = self.transverse_pa.unwrap_or(e11);
        let g13 = self.shear_pa.unwrap_or(e11 / (2.0 * (1.0 + ISOTROPIC_POISSON)));
        (e11, e22, g13)
    }
}

/// Corrected beam theory's crack-length correction Δ for an orthotropic arm of
/// thickness h (Wang & Williams; ISO 25217): h·√(E₁₁/(11G₁₃)·(3 − 2(Γ/(1+Γ))²)),
/// Γ = 1.18·√(E₁₁E₂₂)/G₁₃.
pub fn crack_length_correction(e11_pa: f64, e22_pa: f64, g13_pa: f64, h_m: f64) -> f64 {
    let gamma = 1.18 * (e11_pa * e22_pa).sqrt() / g13_pa;
    h_m * (e11_pa / (11.0 * g13_pa) * (3.0 - 2.0 * (gamma / (1.0 + gamma)).powi(2))).sqrt()
}

/// What CBBM gives at every point of a curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cbbm {
    /// Flexural modulus fitted to C₀ (Pa).
    pub flexural_modulus_pa: f64,
    /// The shear modulus used (Pa): given, or from the fitted modulus.
    pub shear_modulus_pa: f64,
    /// Points with no load or displacement yet are NaN.
    pub equivalent_crack_m: Vec<f64>,
    pub energy_release_rate_j_m2: Vec<f64>,
}

/// Fixed-point iterations for E_f when Δ depends on it; it converges in a
/// handful (each step changes Δ by a few per cent of a small correction).
const FLEXURAL_FIT_ITERATIONS: usize = 200;
const FLEXURAL_FIT_TOLERANCE: f64 = 1e-12;

/// CBBM for DCB (de Moura, Morais & Dourado, Eng. Fract. Mech. 75, 2008; for
/// bonded joints de Moura, Campilho & Gonçalves, Compos. Sci. Technol. 68,
/// 2008): from the initial compliance C₀ (m per N/m) at crack a₀, the
/// flexural modulus E_f = 8(a₀ + Δ)³/(h³(C₀ − 12(a₀ + Δ)/(5hG))), then each
/// point's equivalent crack a_e from its compliance (the one real root of
/// α a³ + β a − δ/P = 0) and G_I = 6P²/h·(2a_e²/(h²E_f) + 1/(5G)).
pub fn cbbm_dcb(
    load_n_per_m: &[f64],
    opening_m: &[f64],
    c0_m_per_n: f64,
    a0_m: f64,
    h_m: f64,
    moduli: ArmModuli,
) -> Option<Cbbm> {
    let fit = |e_guess: f64| -> Option<(f64, f64)> {
        let (e11, e22, g13) = moduli.resolved(e_guess);
        let a = a0_m + crack_length_correction(e11, e22, g13, h_m);
        let shear_part = 12.0 * a / (5.0 * h_m * g13);
        (c0_m_per_n > shear_part).then(|| (8.0 * a.powi(3) / (h_m.powi(3) * (c0_m_per_n - shear_part)), g13))
    };
    // The Euler–Bernoulli modulus at a₀ is the starting guess.
    let mut ef = 8.0 * a0_m.powi(3) / (h_m.powi(3) * c0_m_per_n);
    let mut g13 = 0.0;
    for _ in 0..FLEXURAL_FIT_ITERATIONS {
        let (next, g) = fit(ef)?;
        let change = ((next - ef) / ef).abs();
        (ef, g13) = (next, g);
        if moduli.longitudinal_pa.is_some() || change < FLEXURAL_FIT_TOLERANCE {
            break;
        }
    }
    if !(ef.is_finite() && ef > 0.0) {
        return None;
    }
    let alpha = 8.0 / (h_m.powi(3) * ef);
    let beta = 12.0 / (5.0 * h_m * g13);
    let mut crack = Vec::with_capacity(load_n_per_m.len());
    let mut energy = Vec::with_capacity(load_n_per_m.len());
    for (&p, &d) in load_n_per_m.iter().zip(opening_m) {
        if !(p > 0.0 && d > 0.0) {
            crack.push(f64::NAN);
            energy.push(f64::NAN);
            continue;
        }
        // α a³ + β a + γ = 0 with α, β > 0 has one real root (Cardano).
        let gamma = -d / p;
        let (pp, q) = (beta / alpha, gamma / alpha);
        let disc = (q / 2.0).powi(2) + (pp / 3.0).powi(3);
        let ae = (-q / 2.0 + disc.sqrt()).cbrt() + (-q / 2.0 - disc.sqrt()).cbrt();
        crack.push(ae);
        energy.push(6.0 * p * p / h_m * (2.0 * ae * ae / (h_m * h_m * ef) + 1.0 / (5.0 * g13)));
    }
    Some(Cbbm {
        flexural_modulus_pa: ef,
        shear_modulus_pa: g13,
        equivalent_crack_m: crack,
        energy_release_rate_j_m2: energy,
    })
}

/// The shear part 3L/(10Gh) of the ENF's compliance (per unit width).
pub fn enf_shear_compliance(half_span_m: f64, h_m: f64, g_pa: f64) -> f64 {
    3.0 * half_span_m / (10.0 * g_pa * h_m)
}

/// CBBM for ENF, the "crack equivalent concept" (de Moura, Silva, de Morais &
/// Morais, Eng. Fract. Mech. 73, 2006; for bonded joints de Moura, Campilho &
/// Gonçalves, Int. J. Solids Struct. 46, 2009): from the load P (N/m) and
/// load-point deflection δ (m) of each point and the initial compliance C₀ at
/// crack a₀, a flexural modulus E_f = (3a₀³ + 2L³)/(8h³(C₀ − 3L/(10Gh))), the
/// equivalent crack a_e³ = (C_c/C₀c)·a₀³ + (2/3)(C_c/C₀c − 1)·L³
/// (C_c = δ/P − 3L/(10Gh)) and G_II = 9P²a_e²/(16E_f h³). E_f absorbs what
/// the perfectly bonded beam theory misses (root rotation, a compliant bond
/// line), and a_e the process zone.
fn cbbm_enf_at_shear_modulus(
    load_n_per_m: &[f64],
    deflection_m: &[f64],
    c0_m_per_n: f64,
    (a0_m, half_span_m, h_m): (f64, f64, f64),
    g_pa: f64,
) -> Option<Cbbm> {
    let shear = enf_shear_compliance(half_span_m, h_m, g_pa);
    let c0c = c0_m_per_n - shear;
    if !(c0c > 0.0) {
        return None;
    }
    let l3 = half_span_m.powi(3);
    let ef = (3.0 * a0_m.powi(3) + 2.0 * l3) / (8.0 * h_m.powi(3) * c0c);
    let mut crack = Vec::with_capacity(load_n_per_m.len());
    let mut energy = Vec::with_capacity(load_n_per_m.len());
    for (&p, &d) in load_n_per_m.iter().zip(deflection_m) {
        let ratio = (d / p - shear) / c0c;
        let ae3 = ratio * a0_m.powi(3) + 2.0 / 3.0 * (ratio - 1.0) * l3;
        if !(p > 0.0 && d > 0.0 && ae3 > 0.0) {
            crack.push(f64::NAN);
            energy.push(f64::NAN);
            continue;
        }
        let ae = ae3.cbrt();
        crack.push(ae);
        energy.push(9.0 * p * p * ae * ae / (16.0 * ef * h_m.powi(3)));
    }
    Some(Cbbm {
        flexural_modulus_pa: ef,
        shear_modulus_pa: g_pa,
        equivalent_crack_m: crack,
        energy_release_rate_j_m2: energy,
    })
}

/// CBBM for ENF with the arm's shear modulus as the user knows it: given,
/// from a given Young's modulus, or, with neither, from the fitted E_f itself
/// (a fixed point: E_f depends on G through the shear compliance).
pub fn cbbm_enf(
    load_n_per_m: &[f64],
    deflection_m: &[f64],
    c0_m_per_n: f64,
    a0_m: f64,
    half_span_m: f64,
    h_m: f64,
    moduli: ArmModuli,
) -> Option<Cbbm> {
    let geometry = (a0_m, half_span_m, h_m);
    let at = |g: f64| cbbm_enf_at_shear_modulus(load_n_per_m, deflection_m, c0_m_per_n, geometry, g);
    if moduli.shear_pa.is_some() || moduli.longitudinal_pa.is_some() {
        return at(moduli.resolved(f64::NAN).2);
    }
    let mut ef = (3.0 * a0_m.powi(3) + 2.0 * half_span_m.powi(3)) / (8.0 * h_m.powi(3) * c0_m_per_n);
    for _ in 0..FLEXURAL_FIT_ITERATIONS {
        let g = moduli.resolved(ef).2;
        let next = cbbm_enf_at_shear_modulus(&[], &[], c0_m_per_n, geometry, g)?.flexural_modulus_pa;
        let change = ((next - ef) / ef).abs();
        ef = next;
        if change < FLEXURAL_FIT_TOLERANCE {
            break;
        }
    }
    at(moduli.resolved(ef).2)
}

/// The mean of an R-curve over propagation: the points from the peak on
/// whose load stays at or above `load_fraction` of the peak, with
/// `energy_at(k)` the energy release rate at point k (points where it is
/// `None` or not finite are left out). `None` if no point is left.
pub fn propagation_mean(
    load: &[f64],
    peak_k: usize,
    peak: f64,
    load_fraction: f64,
    energy_at: impl Fn(usize) -> Option<f64>,
) -> Option<f64> {
    let plateau: Vec<f64> =
        propagation_points(load, peak_k, peak, load_fraction).filter_map(energy_at).filter(|g| g.is_finite()).collect();
    (!plateau.is_empty()).then(|| plateau.iter().sum::<f64>() / plateau.len() as f64)
}

fn propagation_points(load: &[f64], peak_k: usize, peak: f64, load_fraction: f64) -> impl Iterator<Item = usize> + '_ {
    (peak_k..load.len()).filter(move |&k| load[k] >= load_fraction * peak)
}

/// Share of the peak load above which a point after the peak counts as
/// propagation: below it the arms unload faster than the crack grows.
pub const PLATEAU_LOAD_FRACTION: f64 = 0.5;

/// Share of the peak load between which, before the peak, a lab curve is
/// taken as linear for C₀: above the seating at the start, below the
/// process zone's nonlinearity.
pub const COMPLIANCE_WINDOW: (f64, f64) = (0.1, 0.5);

/// The initial compliance (m per N/m): least squares of displacement on load
/// (with an intercept, which absorbs seating) over the points before the
/// peak whose load lies within `window` × the peak.
pub fn initial_compliance(load: &[f64], displacement: &[f64], window: (f64, f64)) -> Option<f64> {
    let (peak_k, peak) = peak(load)?;
    let points: Vec<(f64, f64)> = (0..=peak_k)
        .filter(|&k| load[k] >= window.0 * peak && load[k] <= window.1 * peak)
        .map(|k| (load[k], displacement[k]))
        .collect();
    least_squares_slope(&points).filter(|c| *c > 0.0)
}

/// The plateau G of an R-curve and how it was read, for a report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plateau {
    pub energy_release_rate_n_per_mm: f64,
    /// Points averaged.
    pub points: usize,
    /// Equivalent crack lengths they span (mm).
    pub crack_from_mm: f64,
    pub crack_to_mm: f64,
    pub how: String,
}

/// Reads the plateau of a CBBM R-curve: the mean over propagation (from the
/// peak on, while the load stays ≥ [`PLATEAU_LOAD_FRACTION`] of the peak).
/// `None` when the curve ends at its peak, so that nothing propagated.
pub fn plateau(load: &[f64], cbbm: &Cbbm) -> Option<Plateau> {
    let (peak_k, peak) = peak(load)?;
    if peak_k + 1 >= load.len() {
        return None;
    }
    let used: Vec<usize> = propagation_points(load, peak_k, peak, PLATEAU_LOAD_FRACTION)
        .filter(|&k| cbbm.energy_release_rate_j_m2[k].is_finite())
        .collect();
    if used.is_empty() {
        return None;
    }
    let g = used.iter().map(|&k| cbbm.energy_release_rate_j_m2[k]).sum::<f64>() / used.len() as f64 * 1e-3;
    let cracks = used.iter().map(|&k| cbbm.equivalent_crack_m[k] * 1e3);
    let (lo, hi) = cracks.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c), b.max(c)));
    Some(Plateau {
        energy_release_rate_n_per_mm: g,
        points: used.len(),
        crack_from_mm: lo,
        crack_to_mm: hi,
        how: format!(
            "mean of G over the {} points from the peak load on while the load stays at or above {:.0} % of it \
             (equivalent crack {lo:.1} to {hi:.1} mm)",
            used.len(),
            100.0 * PLATEAU_LOAD_FRACTION
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn propagation_mean_averages_the_plateau_after_the_peak() {
        // Peak 10 at k = 2; from there the loads 10, 8, 6, 4 keep the first
        // three at or above half the peak; the NaN point is left out.
        let load = [2.0, 6.0, 10.0, 8.0, 6.0, 4.0];
        let g = [f64::NAN, 9.0, 1.0, f64::NAN, 3.0, 100.0];
        let mean = propagation_mean(&load, 2, 10.0, 0.5, |k| Some(g[k])).unwrap();
        assert!((mean - 2.0).abs() < 1e-12, "{mean}");
        assert!(propagation_mean(&load, 2, 10.0, 0.5, |_| None).is_none());
    }

    /// Corrected beam theory's compliance 8(a + Δ)³/(E h³) + 12(a + Δ)/(5Gh)
    /// per unit width, the forward model CBBM inverts.
    fn dcb_compliance(a: f64, e: f64, g: f64, h: f64) -> f64 {
        let a = a + crack_length_correction(e, e, g, h);
        8.0 * a.powi(3) / (e * h.powi(3)) + 12.0 * a / (5.0 * g * h)
    }

    #[test]
    fn dcb_with_the_modulus_fitted_recovers_the_crack_and_g_of_an_isotropic_arm() {
        // Aluminium arms 3 mm thick, a₀ = 50 mm, G_c = 2 kJ/m²: a curve that
        // follows corrected beam theory, the load at each crack such that G = G_c.
        let (e, h, a0, gc) = (70e9, 3e-3, 50e-3, 2000.0);
        let g = e / (2.0 * (1.0 + ISOTROPIC_POISSON));
        let c0 = dcb_compliance(a0, e, g, h);
        let cracks: Vec<f64> = (0..40).map(|k| a0 + k as f64 * 1e-3).collect();
        let delta = crack_length_correction(e, e, g, h);
        // G = P²/2·dC/da = 12P²(a + Δ)²/(E h³) + 6P²/(5Gh).
        let load: Vec<f64> = cracks
            .iter()
            .map(|&a| (gc / (12.0 * (a + delta).powi(2) / (e * h.powi(3)) + 6.0 / (5.0 * g * h))).sqrt())
            .collect();
        let opening: Vec<f64> = cracks.iter().zip(&load).map(|(&a, &p)| p * dcb_compliance(a, e, g, h)).collect();
        let fitted = cbbm_dcb(&load, &opening, c0, a0, h, ArmModuli::default()).unwrap();
        assert!((fitted.flexural_modulus_pa / e - 1.0).abs() < 1e-9, "E_f {:e}", fitted.flexural_modulus_pa);
        for (k, &a) in cracks.iter().enumerate() {
            let ae = fitted.equivalent_crack_m[k];
            assert!((ae - (a + delta)).abs() < 1e-9, "a_e {ae} against {}", a + delta);
            let gk = fitted.energy_release_rate_j_m2[k];
            assert!((gk / gc - 1.0).abs() < 1e-6, "G {gk} at a = {a}");
        }
        // Told the modulus, the same curve reads the same.
        let told = cbbm_dcb(&load, &opening, c0, a0, h, ArmModuli::isotropic(e, g)).unwrap();
        assert!((told.energy_release_rate_j_m2[10] / gc - 1.0).abs() < 1e-6);
    }

    #[test]
    fn plateau_reads_the_propagation_and_refuses_a_curve_that_ends_at_its_peak() {
        let load = [1.0, 5.0, 10.0, 8.0, 7.0, 2.0];
        let cbbm = Cbbm {
            flexural_modulus_pa: 1.0,
            shear_modulus_pa: 1.0,
            equivalent_crack_m: vec![0.05, 0.05, 0.051, 0.053, 0.056, 0.06],
            energy_release_rate_j_m2: vec![f64::NAN, 500.0, 1000.0, 1200.0, 1400.0, 300.0],
        };
        let p = plateau(&load, &cbbm).unwrap();
        assert_eq!(p.points, 3);
        assert!((p.energy_release_rate_n_per_mm - 1.2).abs() < 1e-12);
        assert!((p.crack_from_mm - 51.0).abs() < 1e-9 && (p.crack_to_mm - 56.0).abs() < 1e-9);
        assert!(plateau(&load[..3], &cbbm).is_none());
    }
}
