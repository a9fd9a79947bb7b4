//! Traction–separation laws (paper §4.2): the fracture energy to a share of
//! the peak traction, the peak traction and the law's shape, for the virtual
//! interlaminar models and a lab's bonded butt or shear specimens alike.

use super::least_squares_slope;

/// What a traction–separation curve yields (paper §4.2).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TractionSeparation {
    pub peak_traction_mpa: f64,
    pub separation_at_peak_mm: f64,
    /// Where the traction, after the peak, first falls below `threshold × peak`.
    pub separation_at_failure_mm: f64,
    /// Area under the curve up to `separation_at_failure_mm` (MPa·mm = N/mm).
    pub fracture_energy_n_per_mm: f64,
    /// Share of the failure separation over which the traction stays ≥ 90 % of the peak:
    /// near 0 for a triangular law, large for a trapezoidal one.
    pub plateau_fraction: f64,
}

/// The share of the peak at which a lab's traction–separation curve counts as failed (paper §4.2).
pub const FRACTURE_THRESHOLD: f64 = 0.1;

/// Plateau fraction above which a law reads as trapezoidal rather than triangular.
pub const TRAPEZOIDAL_PLATEAU: f64 = 0.2;

/// G as the area under traction–separation until the traction falls below
/// `threshold` × peak; `None` if the curve never gets there.
pub fn traction_separation(separation_mm: &[f64], traction_mpa: &[f64], threshold: f64) -> Option<TractionSeparation> {
    let (peak_k, &peak) = traction_mpa.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if !(peak > 0.0) {
        return None;
    }
    let level = threshold * peak;
    let end = (peak_k..traction_mpa.len()).find(|&k| traction_mpa[k] < level)?;
    // Interpolate the crossing between end − 1 and end.
    let (s0, s1, t0, t1) = (separation_mm[end - 1], separation_mm[end], traction_mpa[end - 1], traction_mpa[end]);
    let crossing = if t0 != t1 { s0 + (t0 - level) / (t0 - t1) * (s1 - s0) } else { s1 };
    let mut area = 0.0;
    for k in 1..end {
        area += 0.5 * (traction_mpa[k] + traction_mpa[k - 1]) * (separation_mm[k] - separation_mm[k - 1]);
    }
    area += 0.5 * (t0 + level) * (crossing - s0);
    let high = 0.9 * peak;
    let plateau: f64 = (1..end)
        .filter(|&k| traction_mpa[k] >= high && traction_mpa[k - 1] >= high)
        .map(|k| separation_mm[k] - separation_mm[k - 1])
        .sum();
    Some(TractionSeparation {
        peak_traction_mpa: peak,
        separation_at_peak_mm: separation_mm[peak_k],
        separation_at_failure_mm: crossing,
        fracture_energy_n_per_mm: area,
        plateau_fraction: plateau / crossing.max(f64::MIN_POSITIVE),
    })
}

/// Initial slope of a traction–separation curve (MPa/mm, = 10⁹ Pa/m): the
/// least-squares line (its intercept absorbs the start-up) through the points
/// before the peak whose traction is at most `fraction` of the peak.
pub fn initial_traction_slope(separation_mm: &[f64], traction_mpa: &[f64], fraction: f64) -> Option<f64> {
    let (peak_k, &peak) = traction_mpa.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let points: Vec<(f64, f64)> = separation_mm
        .iter()
        .zip(traction_mpa)
        .take(peak_k + 1)
        .take_while(|(_, &t)| t <= fraction * peak)
        .map(|(&s, &t)| (s, t))
        .collect();
    least_squares_slope(&points)
}
