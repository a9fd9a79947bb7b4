//! An effect judged as a lab would add it: switched on, and the model then
//! recalibrated on the calibration tests.
//!
//! A calibrated model was fitted on data that already carry the unmodelled
//! effect, so the calibration absorbed part of it (voids lower the UT
//! modulus, and calibration raised E_m to match). Switching the effect on in
//! that model counts its share twice on the calibration tests. So every run
//! with an effect goes through [`Recalibrating`]: the effect's runs on the
//! calibration tests (first seed) show how far it moves the properties the
//! calibration fitted, and the calibration's parameters are moved back, by
//! one Gauss–Newton step on the calibration's own Jacobian (measured once,
//! by finite differences), until those properties meet the experiment again.
//! The step follows the calibration's sequence: the bulk first, then each
//! interlaminar stage with what the bulk left, so a later stage may undo part
//! of the bulk fit exactly as it did when the model was calibrated.
//! The effect is then judged on what it changes beyond them.
//!
//! Which properties and parameters are the calibration's follows the paper's
//! sequence, as [`crate::calibration::from_experiments`] runs it: the UT's
//! initial stiffness, peak and strain at peak against E_m, f_r and m (the
//! modulus alone against E_m when no UT specimen failed); the normal model's
//! energy against f_r; the shear model's against β. Held-out
//! and validation tests are never looked at, so nothing leaks.

use std::collections::HashMap;
use std::sync::Mutex;

use nalgebra::{DMatrix, DVector};

use super::case::{run_jobs, Case, ModelCurve, Runner};
use super::phases::Phase;
use crate::config;
use crate::effects::EffectSet;
use crate::engine::Frame;
use crate::experiments::Role;

/// The calibration's properties of a test: (virtual test, the phases it fits, the parameters that fit them).
fn calibrated_by(test: &str) -> (&'static [Phase], &'static [&'static str]) {
    match test {
        "ut" => (
            &[Phase::InitialStiffness, Phase::PeakLoad, Phase::DisplacementAtPeak],
            &["sb_emod_mpa", "sb_ref_str_mpa", "sb_rmul"],
        ),
        "normal" | "dcb" => (&[Phase::EnergyToFailure], &["sb_ref_str_mpa"]),
        "shear" | "enf" => (&[Phase::EnergyToFailure], &["beta"]),
        _ => (&[], &[]),
    }
}

/// Relative step of the finite differences.
const STEP: f64 = 0.1;
/// A recalibration moves no parameter beyond these factors of its calibrated value.
const FACTOR_RANGE: (f64, f64) = (0.5, 2.0);
/// Damping of the least-squares step, relative to the Jacobian's largest
/// singular value squared: the Jacobian comes from one packing, and an
/// undamped step through its noisy directions moves parameters that no
/// target asked to move.
const DAMPING: f64 = 1e-2;

/// One fitted property: a phase of a calibration test, with the experiment's mean.
struct Target {
    case: usize,
    phase: Phase,
    experiment: f64,
}

/// A [`Runner`] that recalibrates every run with effects (see the module docs).
pub struct Recalibrating<'a> {
    inner: &'a dyn Runner,
    cases: &'a [Case],
    seed: u64,
    targets: Vec<Target>,
    levers: Vec<&'static str>,
    /// In calibration order: the targets of one calibration test and the levers it moves.
    stages: Vec<(Vec<usize>, Vec<usize>)>,
    // Plain caches, filled without holding a lock while the runs are made: a
    // rayon worker waiting inside an engine run steals other jobs of the
    // diagnosis, and one of them may need the same entry (a lock held across
    // the runs, or a OnceLock, would then wait on its own thread). Two threads
    // may compute one entry at once; the runs are cached, so both get the
    // same numbers.
    jacobian: Mutex<Option<(Vec<f64>, DMatrix<f64>)>>,
    factors: Mutex<HashMap<String, Vec<f64>>>,
}

