//! The DE-verified calibration loop: the discrete-element (DE) model is run at a
//! candidate parameter set, its properties compared with the targets, and
//! the set refined until every target is met. The simulator is a callback,
//! so `calibrate --verify` (SR models give the first Jacobian), `reproduce`
//! (through `calibrate`) and `twin` (a finite-difference Jacobian from runs,
//! when there are no SR models) share it.
//!
//! Each run is the mean over packing seeds, and a target counts as met within
//! max(tolerance, 2 × the seed scatter of that mean): closer than that, the
//! packing decides, not the parameters. Steps are those of
//! [`super::Refiner`] (Broyden's method) inside a trust region: a run that
//! does not lower the misfit is not moved to, the region shrinks, and the
//! next step starts again from the best run. So the loop never ends worse
//! than its best run, and its best run is never worse than its first.

use nalgebra::DMatrix;
use serde::Serialize;

use super::{Property, Refiner, Space};

/// The DE model's properties at one parameter set: per property, the mean
/// over packing seeds and the standard deviation of that mean.
#[derive(Clone, Debug, Serialize)]
pub struct Measured {
    pub mean: Vec<f64>,
    pub scatter_of_mean: Vec<f64>,
}

impl Measured {
    /// From per-seed values (seeds × properties); a property a seed did not reach is `None`.
    pub fn of_seeds(per_seed: &[Vec<Option<f64>>], properties: usize) -> Measured {
        let (mut mean, mut scatter) = (vec![f64::NAN; properties], vec![0.0; properties]);
        for k in 0..properties {
            let v: Vec<f64> = per_seed.iter().filter_map(|s| s.get(k).copied().flatten()).collect();
            if v.len() < per_seed.len() || v.is_empty() {
                continue;
            }
            let n = v.len() as f64;
            let m = v.iter().sum::<f64>() / n;
            mean[k] = m;
            if v.len() > 1 {
                let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
                scatter[k] = (var / n).sqrt();
            }
        }
        Measured { mean, scatter_of_mean: scatter }
    }
}

#[derive(Clone, Debug)]
pub struct LoopSettings {
    /// Relative error accepted on every target.
    pub tolerance: f64,
    /// Runs after the first (finite-difference runs included).
    pub max_refinements: usize,
}

/// Where the first Jacobian of the misses comes from.
pub enum FirstJacobian<'a> {
    /// The SR models' (built with the refiner before the loop).
    Surrogate(Refiner),
    /// Finite differences, one DE run per varied parameter, of this size in
    /// units of each parameter's range; `varied` are the parameter indices.
    Runs { varied: &'a [usize], step: f64 },
}

/// One DE run of the loop.
#[derive(Clone, Debug, Serialize)]
pub struct LoopRun {
    pub parameters: Vec<f64>,
    pub measured: Measured,
    /// (achieved − target) / target per property.
    pub misses: Vec<f64>,
    /// Per property, the relative miss accepted: max(tolerance, 2 × scatter / |target|).
    pub allowed: Vec<f64>,
    /// Σ (the part of each miss beyond half its allowance)²: what the trust
    /// region lowers. Aiming closer than that would fit the packing's noise
    /// and move the parameters further than the targets ask.
    pub misfit: f64,
    /// Largest |miss| beyond its allowance (0 when every target is met).
    pub worst_excess: f64,
    /// "first", "finite difference", or "step" (accepted or not).
    pub kind: String,
    pub accepted: bool,
    /// The trust region's radius (max-norm, unit coordinates) the step was taken in.
    pub radius: f64,
}

impl LoopRun {
    pub fn met(&self) -> bool {
        self.worst_excess == 0.0
    }

