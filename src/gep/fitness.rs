//! Error measures and linear scaling. Fitness is the RMSE (optionally after
//! linear scaling, Keijzer 2003); R² is reported beside it. A prediction with
//! any non-finite value is a failed individual, never a number.

/// y ≈ intercept + slope·f: the least-squares line through (f, y).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scaling {
    pub intercept: f64,
    pub slope: f64,
}

impl Scaling {
    pub const IDENTITY: Scaling = Scaling { intercept: 0.0, slope: 1.0 };

    /// The best line, or `None` where f is constant or not finite (no slope to fit).
    pub fn fit(f: &[f64], y: &[f64]) -> Option<Scaling> {
        let n = f.len() as f64;
        let (mf, my) = (f.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let (mut sfy, mut sff) = (0.0, 0.0);
        for (&a, &b) in f.iter().zip(y) {
            sfy += (a - mf) * (b - my);
            sff += (a - mf) * (a - mf);
        }
        let spread = f.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
        if !(sff.is_finite() && sfy.is_finite()) || sff <= (1e-12 * spread).powi(2) * n {
            return None;
        }
        let slope = sfy / sff;
        Some(Scaling { intercept: my - slope * mf, slope })
    }

    pub fn apply(&self, f: f64) -> f64 {
        self.intercept + self.slope * f
    }
}

/// Root-mean-square error of `scaling(f)` against y; `None` if any value is not finite.
pub fn rmse(f: &[f64], y: &[f64], scaling: Scaling) -> Option<f64> {
    let mut sum = 0.0;
    for (&a, &b) in f.iter().zip(y) {
        let e = scaling.apply(a) - b;
        sum += e * e;
    }
    let value = (sum / y.len() as f64).sqrt();
    value.is_finite().then_some(value)
}

/// Coefficient of determination of predictions `p` against `y`.
pub fn r_squared(p: &[f64], y: &[f64]) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let ss_tot: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let ss_res: f64 = p.iter().zip(y).map(|(a, b)| (a - b).powi(2)).sum();
    if ss_tot == 0.0 {
        return if ss_res == 0.0 { 1.0 } else { f64::NEG_INFINITY };
    }
    1.0 - ss_res / ss_tot
}

pub fn standard_deviation(y: &[f64]) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64).sqrt()
}
