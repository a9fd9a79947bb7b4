//! A model calibrated on the calibration tests of an experiments folder,
//! with the DE model in the loop and no SR models: the targets are what
//! `reproduce --experiments` takes from the same folder
//! ([`crate::reproduce::targets_from`]), the loop is [`super::closed_loop`]
//! with a finite-difference first Jacobian. `gepdem twin` uses it so that a
//! twin's model absorbs part of the withheld effect, as a lab's calibration
//! would.
//!
//! Which parameters carry which targets follows the paper's sequence, as
//! `reproduce` runs it: first the bulk, the UT's E_s, f_t and ε_p moving
//! E_m, f_r and m (the three with the largest Sobol totals,
//! docs/gep-bulk.md); then the interlaminar stage from the bulk result, G_IC
//! from the normal model moving f_r and G_IIC from the shear model moving β
//! (§4.2's K, β and f_r; K barely moves either energy here). As in
//! `reproduce`, the second stage may undo some of the first's bulk fit.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::closed_loop::{self, FirstJacobian, Identifiability, LoopOutcome, LoopSettings, Measured};
use super::Space;
use crate::config::{self, Parameters};
use crate::experiments::{Experiments, Role};
use crate::reproduce::plan::{BULK_PROPERTIES, FRACTURE_PROPERTIES};

/// One target: the calibration test that gives it and the virtual test's property that matches it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Target {
    /// The manifest's test name.
    pub test: String,
    /// The property's name in the targets (and in the report).
    pub name: String,
    /// Its key among the virtual test's properties.
    pub model_property: String,
    pub value: f64,
}

/// The parameter, its search range relative to the base value (or absolute), and the targets it serves.
struct Lever {
    key: &'static str,
    range: fn(f64) -> (f64, f64),
}

const E_M: Lever = Lever { key: "sb_emod_mpa", range: |v| (0.25 * v, 4.0 * v) };
const F_R: Lever = Lever { key: "sb_ref_str_mpa", range: |v| (0.25 * v, 4.0 * v) };
const M: Lever = Lever { key: "sb_rmul", range: |_| (0.2, 2.0) };
const BETA: Lever = Lever { key: "beta", range: |_| (0.1, 3.0) };

/// One stage of the calibration: its targets, parameters and loop.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stage {
    pub name: String,
    pub targets: Vec<Target>,
    pub space: Space,
    pub outcome: LoopOutcome,
    pub identifiability: Vec<Identifiability>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct LabCalibration {
    #[serde(skip)]
    pub parameters: Parameters,
    pub stages: Vec<Stage>,
    /// The nominal strain rate (1/s) of the calibration tests, recorded in the model.
    pub calibration_rate_per_s: Option<f64>,
}

impl LabCalibration {
    /// Every target with the last stage's measured value of it: the final
    /// model's own run for the last stage's targets, the stage's best run
    /// for the earlier ones.
    pub fn worst_miss(&self) -> f64 {
        self.stages.iter().map(|s| s.outcome.best_run().worst()).fold(0.0, f64::max)
    }

    pub fn met(&self) -> bool {
        self.stages.iter().all(|s| s.outcome.best_run().met())
    }

    /// "sb_emod_mpa = 1.2, ..." over every stage, the later value where two set the same parameter.
    pub fn values(&self) -> Vec<(String, f64)> {
        let mut v: Vec<(String, f64)> = vec![];
        for s in &self.stages {
            for (n, x) in s.space.names.iter().zip(&s.outcome.best_run().parameters) {
                v.retain(|(m, _)| m != n);
                v.push((n.clone(), *x));
            }
        }
        v
    }

    pub fn runs(&self) -> usize {
        self.stages.iter().map(|s| s.outcome.runs.len()).sum()
    }
}

/// What the loop needs to run a virtual test: test name, parameters, seed → its properties.
pub type RunTest<'a> = dyn Fn(&str, &Parameters, u64) -> anyhow::Result<BTreeMap<String, Option<f64>>> + Sync + 'a;

