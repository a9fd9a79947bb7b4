//! Data reduction: the properties a lab reads off a test's curve, one file
//! per kind of test. A virtual experiment and a lab curve of the same test go
//! through the same function here, so that a model and an experiment are
//! always compared on equal terms.
//!
//! * [`bulk`]: uniaxial tension (f_t, ε_p, E_s, initial modulus, energy);
//! * [`cbbm`]: DCB and ENF by the compliance-based beam method (G, R-curve, plateau);
//! * [`lap_joint`]: single-lap joints (peak load, stiffness, displacement at failure);
//! * [`traction_separation`]: bonded butt and shear specimens (G to 10 % of the peak, peak traction);
//! * [`lab`]: a lab test as its machine wrote it (load, displacement, specimen dimensions) through the above.

pub mod bulk;
pub mod cbbm;
pub mod lab;
pub mod lap_joint;
pub mod traction_separation;

/// The index and value of the largest finite value; `None` for none.
pub fn peak(values: &[f64]) -> Option<(usize, f64)> {
    values.iter().copied().enumerate().filter(|(_, v)| v.is_finite()).max_by(|a, b| a.1.total_cmp(&b.1))
}

/// y at the first point where x reaches `x0`, linearly interpolated.
pub fn interpolate_first_crossing(x: &[f64], y: &[f64], x0: f64) -> Option<f64> {
    if x.first().is_some_and(|&x_first| x_first >= x0 && x_first > 0.0) {
        return Some(y[0] * x0 / x[0]);
    }
    x.windows(2).zip(y.windows(2)).find(|(xw, _)| xw[0] < x0 && xw[1] >= x0).map(|(xw, yw)| {
        let t = (x0 - xw[0]) / (xw[1] - xw[0]);
        yw[0] + t * (yw[1] - yw[0])
    })
}

/// Slope of the least-squares line through `points`; `None` for fewer than three points.
pub fn least_squares_slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx).powi(2)));
    (sxx > 0.0).then(|| sxy / sxx)
}
