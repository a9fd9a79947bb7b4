//! Synthetic twins: "experiments" made by the model itself with effects
//! switched on, each specimen on its own packing, with measurement noise, in
//! the experiment folder format, so that a diagnosis can be checked against
//! a truth it is not shown.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::experiments::{Quantity, MONOTONIC_TOLERANCE};

/// Points a twin's specimen curve is resampled to (a lab file's resolution).
pub const TWIN_POINTS: usize = 250;

/// The packing seed of specimen `k` of a twin made with `seed`: far from the
/// small seeds (1, 2, 3, ...) a diagnosis runs its model on.
pub fn specimen_seed(seed: u64, k: usize) -> u64 {
    1_000_003 * seed + 7919 * (k as u64 + 1)
}

/// What each virtual test's twin curve measures, and its CSV headers.
pub fn quantities(test: &str) -> (Quantity, Quantity, &'static str, &'static str) {
    match test {
        "ut" => (Quantity::Strain, Quantity::Stress, "strain", "stress_mpa"),
        "normal" | "shear" | "interlaminar" => {
            (Quantity::Displacement, Quantity::Stress, "separation_mm", "traction_mpa")
        }
        "dcb" => (Quantity::Displacement, Quantity::LoadPerWidth, "opening_mm", "load_n_per_mm"),
        "enf" => (Quantity::Displacement, Quantity::LoadPerWidth, "deflection_mm", "load_n_per_mm"),
        _ => (Quantity::Displacement, Quantity::LoadPerWidth, "displacement_mm", "load_n_per_mm"),
    }
}

/// SI value → the unit of the twin's CSV header.
pub fn to_header_unit(q: Quantity, v: f64) -> f64 {
    match q {
        Quantity::Strain | Quantity::Load => v,
        Quantity::Displacement => v * 1e3,
        Quantity::Stress => v * 1e-6,
        Quantity::LoadPerWidth => v * 1e-3,
    }
}

/// How many points of the abscissa `x` come before it first goes back by
/// more than the experiment format allows a monotonic test
/// ([`MONOTONIC_TOLERANCE`] of the range so far, never more than it allows
/// the whole curve). A lab's extensometer record ends there: the gauge
/// unloads when the specimen starts to tear outside it.
pub fn monotonic_len(x: &[f64]) -> usize {
    let (mut lowest, mut reached) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, &v) in x.iter().enumerate() {
        if v < reached - MONOTONIC_TOLERANCE * (reached - lowest) {
            return k;
        }
        lowest = lowest.min(v);
        reached = reached.max(v);
    }
    x.len()
}

/// The curve up to [`monotonic_len`], resampled to `TWIN_POINTS` evenly
/// spaced samples of the run (every engine sample is a time step apart),
/// with Gaussian noise of standard deviation `noise` × the peak ordinate
/// added to the ordinate.
pub fn noisy_specimen(x: &[f64], y: &[f64], noise: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let n = monotonic_len(x).min(y.len());
    if n == 0 {
        return (vec![], vec![]);
    }
    let picks: Vec<usize> = (0..TWIN_POINTS.min(n)).map(|k| k * (n - 1) / (TWIN_POINTS.min(n) - 1).max(1)).collect();
    let peak = y.iter().cloned().fold(0.0, f64::max);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, (noise * peak).max(0.0)).expect("finite noise");
    let xs = picks.iter().map(|&i| x[i]).collect();
    let ys = picks.iter().map(|&i| y[i] + if noise > 0.0 { normal.sample(&mut rng) } else { 0.0 }).collect();
    (xs, ys)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_specimen_is_resampled_with_noise_of_the_asked_size_and_is_reproducible() {
        let x: Vec<f64> = (0..5000).map(|i| i as f64).collect();
        let y: Vec<f64> = vec![10.0; 5000];
        let (xs, ys) = noisy_specimen(&x, &y, 0.02, 7);
        assert_eq!(xs.len(), TWIN_POINTS);
        assert_eq!((xs[0], *xs.last().unwrap()), (0.0, 4999.0));
        let mean = ys.iter().sum::<f64>() / ys.len() as f64;
        let sd = (ys.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / ys.len() as f64).sqrt();
        assert!((sd - 0.2).abs() < 0.04 && (mean - 10.0).abs() < 0.05, "{mean} {sd}");
        assert_eq!(noisy_specimen(&x, &y, 0.02, 7), (xs, ys));
        assert_ne!(specimen_seed(1, 0), specimen_seed(1, 1));
    }

    #[test]
    fn a_gauge_that_steps_back_ends_the_specimen_there_and_jitter_does_not() {
        // Rises to 1, steps back by 0.5 % of the range at point 601, then goes on to 2.
        let mut x: Vec<f64> = (0..=600).map(|i| i as f64 / 600.0).collect();
        x.extend((0..400).map(|i| 0.995 + i as f64 / 400.0));
        assert_eq!(monotonic_len(&x), 601);
        let (xs, _) = noisy_specimen(&x, &vec![1.0; x.len()], 0.0, 1);
        assert_eq!(*xs.last().unwrap(), 1.0);
        // Back by 0.04 % of the range so far: extensometer jitter, kept.
        let jitter: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3 - if i == 500 { 1.2e-3 } else { 0.0 }).collect();
        assert_eq!(monotonic_len(&jitter), 1000);
    }
}
