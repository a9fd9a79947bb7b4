//! Single-lap joints: what a lab reads off the load–displacement curve of a
//! lap shear test (ASTM D1002, EN 1465): the peak load, the joint's
//! stiffness and the displacement at which it failed.

use serde::Serialize;

use super::{least_squares_slope, peak};

/// Share of the peak load between which, before the peak, the curve is taken
/// as linear for the stiffness: above seating, below the adhesive's yield.
pub const STIFFNESS_WINDOW: (f64, f64) = (0.05, 0.4);

/// After the peak, the joint has failed once its load falls below this share of the peak.
pub const FAILURE_LOAD_FRACTION: f64 = 0.1;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LapJoint {
    /// In the unit of the load given (N, or N/mm per width).
    pub peak_load: f64,
    pub displacement_at_peak_mm: f64,
    /// Load per displacement over [`STIFFNESS_WINDOW`] (load unit per mm).
    pub stiffness_per_mm: Option<f64>,
    /// Where the load first falls below [`FAILURE_LOAD_FRACTION`] of the peak after it;
    /// `None` if the recording stops before.
    pub displacement_at_failure_mm: Option<f64>,
    /// ∫ load d(displacement) up to failure, or to the end (load unit × mm).
    pub energy_to_failure: f64,
}

pub fn lap_joint(displacement_mm: &[f64], load: &[f64]) -> Option<LapJoint> {
    let (peak_k, peak) = peak(load)?;
    if !(peak > 0.0) {
        return None;
    }
    let window: Vec<(f64, f64)> = (0..=peak_k)
        .filter(|&k| load[k] >= STIFFNESS_WINDOW.0 * peak && load[k] <= STIFFNESS_WINDOW.1 * peak)
        .map(|k| (displacement_mm[k], load[k]))
        .collect();
    let level = FAILURE_LOAD_FRACTION * peak;
    let failure_k = (peak_k..load.len()).find(|&k| load[k] < level);
    let failure = failure_k.map(|k| {
        let (d0, d1, l0, l1) = (displacement_mm[k - 1], displacement_mm[k], load[k - 1], load[k]);
        if l0 != l1 {
            d0 + (l0 - level) / (l0 - l1) * (d1 - d0)
        } else {
            d1
        }
    });
    let end = failure_k.map_or(load.len(), |k| k + 1);
    let energy = (1..end).map(|k| 0.5 * (load[k] + load[k - 1]) * (displacement_mm[k] - displacement_mm[k - 1])).sum();
    Some(LapJoint {
        peak_load: peak,
        displacement_at_peak_mm: displacement_mm[peak_k],
        stiffness_per_mm: least_squares_slope(&window).filter(|s| *s > 0.0),
        displacement_at_failure_mm: failure,
        energy_to_failure: energy,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_bilinear_joint() {
        // 2 kN/mm to a 1 kN peak at 0.5 mm, then down to nothing at 1.5 mm.
        let d: Vec<f64> = (0..=150).map(|k| k as f64 * 0.01).collect();
        let load: Vec<f64> =
            d.iter().map(|&x| if x <= 0.5 { 2000.0 * x } else { (1000.0 * (1.5 - x)).max(0.0) }).collect();
        let j = lap_joint(&d, &load).unwrap();
        assert!((j.peak_load - 1000.0).abs() < 1e-9);
        assert!((j.displacement_at_peak_mm - 0.5).abs() < 1e-12);
        assert!((j.stiffness_per_mm.unwrap() - 2000.0).abs() < 1e-6);
        // 10 % of the peak is reached at 1.4 mm.
        assert!((j.displacement_at_failure_mm.unwrap() - 1.4).abs() < 1e-9);
        // Area of the triangle up to 1.4 mm: 250 + (1000 + 100)/2·0.9.
        assert!((j.energy_to_failure - (250.0 + 495.0)).abs() < 1e-6, "{}", j.energy_to_failure);
        // Recorded only to 1 mm: no failure yet.
        assert!(lap_joint(&d[..=100], &load[..=100]).unwrap().displacement_at_failure_mm.is_none());
    }
}