/// Calibrates `base` on `experiments`' calibration tests, bulk then interlaminar.
pub fn calibrate(
    experiments: &Experiments,
    base: &Parameters,
    seeds: &[u64],
    settings: &LoopSettings,
    run_test: &RunTest,
    progress: &(dyn Fn(&str) + Sync),
) -> anyhow::Result<LabCalibration> {
    let user = crate::reproduce::targets_from(experiments).map_err(anyhow::Error::msg)?;
    let first_of = |test: &str| experiments.with_role(Role::Calibration).find(|t| t.entry.test == test);
    let mut plan: Vec<(&str, Vec<Target>, Vec<&Lever>)> = vec![];
    if let (Some(bulk), Some(ut)) = (&user.bulk, first_of("ut")) {
        let targets = bulk
            .iter()
            .map(|(name, value)| Target {
                test: ut.name.clone(),
                name: name.clone(),
                model_property: name.clone(),
                value: *value,
            })
            .collect();
        plan.push(("bulk", targets, [&E_M, &F_R, &M].into_iter().take(bulk.len()).collect()));
    }
    let (mut targets, mut levers) = (vec![], vec![]);
    for (name, value) in &user.fracture {
        let (test, lever) = if name == FRACTURE_PROPERTIES[0] { ("normal", &F_R) } else { ("shear", &BETA) };
        if let Some(t) = first_of(test) {
            targets.push(Target {
                test: t.name.clone(),
                name: name.clone(),
                model_property: "fracture_energy_n_per_mm".into(),
                value: *value,
            });
            levers.push(lever);
        }
    }
    if !targets.is_empty() {
        plan.push(("interlaminar", targets, levers));
    }
    anyhow::ensure!(
        !plan.is_empty(),
        "{}: no calibration test gives a target ({} from a UT, fracture energies from the normal or shear model)",
        experiments.dir.display(),
        BULK_PROPERTIES.join(", ")
    );
    let mut model = base.clone();
    let mut stages = vec![];
    for (name, targets, levers) in plan {
        progress(&format!(
            "{name} calibration on {}",
            targets.iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", ")
        ));
        let (stage, calibrated) =
            calibrate_stage(experiments, &model, name, targets, &levers, seeds, settings, run_test, progress)?;
        model = calibrated;
        stages.push(stage);
    }
    let rate = crate::reproduce::calibration_strain_rate(experiments, base).map_err(anyhow::Error::msg)?;
    if let Some(r) = rate {
        model = config::apply(&model, &[format!("material.calibration_rate_per_s={r}")])?;
    }
    Ok(LabCalibration { parameters: model, stages, calibration_rate_per_s: rate })
}

#[allow(clippy::too_many_arguments)]
fn calibrate_stage(
    experiments: &Experiments,
    base: &Parameters,
    name: &str,
    targets: Vec<Target>,
    levers: &[&Lever],
    seeds: &[u64],
    settings: &LoopSettings,
    run_test: &RunTest,
    progress: &(dyn Fn(&str) + Sync),
) -> anyhow::Result<(Stage, Parameters)> {
    let base_value = |key: &str| config::numeric_value(base, key).expect("a numeric parameter");
    let space = Space {
        names: levers.iter().map(|l| l.key.to_string()).collect(),
        ranges: levers.iter().map(|l| (l.range)(base_value(l.key))).collect(),
        base: levers.iter().map(|l| base_value(l.key)).collect(),
        free: vec![true; levers.len()],
        refinable: vec![true; levers.len()],
    };
    let with = |x: &[f64]| -> anyhow::Result<Parameters> {
        let overrides: Vec<String> = space.names.iter().zip(x).map(|(n, v)| format!("{n}={v}")).collect();
        Ok(config::apply(base, &overrides)?)
    };
    // Each calibration test once, with its own rate, adherends and geometry.
    let mut tests: Vec<(String, String, Vec<String>)> = vec![];
    for t in &targets {
        if !tests.iter().any(|(name, ..)| *name == t.test) {
            let entry = &experiments.tests.iter().find(|e| e.name == t.test).expect("a manifest test").entry;
            tests.push((t.test.clone(), entry.test.clone(), entry.model_overrides()));
        }
    }
    let test_of: Vec<usize> = targets
        .iter()
        .map(|t| tests.iter().position(|(name, ..)| *name == t.test).expect("a calibration test"))
        .collect();
    let mut evaluate = |x: &[f64], run: usize| -> anyhow::Result<Measured> {
        let model = with(x)?;
        let jobs: Vec<(usize, u64)> = (0..tests.len()).flat_map(|k| seeds.iter().map(move |&s| (k, s))).collect();
        let results: Vec<BTreeMap<String, Option<f64>>> = jobs
            .par_iter()
            .map(|&(k, seed)| {
                let (name, test, overrides) = &tests[k];
                let p = config::apply(&model, overrides)?;
                run_test(test, &p, seed).map_err(|e| e.context(format!("calibration run {run}: {name}, seed {seed}")))
            })
            .collect::<anyhow::Result<_>>()?;
        let per_seed: Vec<Vec<Option<f64>>> = (0..seeds.len())
            .map(|s| {
                targets
                    .iter()
                    .zip(&test_of)
                    .map(|(t, &k)| results[k * seeds.len() + s].get(&t.model_property).copied().flatten())
                    .collect()
            })
            .collect();
        let m = Measured::of_seeds(&per_seed, targets.len());
        let line: Vec<String> =
            targets.iter().zip(&m.mean).map(|(t, v)| format!("{} {v:.4} (target {:.4})", t.name, t.value)).collect();
        progress(&format!("{name} calibration run {run}: {}", line.join(", ")));
        Ok(m)
    };
    let values: Vec<f64> = targets.iter().map(|t| t.value).collect();
    let varied: Vec<usize> = (0..space.names.len()).collect();
    let outcome = closed_loop::run(
        &space,
        &values,
        &space.base.clone(),
        FirstJacobian::Runs { varied: &varied, step: 0.1 },
        settings,
        &mut evaluate,
    )?;
    let best = outcome.best_run();
    let linear = |x: &[f64]| outcome.refiner.predict_misses(&space, &best.parameters, &best.misses, x);
    let identifiability = closed_loop::identifiability(&space, &best.parameters, &varied, &best.allowed, &linear);
    let parameters = with(&best.parameters)?;
    let stage = Stage { name: name.into(), targets, space, outcome, identifiability };
    Ok((stage, parameters))
}
