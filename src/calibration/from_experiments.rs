//! A model calibrated on the calibration tests of an experiments folder,
//! with the DE model in the loop and no SR models: the targets are what
//! `reproduce --experiments` takes from the same folder
//! ([`crate::reproduce::targets_from`]), the loop is [`super::closed_loop`]
//! with a finite-difference first Jacobian. `gepdem twin` uses it so that a
//! twin's model absorbs part of the withheld effect, as a lab's calibration
//! would.
//!
//! Which parameters carry which targets follows the paper's sequence: the
//! UT's E_s, f_t and ε_p move E_m, f_r and m (the three with the largest
//! Sobol totals, docs/gep-bulk.md); G_IC from the normal model moves β, and
//! G_IIC from the shear model K (§4.2).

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
const K: Lever = Lever { key: "sb_kratio", range: |_| (1.0, 10.0) };

#[derive(Clone, Debug, serde::Serialize)]
pub struct LabCalibration {
    #[serde(skip)]
    pub parameters: Parameters,
    pub targets: Vec<Target>,
    pub space: Space,
    pub outcome: LoopOutcome,
    pub identifiability: Vec<Identifiability>,
    /// The nominal strain rate (1/s) of the calibration tests, recorded in the model.
    pub calibration_rate_per_s: Option<f64>,
}

/// What the loop needs to run a virtual test: test name, parameters, seed → its properties.
pub type RunTest<'a> = dyn Fn(&str, &Parameters, u64) -> anyhow::Result<BTreeMap<String, Option<f64>>> + Sync + 'a;

/// Calibrates `base` on `experiments`' calibration tests.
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
    let mut targets: Vec<Target> = vec![];
    let mut levers: Vec<&Lever> = vec![];
    if let (Some(bulk), Some(ut)) = (&user.bulk, first_of("ut")) {
        for (name, value) in bulk {
            targets.push(Target {
                test: ut.name.clone(),
                name: name.clone(),
                model_property: name.clone(),
                value: *value,
            });
        }
        levers.extend([&E_M, &F_R, &M].into_iter().take(bulk.len()));
    }
    for (name, value) in &user.fracture {
        let (test, lever) = if name == FRACTURE_PROPERTIES[0] { ("normal", &BETA) } else { ("shear", &K) };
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
    anyhow::ensure!(
        !targets.is_empty(),
        "{}: no calibration test gives a target ({} from a UT, fracture energies from the normal or shear model)",
        experiments.dir.display(),
        BULK_PROPERTIES.join(", ")
    );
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
                    .map(|t| {
                        let k = tests.iter().position(|(name, ..)| *name == t.test).expect("a calibration test");
                        results[k * seeds.len() + s].get(&t.model_property).copied().flatten()
                    })
                    .collect()
            })
            .collect();
        let m = Measured::of_seeds(&per_seed, targets.len());
        let line: Vec<String> =
            targets.iter().zip(&m.mean).map(|(t, v)| format!("{} {v:.4} (target {:.4})", t.name, t.value)).collect();
        progress(&format!("calibration run {run}: {}", line.join(", ")));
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
    let rate = crate::reproduce::calibration_strain_rate(experiments, base).map_err(anyhow::Error::msg)?;
    let mut parameters = with(&best.parameters)?;
    if let Some(r) = rate {
        parameters = config::apply(&parameters, &[format!("material.calibration_rate_per_s={r}")])?;
    }
    Ok(LabCalibration { parameters, targets, space, outcome, identifiability, calibration_rate_per_s: rate })
}