    /// Largest relative miss.
    pub fn worst(&self) -> f64 {
        self.misses.iter().fold(0.0f64, |w, &r| if r.is_finite() { w.max(r.abs()) } else { f64::INFINITY })
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct LoopOutcome {
    pub runs: Vec<LoopRun>,
    /// Index of the best run in `runs`.
    pub best: usize,
    /// The Jacobian as the runs left it: the linear model behind the profile
    /// when there are no SR models.
    #[serde(skip)]
    pub refiner: Refiner,
}

impl LoopOutcome {
    pub fn best_run(&self) -> &LoopRun {
        &self.runs[self.best]
    }
}

/// First trust radius, in units of each parameter's range.
const FIRST_RADIUS: f64 = 0.35;
/// Below this radius a step is too small to tell from the packing's noise.
const MIN_RADIUS: f64 = 0.01;

fn assess(
    parameters: Vec<f64>,
    measured: Measured,
    targets: &[f64],
    tolerance: f64,
    kind: &str,
    radius: f64,
) -> LoopRun {
    let misses: Vec<f64> = measured.mean.iter().zip(targets).map(|(a, t)| (a - t) / t).collect();
    let allowed: Vec<f64> =
        measured.scatter_of_mean.iter().zip(targets).map(|(s, t)| tolerance.max(2.0 * s / t.abs())).collect();
    let misfit = beyond_half_allowance(&misses, &allowed)
        .iter()
        .map(|m| if m.is_finite() { m * m } else { f64::INFINITY })
        .sum();
    let worst_excess = misses
        .iter()
        .zip(&allowed)
        .fold(0.0f64, |w, (m, a)| if m.is_finite() { w.max(m.abs() - a) } else { f64::INFINITY })
        .max(0.0);
    LoopRun { parameters, measured, misses, allowed, misfit, worst_excess, kind: kind.into(), accepted: false, radius }
}

/// Each miss less the half of its allowance it may keep: what a step removes.
fn beyond_half_allowance(misses: &[f64], allowed: &[f64]) -> Vec<f64> {
    misses.iter().zip(allowed).map(|(m, a)| m - m.clamp(-0.5 * a, 0.5 * a)).collect()
}

/// Runs the loop from `start`. `evaluate(x, run)` is the DE model at `x`
/// (run numbers count from 0), averaged over its packing seeds.
pub fn run(
    space: &Space,
    targets: &[f64],
    start: &[f64],
    first_jacobian: FirstJacobian,
    settings: &LoopSettings,
    evaluate: &mut dyn FnMut(&[f64], usize) -> anyhow::Result<Measured>,
) -> anyhow::Result<LoopOutcome> {
    let mut runs: Vec<LoopRun> = vec![];
    let first = assess(start.to_vec(), evaluate(start, 0)?, targets, settings.tolerance, "first", FIRST_RADIUS);
    let mut best = 0;
    runs.push(LoopRun { accepted: true, ..first });
    let mut refiner = match first_jacobian {
        FirstJacobian::Surrogate(r) => r,
        FirstJacobian::Runs { varied, step } => {
            let base = runs[0].clone();
            let mut jacobian = DMatrix::zeros(targets.len(), varied.len());
            for (j, &i) in varied.iter().enumerate() {
                if runs.len() > settings.max_refinements || base.met() {
                    break;
                }
                let (lo, hi) = space.ranges[i];
                let u = super::unit_of(space, i, start[i]);
                // Inward from an edge of the range.
                let h = if u + step <= 1.0 { step } else { -step };
                let mut x = start.to_vec();
                x[i] = lo + (hi - lo) * (u + h);
                let r =
                    assess(x.clone(), evaluate(&x, runs.len())?, targets, settings.tolerance, "finite difference", 0.0);
                for k in 0..targets.len() {
                    jacobian[(k, j)] = (r.misses[k] - base.misses[k]) / h;
                }
                runs.push(r);
            }
            Refiner::with_jacobian(varied.to_vec(), jacobian)
        }
    };
    // A finite-difference run may itself be the best so far.
    for (k, r) in runs.iter().enumerate() {
        if r.misfit < runs[best].misfit {
            best = k;
        }
    }
    refiner.anchor(space, &runs[best].parameters, &runs[best].misses);
    let mut radius = FIRST_RADIUS;
    while !runs[best].met() && runs.len() <= settings.max_refinements && radius >= MIN_RADIUS {
        let from = &runs[best];
        let aim = beyond_half_allowance(&from.misses, &from.allowed);
        let x = refiner.propose_within(space, &from.parameters, &aim, radius);
        if x == from.parameters {
            break;
        }
        let mut r = assess(x.clone(), evaluate(&x, runs.len())?, targets, settings.tolerance, "step", radius);
        refiner.observe(space, &x, &r.misses);
        if r.misfit < runs[best].misfit {
            r.accepted = true;
            // A step that removed most of the misfit earns a larger region.
            if r.misfit < 0.25 * runs[best].misfit {
                radius = (2.0 * radius).min(FIRST_RADIUS);
            }
            runs.push(r);
            best = runs.len() - 1;
        } else {
            radius *= 0.5;
            runs.push(r);
            refiner.anchor(space, &runs[best].parameters, &runs[best].misses);
        }
    }
    Ok(LoopOutcome { runs, best, refiner })
}

/// How well the targets pin one parameter.
#[derive(Clone, Debug, Serialize)]
pub struct Identifiability {
    pub parameter: String,
    pub value: f64,
    /// The values, with every other parameter held, over which every target
    /// stays within its allowance.
    pub interval: [f64; 2],
    /// The interval's share of the parameter's range.
    pub share_of_range: f64,
    /// False when the targets leave the parameter free (the interval spans
    /// more than [`UNPINNED_SHARE`] of the range).
    pub pinned: bool,
}

/// A parameter whose admissible interval spans more than this share of its
/// range is not pinned by the targets.
pub const UNPINNED_SHARE: f64 = 0.5;
/// Points per parameter of the profile.
const PROFILE_POINTS: usize = 401;

/// The profile of each varied parameter about `at`: `misses(x)` predicts the
/// relative misses at `x` (the SR models, corrected to the DE run at `at`, or
/// the loop's Jacobian), and the interval is the connected stretch around
/// `at` where every |miss| stays within `allowed`.
pub fn identifiability(
    space: &Space,
    at: &[f64],
    varied: &[usize],
    allowed: &[f64],
    misses: &dyn Fn(&[f64]) -> Vec<f64>,
) -> Vec<Identifiability> {
    varied
        .iter()
        .map(|&i| {
            let (lo, hi) = space.ranges[i];
            let grid: Vec<f64> =
                (0..PROFILE_POINTS).map(|k| lo + (hi - lo) * k as f64 / (PROFILE_POINTS - 1) as f64).collect();
            let ok = |v: f64| {
                let mut x = at.to_vec();
                x[i] = v;
                misses(&x).iter().zip(allowed).all(|(m, a)| m.is_finite() && m.abs() <= *a)
            };
            let centre =
                grid.iter()
                    .enumerate()
                    .fold(0, |b, (k, v)| if (v - at[i]).abs() < (grid[b] - at[i]).abs() { k } else { b });
            let (mut a, mut b) = (centre, centre);
            if ok(grid[centre]) {
                while a > 0 && ok(grid[a - 1]) {
                    a -= 1;
                }
                while b + 1 < grid.len() && ok(grid[b + 1]) {
                    b += 1;
                }
            }
            let (low, high) = (grid[a].min(at[i]), grid[b].max(at[i]));
            let share = (high - low) / (hi - lo);
            Identifiability {
                parameter: space.names[i].clone(),
                value: at[i],
                interval: [low, high],
                share_of_range: share,
                pinned: share <= UNPINNED_SHARE,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn space() -> Space {
        Space {
            names: vec!["a".into(), "b".into(), "c".into()],
            ranges: vec![(0.0, 10.0), (0.0, 10.0), (0.0, 10.0)],
            base: vec![5.0, 5.0, 5.0],
            free: vec![true; 3],
            refinable: vec![true; 3],
        }
    }

    /// A noisy nonlinear "DE model" of two properties in a and b; c does nothing.
    fn model(x: &[f64], run: usize) -> Measured {
        let wobble = if run % 2 == 0 { 1.0 } else { -1.0 };
        Measured {
            mean: vec![2.0 + x[0] + 0.1 * x[0] * x[0] + 0.002 * wobble, 1.0 + x[1].powf(1.5) + 0.3 * x[0]],
            scatter_of_mean: vec![0.001, 0.001],
        }
    }

    #[test]
    fn finite_differences_and_trust_steps_meet_targets_and_never_end_worse_than_the_first_run() {
        let s = space();
        let truth = [3.0, 7.0];
        let targets = model(&[truth[0], truth[1], 0.0], 0).mean;
        let settings = LoopSettings { tolerance: 0.01, max_refinements: 12 };
        let outcome = run(
            &s,
            &targets,
            &[8.0, 1.0, 5.0],
            FirstJacobian::Runs { varied: &[0, 1], step: 0.1 },
            &settings,
            &mut |x, k| Ok(model(x, k)),
        )
        .unwrap();
        let best = outcome.best_run();
        assert!(best.met(), "{outcome:#?}");
        assert!(best.misfit <= outcome.runs[0].misfit);
        assert!((best.parameters[0] - 3.0).abs() < 0.3 && (best.parameters[1] - 7.0).abs() < 0.3, "{best:?}");
        // c has no influence: untouched.
        assert!(outcome.runs.iter().all(|r| r.parameters[2] == 5.0));
        // Identifiability: a and b pinned, c (no effect on any target) not.
        let j = |x: &[f64]| model(x, 0).mean.iter().zip(&targets).map(|(a, t)| (a - t) / t).collect::<Vec<_>>();
        let ids = identifiability(&s, &best.parameters, &[0, 1, 2], &best.allowed, &j);
        assert!(ids[0].pinned && ids[1].pinned && !ids[2].pinned, "{ids:#?}");
        assert!(ids[0].interval[0] <= best.parameters[0] && best.parameters[0] <= ids[0].interval[1]);
    }

    #[test]
    fn a_step_that_makes_things_worse_is_not_taken_and_the_region_shrinks() {
        let s = space();
        // A Jacobian that points the wrong way: the first step worsens the misfit.
        let targets = vec![5.0, 5.0];
        let wrong = Refiner::with_jacobian(vec![0, 1], DMatrix::from_row_slice(2, 2, &[-0.1, 0.0, 0.0, -0.1]));
        let settings = LoopSettings { tolerance: 0.001, max_refinements: 4 };
        let linear = |x: &[f64], _: usize| Measured { mean: vec![x[0], x[1]], scatter_of_mean: vec![0.0, 0.0] };
        let outcome =
            run(&s, &targets, &[4.0, 6.0], FirstJacobian::Surrogate(wrong), &settings, &mut |x, k| Ok(linear(x, k)))
                .unwrap();
        assert!(!outcome.runs[1].accepted, "{outcome:#?}");
        assert!(outcome.runs[2].radius < outcome.runs[1].radius);
        assert!(outcome.best_run().misfit <= outcome.runs[0].misfit);
    }
}

/// What verifying an SR calibration on the engine found.
pub struct Verified {
    pub outcome: LoopOutcome,
    /// The SR models' predictions at the best run's parameters.
    pub predicted: Vec<f64>,
    /// Every free parameter's profile about the best run.
    pub identifiability: Vec<Identifiability>,
}

/// Verifies the SR calibration `start` on the engine: the loop, with the SR
/// models' Jacobian for its first step, then each free parameter's profile
/// about the best run. `evaluate(x, run)` is the engine at `x`, averaged over
/// its packing seeds.
pub fn verify_surrogate_calibration(
    space: &Space,
    properties: &[Property],
    start: &[f64],
    settings: &LoopSettings,
    evaluate: &mut dyn FnMut(&[f64], usize) -> anyhow::Result<Measured>,
) -> anyhow::Result<Verified> {
    let refiner = Refiner::new(space, properties, start);
    let targets: Vec<f64> = properties.iter().map(|p| p.target).collect();
    let outcome = run(space, &targets, start, FirstJacobian::Surrogate(refiner), settings, evaluate)?;
    let best = outcome.best_run();
    // The SR models' profile about the best run, shifted to pass through what the engine gave there.
    let offset: Vec<f64> = properties
        .iter()
        .zip(&best.misses)
        .map(|(p, m)| m - ((p.predict)(&best.parameters) - p.target) / p.target)
        .collect();
    let sr_misses = |x: &[f64]| -> Vec<f64> {
        properties.iter().zip(&offset).map(|(p, o)| ((p.predict)(x) - p.target) / p.target + o).collect()
    };
    // Every free parameter, not only those the refinement moved: one the
    // targets barely see (K for the UT) may sit anywhere in its range.
    let free: Vec<usize> = (0..space.names.len()).filter(|&i| space.free[i]).collect();
    let identifiability = identifiability(space, &best.parameters, &free, &best.allowed, &sr_misses);
    let predicted = properties.iter().map(|p| (p.predict)(&best.parameters)).collect();
    Ok(Verified { outcome, predicted, identifiability })
}
