//! Where a model misses: per test and phase, the experiment's mean against
//! the model's, normalised by both scatters. A gap counts only when it is
//! larger than the scatter (by the factor `significance`).

use serde::Serialize;

use super::phases::{Phase, PhaseValues, PHASES};
use crate::experiments::Role;

/// Mean and sample standard deviation of the values that exist.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Stats {
    pub mean: f64,
    pub std_dev: f64,
    pub count: usize,
}

impl Stats {
    pub fn of(values: impl IntoIterator<Item = Option<f64>>) -> Option<Stats> {
        let v: Vec<f64> = values.into_iter().flatten().filter(|v| v.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = if v.len() > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
        Some(Stats { mean, std_dev: var.sqrt(), count: v.len() })
    }
}

/// No scatter is ever taken below this fraction of the value: two identical
/// numbers would otherwise make any difference infinitely significant.
pub const SCATTER_FLOOR: f64 = 0.01;

/// The combined scatter of a phase: experiment and model standard deviations in quadrature, floored.
pub fn scatter(experiment: &Stats, model: &Stats) -> f64 {
    let floor = SCATTER_FLOOR * experiment.mean.abs().max(model.mean.abs()).max(f64::MIN_POSITIVE);
    (experiment.std_dev.powi(2) + model.std_dev.powi(2)).sqrt().max(floor)
}

#[derive(Clone, Debug, Serialize)]
pub struct PhaseGap {
    pub test: String,
    pub phase: Phase,
    pub role: Role,
    pub unit: String,
    pub experiment: Option<Stats>,
    pub model: Option<Stats>,
    /// Experiment mean − model mean, in `unit`.
    pub gap: Option<f64>,
    /// The gap over the experiment's mean.
    pub relative_gap: Option<f64>,
    /// Combined scatter, in `unit`.
    pub scatter: Option<f64>,
    /// The gap in scatters.
    pub z: Option<f64>,
    /// Larger than `significance` scatters, or reached by one side only.
    pub significant: bool,
    /// Set when only one side reaches the phase (e.g. the model never softens
    /// to 80 % of its peak), or when a side's curves all end at their peak.
    pub note: Option<String>,
}

/// The gaps of one test, every phase.
pub fn phase_gaps(
    test: &str,
    role: Role,
    units: (&str, &str),
    experiment: &[PhaseValues],
    model: &[PhaseValues],
    significance: f64,
) -> Vec<PhaseGap> {
    PHASES
        .iter()
        .map(|&phase| {
            let e = Stats::of(experiment.iter().map(|p| p.get(phase)));
            let m = Stats::of(model.iter().map(|p| p.get(phase)));
            let shown = |side: &[PhaseValues]| side.iter().any(|p| p.observed(phase));
            let mut g = PhaseGap {
                test: test.into(),
                phase,
                role,
                unit: phase.unit(units.0, units.1),
                experiment: e,
                model: m,
                gap: None,
                relative_gap: None,
                scatter: None,
                z: None,
                significant: false,
                note: None,
            };
            match (e, m) {
                (Some(e), Some(m)) => {
                    let s = scatter(&e, &m);
                    let gap = e.mean - m.mean;
                    g.gap = Some(gap);
                    g.relative_gap = (e.mean != 0.0).then(|| gap / e.mean);
                    g.scatter = Some(s);
                    g.z = Some(gap / s);
                    g.significant = (gap / s).abs() > significance;
                }
                (Some(_), None) if shown(model) => {
                    g.significant = true;
                    g.note = Some("the experiment reaches this phase, the model does not".into());
                }
                (None, Some(_)) if shown(experiment) => {
                    g.significant = true;
                    g.note = Some("the model reaches this phase, the experiment does not".into());
                }
                (Some(_), None) => g.note = Some("not shown by the model: its curves end at their peak".into()),
                (None, Some(_)) => g.note = Some("not shown by the experiment: its curves end at their peak".into()),
                (None, None) => g.note = Some("reached by neither".into()),
            }
            g
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(v: f64) -> PhaseValues {
        PhaseValues { values: [Some(v); 6], past_peak: true, at_x: [0.0; 6], toe: 0.0 }
    }

    #[test]
    fn a_gap_counts_only_beyond_the_combined_scatter() {
        let experiment = [values(10.0), values(11.0), values(12.0)];
        let close = [values(10.9), values(11.1)];
        let far = [values(15.0), values(15.2)];
        let g = phase_gaps("ut", Role::Calibration, ("m", "N"), &experiment, &close, 2.0);
        assert!(g.iter().all(|g| !g.significant), "{g:?}");
        let g = phase_gaps("ut", Role::Calibration, ("m", "N"), &experiment, &far, 2.0);
        let z = g[0].z.unwrap();
        // sd 1.0 (experiment) and 0.141 (model): z = (11 − 15.1)/1.01.
        assert!((z + 4.1 / (1.0f64 + 0.02).sqrt()).abs() < 1e-9, "{z}");
        assert!(g.iter().all(|g| g.significant));
        assert_eq!(g[0].unit, "N/m");
    }

    #[test]
    fn a_phase_one_side_never_reaches_is_a_gap_with_a_note() {
        let mut model = values(1.0);
        model.values[Phase::PostPeakSoftening as usize] = None;
        let g = phase_gaps("enf", Role::HeldOut, ("m", "N"), &[values(1.0)], &[model], 2.0);
        let softening = &g[Phase::PostPeakSoftening as usize];
        assert!(softening.significant && softening.note.as_deref().unwrap().contains("model does not"));
        assert!(!g[Phase::PeakLoad as usize].significant);
        // Experiment curves that end at their peak (a tear outside the
        // extensometer) do not show the post-peak: that is no gap.
        let mut cut = values(1.0);
        cut.past_peak = false;
        cut.values[Phase::PostPeakSoftening as usize] = None;
        cut.values[Phase::EnergyToFailure as usize] = None;
        let g = phase_gaps("ut", Role::Calibration, ("-", "Pa"), &[cut.clone(), cut], &[values(1.0)], 2.0);
        for phase in [Phase::PostPeakSoftening, Phase::EnergyToFailure] {
            let gap = &g[phase as usize];
            assert!(!gap.significant && gap.note.as_deref().unwrap().contains("end at their peak"), "{gap:?}");
        }
    }
}
