//! Sensitivity measures against functions whose indices are known in closed form.

use std::f64::consts::PI;

use gepdem::sensitivity::{one_at_a_time, sobol};

/// Ishigami & Homma (1990), a = 7, b = 0.1, inputs uniform on [−π, π]:
/// S = (0.3139, 0.4424, 0), S_T = (0.5576, 0.4424, 0.2437).
#[test]
fn sobol_indices_of_the_ishigami_function_match_the_analytic_values() {
    let f = |x: &[f64]| x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin();
    let s = sobol(&f, &[(-PI, PI); 3], 1 << 16, 3);
    let (first, total) = ([0.3139, 0.4424, 0.0], [0.5576, 0.4424, 0.2437]);
    for i in 0..3 {
        assert!((s.first[i] - first[i]).abs() < 0.02, "S{i} = {} (want {})", s.first[i], first[i]);
        assert!((s.total[i] - total[i]).abs() < 0.02, "ST{i} = {} (want {})", s.total[i], total[i]);
    }
    assert_eq!(s.non_finite, 0);
}

#[test]
fn an_additive_model_has_first_order_equal_to_total_and_oat_ranges_equal_to_slope_times_range() {
    // y = 3a + b: variances 9·(1/12)·4 and 1·(1/12)·36 over a∈[0,2], b∈[0,6].
    let f = |x: &[f64]| 3.0 * x[0] + x[1];
    let s = sobol(&f, &[(0.0, 2.0), (0.0, 6.0)], 1 << 15, 1);
    let (va, vb) = (9.0 * 4.0 / 12.0, 36.0 / 12.0);
    for (i, want) in [va / (va + vb), vb / (va + vb)].into_iter().enumerate() {
        assert!((s.first[i] - want).abs() < 0.02 && (s.total[i] - want).abs() < 0.02, "{s:?}");
    }
    let sweeps = one_at_a_time(&f, &[1.0, 3.0], &[(0.0, 2.0), (0.0, 6.0)], 11);
    assert!((sweeps[0].contribution - 6.0).abs() < 1e-12);
    assert!((sweeps[1].contribution - 6.0).abs() < 1e-12);
    assert_eq!(sweeps[0].points.len(), 11);
    assert_eq!(sweeps[0].points[5], (1.0, 6.0));
}
