//! The phases of a load–displacement (or stress–strain) curve, each reduced
//! to one number so that a model and an experiment can be compared phase by
//! phase. Curves are aligned first: the toe (slack, seating) is removed by
//! extending the initial linear part to zero load, as ASTM D638 does, but
//! never past the point where the curve first carries 2 % of its peak: a
//! specimen that is soft at first because its adhesive squeezes (the ENF
//! under its load nose) carries load there, and that softness is physics,
//! not slack.

use serde::Serialize;

/// The curve phases the diagnosis measures a gap in, in the order they occur.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Secant slope from the aligned origin to 40 % of the peak (ordinate unit per abscissa unit).
    InitialStiffness,
    /// 1 − secant stiffness at the peak / initial stiffness (–): 0 is linear to the peak.
    PrePeakNonlinearity,
    PeakLoad,
    DisplacementAtPeak,
    /// Abscissa travelled from the peak until the load has fallen to 80 % of it.
    PostPeakSoftening,
    /// Area under the curve up to failure (load below a fifth of the peak) or the curve's end.
    EnergyToFailure,
}

pub const PHASES: [Phase; 6] = [
    Phase::InitialStiffness,
    Phase::PrePeakNonlinearity,
    Phase::PeakLoad,
    Phase::DisplacementAtPeak,
    Phase::PostPeakSoftening,
    Phase::EnergyToFailure,
];

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::InitialStiffness => "initial_stiffness",
            Phase::PrePeakNonlinearity => "pre_peak_nonlinearity",
            Phase::PeakLoad => "peak_load",
            Phase::DisplacementAtPeak => "displacement_at_peak",
            Phase::PostPeakSoftening => "post_peak_softening",
            Phase::EnergyToFailure => "energy_to_failure",
        }
    }

    /// Words for a verdict: "post-peak softening".
    pub fn words(self) -> &'static str {
        match self {
            Phase::InitialStiffness => "initial stiffness",
            Phase::PrePeakNonlinearity => "pre-peak nonlinearity",
            Phase::PeakLoad => "peak load",
            Phase::DisplacementAtPeak => "displacement at peak",
            Phase::PostPeakSoftening => "post-peak softening",
            Phase::EnergyToFailure => "energy to failure",
        }
    }

    /// The unit of the phase's number, from the curve's abscissa and ordinate units.
    pub fn unit(self, x_unit: &str, y_unit: &str) -> String {
        match self {
            Phase::InitialStiffness => format!("{y_unit}/{x_unit}"),
            Phase::PrePeakNonlinearity => "-".into(),
            Phase::PeakLoad => y_unit.into(),
            Phase::DisplacementAtPeak | Phase::PostPeakSoftening => x_unit.into(),
            Phase::EnergyToFailure => format!("{y_unit}*{x_unit}"),
        }
    }
}

/// Points of the rising branch the toe line is fitted through, as fractions
/// of the peak; the initial stiffness is the secant to the upper one.
const LINEAR_WINDOW: (f64, f64) = (0.1, 0.4);
/// Load below which the start of a curve counts as slack.
const TOE_LOAD_FRACTION: f64 = 0.02;
/// The post-peak softening ends where the load has fallen to this fraction of
/// the peak: early enough that a test stopped soon after its peak reaches it.
const SOFTENING_END: f64 = 0.8;
/// Failure, for the energy: the load has fallen below this fraction of the peak.
const FAILURE_FRACTION: f64 = 0.2;
/// A curve has gone past its peak once its load falls this far below it: a
/// plateau that ends within its noise (an extensometer crawling on while the
/// specimen tears outside its gauge) has not.
const PAST_PEAK_DROP: f64 = 0.05;
/// Points of the centred moving average that takes measurement noise off a curve.
const SMOOTHING_POINTS: usize = 5;

/// The phases read after the peak: a curve that ends at its peak does not show them.
const AFTER_PEAK: [Phase; 2] = [Phase::PostPeakSoftening, Phase::EnergyToFailure];

/// One curve's phases; `None` where the curve does not reach the phase
/// (e.g. no softening to 80 % of the peak before it ends) or does not show it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhaseValues {
    pub values: [Option<f64>; 6],
    /// Whether the curve goes on past its peak (its load falls more than
    /// `PAST_PEAK_DROP` below it). One that ends there says
    /// nothing of what follows: an extensometer stops at the peak when the
    /// specimen tears outside its gauge (ASTM D638 calls such a break
    /// invalid), and a test stopped while the load still rises has no
    /// softening to show. Its post-peak phases are unobserved, not unreached.
    #[serde(skip)]
    pub past_peak: bool,
    /// Abscissa where each phase is read on the aligned curve, for locating a gap.
    #[serde(skip)]
    pub at_x: [f64; 6],
    /// The toe removed from the abscissa.
    pub toe: f64,
}