impl<'a> Recalibrating<'a> {
    /// `None` when no calibration test has a property the calibration fits.
    pub fn new(inner: &'a dyn Runner, cases: &'a [Case], seed: u64) -> Option<Recalibrating<'a>> {
        let (mut targets, mut levers, mut stages) = (vec![], vec![], vec![]);
        for (k, c) in cases.iter().enumerate().filter(|(_, c)| c.role == Role::Calibration) {
            let (mut phases, mut parameters) = calibrated_by(&c.test);
            // Specimens not taken to failure calibrated the modulus alone.
            if c.x_limit.is_some() {
                (phases, parameters) = (&phases[..phases.len().min(1)], &parameters[..parameters.len().min(1)]);
            }
            let mut stage: (Vec<usize>, Vec<usize>) = (vec![], vec![]);
            for &phase in phases {
                let v: Vec<f64> = c.experiment.iter().filter_map(|p| p.get(phase)).collect();
                if v.is_empty() {
                    continue;
                }
                let experiment = v.iter().sum::<f64>() / v.len() as f64;
                stage.0.push(targets.len());
                targets.push(Target { case: k, phase, experiment });
            }
            for p in parameters {
                if !levers.contains(p) {
                    levers.push(*p);
                }
                stage.1.push(levers.iter().position(|l| l == p).expect("just pushed"));
            }
            if !stage.0.is_empty() {
                stages.push(stage);
            }
        }
        // The bulk (UT) stage first, as the calibration ran.
        stages.sort_by_key(|(t, _)| cases[targets[t[0]].case].test != "ut");
        (!targets.is_empty() && !levers.is_empty()).then(|| Recalibrating {
            inner,
            cases,
            seed,
            targets,
            levers,
            stages,
            jacobian: Mutex::new(None),
            factors: Mutex::new(HashMap::new()),
        })
    }

    /// The calibration tests' cases.
    fn calibration_cases(&self) -> Vec<usize> {
        let mut k: Vec<usize> = self.targets.iter().map(|t| t.case).collect();
        k.dedup();
        k
    }

    /// The calibrated properties for each request (effects, factors on the
    /// parameters): every request's calibration-test runs go in one
    /// parallel batch, as none depends on another.
    fn properties(&self, requests: &[(EffectSet, Vec<f64>)]) -> anyhow::Result<Vec<Vec<f64>>> {
        let calibration = self.calibration_cases();
        let mut runs: Vec<(usize, usize, Case)> = Vec::new();
        for (r, (_, factors)) in requests.iter().enumerate() {
            for &k in &calibration {
                runs.push((r, k, self.scaled(&self.cases[k], factors)?));
            }
        }
        let jobs: Vec<(&Case, &EffectSet, u64)> =
            runs.iter().map(|(r, _, case)| (case, &requests[*r].0, self.seed)).collect();
        let curves = run_jobs(self.inner, &jobs)?;
        Ok((0..requests.len())
            .map(|r| {
                let of_request: HashMap<usize, &ModelCurve> =
                    runs.iter().zip(&curves).filter(|((q, ..), _)| *q == r).map(|((_, k, _), c)| (*k, c)).collect();
                self.targets
                    .iter()
                    .map(|t| of_request[&t.case].phases().and_then(|p| p.get(t.phase)).unwrap_or(f64::NAN))
                    .collect()
            })
            .collect())
    }

    fn scaled(&self, case: &Case, factors: &[f64]) -> anyhow::Result<Case> {
        if factors.iter().all(|&f| f == 1.0) {
            return Ok(case.clone());
        }
        let overrides: Vec<String> = self
            .levers
            .iter()
            .zip(factors)
            .map(|(key, f)| {
                let v = config::numeric_value(&case.parameters, key).expect("a calibration parameter");
                format!("{key}={}", v * f)
            })
            .collect();
        Ok(Case { parameters: config::apply(&case.parameters, &overrides)?, ..case.clone() })
    }

    /// The requests whose properties make the Jacobian: the calibrated
    /// parameters, then each stepped by `STEP` in turn.
    fn jacobian_requests(&self) -> Vec<(EffectSet, Vec<f64>)> {
        let ones = vec![1.0; self.levers.len()];
        let mut requests = vec![(EffectSet::none(), ones.clone())];
        for l in 0..self.levers.len() {
            let mut f = ones.clone();
            f[l] = 1.0 + STEP;
            requests.push((EffectSet::none(), f));
        }
        requests
    }

    /// The calibrated model's properties and the Jacobian of their relative
    /// change against each parameter's relative change, from the properties
    /// of [`Self::jacobian_requests`].
    fn jacobian_from(&self, measured: Vec<Vec<f64>>) -> (Vec<f64>, DMatrix<f64>) {
        let mut measured = measured.into_iter();
        let base = measured.next().expect("the unscaled request");
        let mut j = DMatrix::zeros(self.targets.len(), self.levers.len());
        for (l, bumped) in measured.enumerate() {
            for t in 0..self.targets.len() {
                j[(t, l)] = (bumped[t] - base[t]) / base[t] / STEP;
            }
        }
        (base, j)
    }

    /// The factors on the calibration's parameters that bring the calibrated
    /// properties back to the experiment's with `effects` on.
    pub fn factors(&self, effects: &EffectSet) -> anyhow::Result<Vec<f64>> {
        self.prepare_factors(std::slice::from_ref(effects))?;
        Ok(self.factors.lock().expect("recalibration lock")[&effects.cache_key()].clone())
    }

    /// [`Self::factors`] of every set not yet known, their runs in one batch.
    fn prepare_factors(&self, effect_sets: &[EffectSet]) -> anyhow::Result<()> {
        let mut todo: Vec<&EffectSet> = Vec::new();
        {
            let known = self.factors.lock().expect("recalibration lock");
            for e in effect_sets {
                if !known.contains_key(&e.cache_key()) && !todo.iter().any(|t| t.cache_key() == e.cache_key()) {
                    todo.push(e);
                }
            }
        }
        if todo.is_empty() {
            return Ok(());
        }
        // The Jacobian, measured once, goes in the same batch as the first sets' runs.
        let known = self.jacobian.lock().expect("recalibration lock").clone();
        let mut requests = if known.is_some() { vec![] } else { self.jacobian_requests() };
        let for_jacobian = requests.len();
        let ones = vec![1.0; self.levers.len()];
        requests.extend(todo.iter().map(|e| ((*e).clone(), ones.clone())));
        let mut measured = self.properties(&requests)?;
        let with_effects = measured.split_off(for_jacobian);
        let (base, j) = match known {
            Some(known) => known,
            None => {
                let made = self.jacobian_from(measured);
                *self.jacobian.lock().expect("recalibration lock") = Some(made.clone());
                made
            }
        };
        for (e, with) in todo.iter().zip(with_effects) {
            let factors = self.step_back(&base, &j, &with);
            self.factors.lock().expect("recalibration lock").insert(e.cache_key(), factors);
        }
        Ok(())
    }

    /// One damped Gauss–Newton step, stage by stage, from properties `with`
    /// back to the experiment's.
    fn step_back(&self, base: &[f64], j: &DMatrix<f64>, with: &[f64]) -> Vec<f64> {
        let ones = vec![1.0; self.levers.len()];
        let r: Vec<f64> = with.iter().zip(base).zip(&self.targets).map(|((v, b), t)| (v - t.experiment) / b).collect();
        // A failed run, or a property the calibrated model does not show (0),
        // leaves nothing to step on: keep the calibration as it is.
        if r.iter().any(|v| !v.is_finite()) {
            return ones;
        }
        let r = DVector::from_vec(r);
        let mut step = DVector::zeros(self.levers.len());
        for (rows, columns) in &self.stages {
            // What this stage's targets miss with the earlier stages' steps taken.
            let left = DVector::from_iterator(rows.len(), rows.iter().map(|&t| r[t] + (j.row(t) * &step)[0]));
            let js = DMatrix::from_fn(rows.len(), columns.len(), |a, b| j[(rows[a], columns[b])]);
            let jt = js.transpose();
            let normal = &jt * &js;
            let scale = normal.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
            let damped = normal + DMatrix::identity(columns.len(), columns.len()) * (DAMPING * scale);
            let delta = damped.lu().solve(&(-(jt * left))).unwrap_or_else(|| DVector::zeros(columns.len()));
            for (b, &l) in columns.iter().enumerate() {
                step[l] += delta[b];
            }
        }
        step.iter().map(|s| (1.0 + s).clamp(FACTOR_RANGE.0, FACTOR_RANGE.1)).collect()
    }

    /// "sb_emod_mpa × 1.12, ..." for the recalibration that goes with `effects`.
    pub fn describe(&self, effects: &EffectSet) -> Option<std::collections::BTreeMap<String, f64>> {
        let f = self.factors(effects).ok()?;
        Some(self.levers.iter().map(|s| s.to_string()).zip(f).collect())
    }
}

