//! Latin-hypercube designs over a box of parameter ranges.

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` points in the unit hypercube of dimension `dim`, one per stratum on
/// every axis. Of `candidates` random designs, the one with the largest
/// smallest pairwise distance is kept (maximin).
pub fn latin_hypercube(n: usize, dim: usize, candidates: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(f64, Vec<Vec<f64>>)> = None;
    for _ in 0..candidates.max(1) {
        let mut design = vec![vec![0.0; dim]; n];
        for d in 0..dim {
            let mut strata: Vec<usize> = (0..n).collect();
            strata.shuffle(&mut rng);
            for (point, stratum) in design.iter_mut().zip(strata) {
                point[d] = (stratum as f64 + rng.random_range(0.0..1.0)) / n as f64;
            }
        }
        let score = min_distance(&design);
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, design));
        }
    }
    best.map(|(_, d)| d).unwrap_or_default()
}

fn min_distance(design: &[Vec<f64>]) -> f64 {
    let mut min = f64::INFINITY;
    for (a, p) in design.iter().enumerate() {
        for q in &design[a + 1..] {
            let d: f64 = p.iter().zip(q).map(|(x, y)| (x - y).powi(2)).sum();
            min = min.min(d);
        }
    }
    min.sqrt()
}

/// Maps unit-cube coordinates onto `[lo, hi]` ranges.
pub fn scale(unit: &[f64], ranges: &[(f64, f64)]) -> Vec<f64> {
    unit.iter().zip(ranges).map(|(u, (lo, hi))| lo + u * (hi - lo)).collect()
}
