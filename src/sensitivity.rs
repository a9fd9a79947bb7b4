//! Sensitivity of a model to its inputs: one-at-a-time sweeps about a base
//! point (the paper's Fig. 8) and Sobol first-order and total indices
//! (Saltelli 2010 for S_i, Jansen 1999 for S_Ti) over uniform input ranges.
//! Pure functions of a model `f(x)`; the CLI supplies the SR models.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct Sweep {
    /// (input value, model value) along the input's range, the others at the base point.
    pub points: Vec<(f64, f64)>,
    /// max − min of the model along the sweep: the input's contribution range.
    pub contribution: f64,
}

/// One-at-a-time sweeps of every input over its range with `points` values each.
pub fn one_at_a_time(f: &dyn Fn(&[f64]) -> f64, base: &[f64], ranges: &[(f64, f64)], points: usize) -> Vec<Sweep> {
    (0..base.len())
        .map(|i| {
            let (lo, hi) = ranges[i];
            let pts: Vec<(f64, f64)> = (0..points)
                .map(|k| {
                    let v = lo + (hi - lo) * k as f64 / (points.max(2) - 1) as f64;
                    let mut x = base.to_vec();
                    x[i] = v;
                    (v, f(&x))
                })
                .collect();
            let finite = pts.iter().map(|p| p.1).filter(|v| v.is_finite());
            let (a, b) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
            Sweep { points: pts, contribution: if b >= a { b - a } else { f64::NAN } }
        })
        .collect()
}

#[derive(Clone, Debug, Serialize)]
pub struct SobolIndices {
    pub first: Vec<f64>,
    pub total: Vec<f64>,
    /// Samples of the model that were not finite and were left out.
    pub non_finite: usize,
}

/// Sobol indices from `n` base samples (n·(d + 2) model evaluations).
pub fn sobol(f: &dyn Fn(&[f64]) -> f64, ranges: &[(f64, f64)], n: usize, seed: u64) -> SobolIndices {
    let d = ranges.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let draw =
        |rng: &mut ChaCha8Rng| -> Vec<f64> { ranges.iter().map(|&(lo, hi)| rng.random_range(lo..=hi)).collect() };
    let a: Vec<Vec<f64>> = (0..n).map(|_| draw(&mut rng)).collect();
    let b: Vec<Vec<f64>> = (0..n).map(|_| draw(&mut rng)).collect();
    let fa: Vec<f64> = a.iter().map(|x| f(x)).collect();
    let fb: Vec<f64> = b.iter().map(|x| f(x)).collect();
    // f(A with column i from B), for every i.
    let fab: Vec<Vec<f64>> = (0..d)
        .map(|i| {
            a.iter()
                .zip(&b)
                .map(|(xa, xb)| {
                    let mut x = xa.clone();
                    x[i] = xb[i];
                    f(&x)
                })
                .collect()
        })
        .collect();
    let usable: Vec<usize> =
        (0..n).filter(|&j| fa[j].is_finite() && fb[j].is_finite() && fab.iter().all(|c| c[j].is_finite())).collect();
    let m = usable.len().max(1) as f64;
    let all: Vec<f64> = usable.iter().flat_map(|&j| [fa[j], fb[j]]).collect();
    let mean = all.iter().sum::<f64>() / all.len().max(1) as f64;
    let variance = all.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / all.len().max(1) as f64;
    let (first, total) = (0..d)
        .map(|i| {
            let s1 = usable.iter().map(|&j| fb[j] * (fab[i][j] - fa[j])).sum::<f64>() / m / variance;
            let st = usable.iter().map(|&j| (fa[j] - fab[i][j]).powi(2)).sum::<f64>() / (2.0 * m) / variance;
            if variance > 0.0 {
                (s1, st)
            } else {
                (0.0, 0.0)
            }
        })
        .unzip();
    SobolIndices { first, total, non_finite: n - usable.len() }
}
