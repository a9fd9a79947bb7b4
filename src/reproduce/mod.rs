//! `gepdem reproduce`: the paper's calibration end to end, as stages of
//! gepdem commands (plan), run and resumed in an output folder (runner), and
//! summed up in one self-contained HTML report (report).

pub mod plan;
pub mod report;
pub mod runner;

use crate::experiments::{Experiments, Quantity};
use crate::reduction::traction_separation::FRACTURE_THRESHOLD;
use plan::UserTargets;

/// A curve that stops below this share of its peak was recorded to failure.
const END_OF_FAILURE: f64 = 0.25;

/// G (N/mm): the area until the traction falls below 10 % of the peak, or,
/// for a curve whose recording stopped between 10 % and 25 % of the peak
/// (a test machine's stop criterion, noise about the threshold), to its end.
fn fracture_energy(separation_mm: &[f64], traction_mpa: &[f64]) -> Option<f64> {
    if let Some(law) =
        crate::reduction::traction_separation::traction_separation(separation_mm, traction_mpa, FRACTURE_THRESHOLD)
    {
        return Some(law.fracture_energy_n_per_mm);
    }
    let peak = traction_mpa.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let last = *traction_mpa.last()?;
    (peak > 0.0 && last < END_OF_FAILURE * peak).then(|| {
        separation_mm.windows(2).zip(traction_mpa.windows(2)).map(|(s, t)| 0.5 * (t[0] + t[1]) * (s[1] - s[0])).sum()
    })
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The calibration targets a user's experiments give: bulk properties from
/// the mean of the UT specimens' properties, fracture energies from the
/// `normal` and `shear` traction–separation curves. Only calibration-role
/// tests count: a held-out test must stay out of every fit. Tests of other
/// types and roles only take part in the gap diagnosis.
pub fn targets_from(experiments: &Experiments) -> Result<UserTargets, String> {
    let mut targets = UserTargets::default();
    for t in experiments.with_role(crate::experiments::Role::Calibration) {
        let context =
            |what: &str| format!("{}: test `{}` (`{}`): {what}", experiments.dir.display(), t.name, t.entry.test);
        match t.entry.test.as_str() {
            "ut" if targets.bulk.is_none() => {
                // The lab reduction: a specimen that had not failed measures E_s but not f_t or ε_p.
                let reduced = crate::reduction::lab::reduce(t).map_err(|e| context(&e.message))?;
                let mut bulk = Vec::new();
                for key in plan::BULK_PROPERTIES {
                    let values: Vec<f64> =
                        reduced.specimens.iter().filter_map(|s| s.properties.get(key).copied().flatten()).collect();
                    if !values.is_empty() {
                        bulk.push((key.to_string(), mean(&values)));
                    }
                }
                if bulk.is_empty() {
                    return Err(context(
                        "no specimen gives f_t, ε_p or E_s (none failed, and none reaches a strain of 0.1 before its \
                         highest stress)",
                    ));
                }
                targets.bulk = Some(bulk);
            }
            "normal" | "shear" => {
                let key =
                    if t.entry.test == "normal" { plan::FRACTURE_PROPERTIES[0] } else { plan::FRACTURE_PROPERTIES[1] };
                if targets.fracture.iter().any(|(k, _)| k == key) {
                    continue;
                }
                let mut energies = Vec::new();
                for c in &t.curves {
                    if c.x_quantity != Quantity::Displacement || c.y_quantity != Quantity::Stress {
                        return Err(context(&format!(
                            "{} plots {} against {}; fracture energies need traction against separation",
                            c.file.display(),
                            c.y_column,
                            c.x_column
                        )));
                    }
                    let separation_mm: Vec<f64> = c.x.iter().map(|x| x * 1e3).collect();
                    let traction_mpa: Vec<f64> = c.y.iter().map(|y| y * 1e-6).collect();
                    energies.push(fracture_energy(&separation_mm, &traction_mpa).ok_or_else(|| {
                        context(&format!(
                            "{} ends above {} % of its peak traction, before the layer failed, so its fracture \
                             energy is unknown",
                            c.file.display(),
                            100.0 * END_OF_FAILURE
                        ))
                    })?);
                }
                targets.fracture.push((key.to_string(), mean(&energies)));
            }
            _ => {}
        }
    }
    // Mode I first: it is the one kept when both are out of reach.
    targets.fracture.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(targets)
}

/// The nominal strain rate (1/s) the model is calibrated at: that of the
/// calibration UT the bulk targets come from (else the first calibration
/// test), in the base model with that test's rate and geometry. Recorded in
/// the calibrated model (`material.calibration_rate_per_s`), it is what
/// rate effects scale from when the other tests are diagnosed.
pub fn calibration_strain_rate(
    experiments: &Experiments,
    base: &crate::config::Parameters,
) -> Result<Option<f64>, String> {
    let calibration: Vec<_> = experiments.with_role(crate::experiments::Role::Calibration).collect();
    let Some(t) = calibration.iter().find(|t| t.entry.test == "ut").or(calibration.first()) else {
        return Ok(None);
    };
    let parameters = crate::config::apply(base, &t.entry.model_overrides())
        .map_err(|e| format!("{}: test `{}` applied to the base model: {e}", experiments.dir.display(), t.name))?;
    Ok(Some(crate::virtual_tests::nominal_strain_rate(&t.entry.test, &parameters)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fracture_energy_is_the_area_to_failure_and_refuses_a_curve_stopped_early() {
        // A triangle: peak 2 MPa at 1 mm, zero at 3 mm; area 3 N/mm.
        let s: Vec<f64> = (0..=30).map(|k| k as f64 * 0.1).collect();
        let t: Vec<f64> = s.iter().map(|&x| if x <= 1.0 { 2.0 * x } else { (3.0 - x).max(0.0) }).collect();
        let full = fracture_energy(&s, &t).unwrap();
        // Down to 10 % of the peak the triangle's tail beyond 2.8 mm is left out: 3 − 0.5·0.2·0.2.
        assert!((full - (3.0 - 0.02)).abs() < 1e-9, "{full}");
        // Recorded only to 2.7 mm (15 % of the peak): the area to the end.
        let stopped = fracture_energy(&s[..28], &t[..28]).unwrap();
        assert!((stopped - (3.0 - 0.5 * 0.3 * 0.3)).abs() < 1e-9, "{stopped}");
        // Recorded to 2 mm (50 % of the peak): not failed, no energy.
        assert_eq!(fracture_energy(&s[..21], &t[..21]), None);
    }
}
