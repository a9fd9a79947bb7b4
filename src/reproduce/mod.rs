//! `gepdem reproduce`: the paper's calibration end to end, as stages of
//! gepdem commands (plan), run and resumed in an output folder (runner), and
//! summed up in one self-contained HTML report (report).

pub mod plan;
pub mod report;
pub mod runner;

use crate::experiments::{Experiments, Quantity};
use crate::properties;
use plan::UserTargets;

/// The share of the peak at which a traction–separation curve counts as failed (paper §4.2).
const FRACTURE_THRESHOLD: f64 = 0.1;

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The calibration targets a user's experiments give: bulk properties from
/// the mean of the UT specimens' properties, fracture energies from the
/// `normal` and `shear` traction–separation curves. Tests of other types
/// only take part in the gap diagnosis.
pub fn targets_from(experiments: &Experiments) -> Result<UserTargets, String> {
    let mut targets = UserTargets::default();
    for t in &experiments.tests {
        let context =
            |what: &str| format!("{}: test `{}` (`{}`): {what}", experiments.dir.display(), t.name, t.entry.test);
        match t.entry.test.as_str() {
            "ut" if targets.bulk.is_none() => {
                let mut columns: [Vec<f64>; 3] = Default::default();
                for c in &t.curves {
                    if c.x_quantity != Quantity::Strain || c.y_quantity != Quantity::Stress {
                        return Err(context(&format!(
                            "{} plots {} against {}; bulk targets need stress against strain",
                            c.file.display(),
                            c.y_column,
                            c.x_column
                        )));
                    }
                    let stress_mpa: Vec<f64> = c.y.iter().map(|s| s * 1e-6).collect();
                    let p = properties::bulk(&c.x, &stress_mpa)
                        .ok_or_else(|| context(&format!("{} has no peak", c.file.display())))?;
                    let secant = p.secant_modulus_mpa.ok_or_else(|| {
                        context(&format!("{} does not reach a strain of 0.1 before its peak", c.file.display()))
                    })?;
                    columns[0].push(p.tensile_strength_mpa);
                    columns[1].push(p.peak_strain);
                    columns[2].push(secant);
                }
                targets.bulk =
                    Some(plan::BULK_PROPERTIES.iter().zip(&columns).map(|(k, v)| (k.to_string(), mean(v))).collect());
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
                    let law = properties::traction_separation(&separation_mm, &traction_mpa, FRACTURE_THRESHOLD)
                        .ok_or_else(|| {
                            context(&format!(
                                "{} never falls below {} % of its peak traction, so its fracture energy is unknown",
                                c.file.display(),
                                100.0 * FRACTURE_THRESHOLD
                            ))
                        })?;
                    energies.push(law.fracture_energy_n_per_mm);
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