impl Runner for Recalibrating<'_> {
    fn run(&self, case: &Case, effects: &EffectSet, seed: u64) -> anyhow::Result<ModelCurve> {
        if effects.active.is_empty() {
            return self.inner.run(case, effects, seed);
        }
        let factors = self.factors(effects)?;
        self.inner.run(&self.scaled(case, &factors)?, effects, seed)
    }

    fn frames(
        &self,
        case: &Case,
        seed: u64,
    ) -> anyhow::Result<(ModelCurve, Vec<Frame>, std::collections::BTreeMap<String, Vec<u32>>)> {
        self.inner.frames(case, seed)
    }

    fn progress(&self, message: &str) {
        self.inner.progress(message)
    }

    /// The recalibrations a batch's effect sets need, made before its runs
    /// are dispatched, so that parallel runs find them ready.
    fn prepare(&self, effect_sets: &[EffectSet]) -> anyhow::Result<()> {
        let with_effects: Vec<EffectSet> = effect_sets.iter().filter(|e| !e.active.is_empty()).cloned().collect();
        self.prepare_factors(&with_effects)
    }

    fn cost_hint(&self, case: &Case) -> f64 {
        self.inner.cost_hint(case)
    }

    fn keeps_runs(&self) -> bool {
        self.inner.keeps_runs()
    }
}