impl PhaseValues {
    pub fn get(&self, phase: Phase) -> Option<f64> {
        self.values[phase as usize]
    }

    /// Whether the curve covers the phase, reached or not.
    pub fn observed(&self, phase: Phase) -> bool {
        self.past_peak || !AFTER_PEAK.contains(&phase)
    }
}

/// Centred moving average over `SMOOTHING_POINTS`.
pub fn smooth(y: &[f64]) -> Vec<f64> {
    let h = SMOOTHING_POINTS / 2;
    (0..y.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(h), (i + h + 1).min(y.len()));
            y[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

/// The phases of the curve (x, y), after smoothing and toe removal; `None`
/// if it has no rising branch to measure.
pub fn measure(x: &[f64], y: &[f64]) -> Option<PhaseValues> {
    if x.len() < 3 || x.len() != y.len() {
        return None;
    }
    let y = smooth(y);
    let (peak_index, peak) =
        y.iter().copied().enumerate().fold((0, f64::NEG_INFINITY), |a, (i, v)| if v > a.1 { (i, v) } else { a });
    if !(peak > 0.0) {
        return None;
    }
    let window: Vec<(f64, f64)> = (0..=peak_index)
        .filter(|&i| y[i] >= LINEAR_WINDOW.0 * peak && y[i] <= LINEAR_WINDOW.1 * peak)
        .map(|i| (x[i], y[i]))
        .collect();
    let window = if window.len() >= 3 {
        window
    } else {
        (0..=peak_index).filter(|&i| y[i] <= LINEAR_WINDOW.1 * peak).map(|i| (x[i], y[i])).collect()
    };
    let (line_slope, intercept) = line_fit(&window)?;
    if !(line_slope > 0.0) {
        return None;
    }
    let first_load = (0..=peak_index).find(|&i| y[i] >= TOE_LOAD_FRACTION * peak).map_or(x[0], |i| x[i]);
    let toe = (-intercept / line_slope).min(first_load);
    let at_peak = x[peak_index] - toe;
    let linear_end = (0..=peak_index).find(|&i| y[i] >= LINEAR_WINDOW.1 * peak).unwrap_or(peak_index);
    let slope = if x[linear_end] > toe { y[linear_end] / (x[linear_end] - toe) } else { line_slope };
    let after = peak_index..x.len();
    let drop_to = |fraction: f64| {
        after.clone().find(|&i| y[i] <= fraction * peak).map(|i| {
            let (x0, x1, y0, y1) = (x[i - 1], x[i], y[i - 1], y[i]);
            let target = fraction * peak;
            if y0 > y1 {
                x0 + (x1 - x0) * (y0 - target) / (y0 - y1)
            } else {
                x1
            }
        })
    };
    let softening_end = drop_to(SOFTENING_END);
    let failure = drop_to(FAILURE_FRACTION).unwrap_or(*x.last().expect("non-empty"));
    let energy = area(x, &y, toe, failure);
    let past_peak = y[peak_index..].iter().any(|&v| v < (1.0 - PAST_PEAK_DROP) * peak);
    let nonlinearity = if at_peak > 0.0 { 1.0 - peak / (slope * at_peak) } else { 0.0 };
    let values = [
        Some(slope),
        Some(nonlinearity),
        Some(peak),
        Some(at_peak),
        softening_end.map(|e| e - x[peak_index]).filter(|_| past_peak),
        Some(energy).filter(|_| past_peak),
    ];
    let at_x = [
        x[linear_end],
        0.5 * (x[linear_end] + x[peak_index]),
        x[peak_index],
        x[peak_index],
        softening_end.unwrap_or(failure),
        failure,
    ];
    Some(PhaseValues { values, past_peak, at_x: at_x.map(|v| v - toe), toe })
}

/// Least-squares line through `points`: (slope, intercept).
fn line_fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (mx, my) = points.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// Trapezoidal area under y(x) for x from `from` to `to`, load below zero counted as zero.
fn area(x: &[f64], y: &[f64], from: f64, to: f64) -> f64 {
    x.windows(2)
        .zip(y.windows(2))
        .map(|(xs, ys)| {
            let (a, b) = (xs[0].max(from), xs[1].min(to));
            if b <= a || xs[1] <= xs[0] {
                return 0.0;
            }
            let at = |v: f64| ys[0] + (ys[1] - ys[0]) * (v - xs[0]) / (xs[1] - xs[0]);
            0.5 * (at(a).max(0.0) + at(b).max(0.0)) * (b - a)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bilinear curve with a toe of `toe`: slope k to the peak P at δ_p, then a linear fall to 0 at δ_f.
    fn bilinear(toe: f64, k: f64, peak: f64, fall_to: f64) -> (Vec<f64>, Vec<f64>) {
        let dp = peak / k;
        let x: Vec<f64> = (0..=2000).map(|i| fall_to * 1.2 * i as f64 / 2000.0).collect();
        let y = x
            .iter()
            .map(|&u| {
                let v = u - toe;
                if v <= 0.0 {
                    0.0
                } else if v <= dp {
                    k * v
                } else {
                    (peak * (fall_to - v) / (fall_to - dp)).max(0.0)
                }
            })
            .collect();
        (x, y)
    }

    #[test]
    fn a_bilinear_curve_gives_its_own_slope_peak_toe_softening_and_area() {
        let (k, peak, fall_to, toe) = (2000.0, 10.0, 0.02, 0.001);
        let (x, y) = bilinear(toe, k, peak, fall_to);
        let p = measure(&x, &y).unwrap();
        let dp = peak / k;
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs();
        assert!(close(p.get(Phase::InitialStiffness).unwrap(), k, 1e-3), "{p:?}");
        assert!((p.toe - toe).abs() < 1e-5, "{p:?}");
        // A soft start that carries load is not a toe: only the slack part goes.
        // Half the slope for the first 3 mm-equivalent, then the full slope: it carries load from the start.
        let x: Vec<f64> = (0..=2000).map(|i| 0.03 * i as f64 / 2000.0).collect();
        let squeezed: Vec<f64> = x
            .iter()
            .map(|&u| {
                if u < 0.012 {
                    (0.5 * k * u).max(k * u - 0.0015 * k).min(peak)
                } else {
                    (peak * (0.03 - u) / 0.018).max(0.0)
                }
            })
            .collect();
        let s = measure(&x, &squeezed).unwrap();
        assert!(s.toe <= 2e-4, "{s:?}");
        assert!(s.get(Phase::InitialStiffness).unwrap() < 0.9 * k, "{s:?}");
        assert!(close(p.get(Phase::PeakLoad).unwrap(), peak, 0.01), "{p:?}");
        assert!(close(p.get(Phase::DisplacementAtPeak).unwrap(), dp, 0.03), "{p:?}");
        assert!(p.get(Phase::PrePeakNonlinearity).unwrap().abs() < 0.02, "{p:?}");
        // 80 % of the peak is reached a fifth of the way down the falling branch.
        assert!(close(p.get(Phase::PostPeakSoftening).unwrap(), 0.2 * (fall_to - dp), 0.02), "{p:?}");
        // Area to a fifth of the peak: the whole triangle less the last small one.
        let tail = 0.5 * 0.2 * peak * 0.2 * (fall_to - dp);
        assert!(close(p.get(Phase::EnergyToFailure).unwrap(), 0.5 * peak * fall_to - tail, 0.02), "{p:?}");
    }

    #[test]
    fn a_curve_that_never_softens_has_no_softening_phase_and_a_rounded_one_is_nonlinear() {
        let x: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = x.iter().map(|&u| 1.0 - (-u).exp()).collect();
        let p = measure(&x, &y).unwrap();
        assert_eq!(p.get(Phase::PostPeakSoftening), None);
        assert!(p.get(Phase::PrePeakNonlinearity).unwrap() > 0.3, "{p:?}");
        // Still rising at its end: what follows the peak is not observed.
        assert!(!p.observed(Phase::PostPeakSoftening) && !p.observed(Phase::EnergyToFailure));
        assert!(p.observed(Phase::PeakLoad) && p.get(Phase::EnergyToFailure).is_none());
        // A curve that falls a little and stops observed its post-peak, and never softened to 80 %.
        let mut y = y;
        let top = *y.last().unwrap();
        y.extend((1..=20).map(|i| top * (1.0 - 0.005 * i as f64)));
        let x: Vec<f64> = (0..y.len()).map(|i| i as f64 * 0.01).collect();
        let q = measure(&x, &y).unwrap();
        assert!(q.observed(Phase::PostPeakSoftening) && q.get(Phase::PostPeakSoftening).is_none(), "{q:?}");
        assert!(q.get(Phase::EnergyToFailure).is_some());
        // A plateau that ends within 2 % of its peak, with noise on it, has not gone past it.
        let mut plateau = y[..200].to_vec();
        plateau.extend((0..40).map(|i| top * (1.0 - 0.01 * (i % 3) as f64)));
        let x: Vec<f64> = (0..plateau.len()).map(|i| i as f64 * 0.01).collect();
        let r = measure(&x, &plateau).unwrap();
        assert!(!r.observed(Phase::EnergyToFailure) && r.get(Phase::EnergyToFailure).is_none(), "{r:?}");
        assert!(measure(&x, &vec![0.0; 200]).is_none());
    }
}
