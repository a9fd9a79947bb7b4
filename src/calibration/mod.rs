//! Inverse problem: parameters within their ranges whose surrogate (SR model)
//! predictions hit target properties. Two methods:
//! * the paper's sequential procedure (§3.3): each property in turn, varying
//!   only its most influential parameters not fixed by an earlier stage;
//! * a bounded global search: multi-start Nelder–Mead (argmin) over all free
//!   parameters on the sum of squared relative errors.
//!
//! This module sees the models only as functions of the parameter vector, so
//! it is the same whichever engine produced the data they were fitted on.

use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::sampling;

pub mod closed_loop;
pub mod from_experiments;

pub type Predictor = Box<dyn Fn(&[f64]) -> f64 + Send + Sync>;

/// The parameters: names, search ranges, base values; `free[i]` false holds
/// i at its base value. `refinable[i]` false keeps i out of the local
/// refinement: parameters that rebuild the packing (particle sizes) change
/// the DE response discontinuously, so a small step in them is not small.
#[derive(Clone, Debug, Serialize)]
pub struct Space {
    pub names: Vec<String>,
    pub ranges: Vec<(f64, f64)>,
    pub base: Vec<f64>,
    pub free: Vec<bool>,
    pub refinable: Vec<bool>,
}

pub struct Property {
    pub name: String,
    pub target: f64,
    pub predict: Predictor,
    /// Influence of each parameter on this property (e.g. Sobol total indices), for the sequential method.
    pub influence: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Solution {
    pub method: String,
    pub parameters: Vec<f64>,
    pub predicted: Vec<f64>,
    /// Σ ((predicted − target)/target)².
    pub objective: f64,
}

impl Solution {
    pub fn relative_errors(&self, properties: &[Property]) -> Vec<f64> {
        self.predicted.iter().zip(properties).map(|(p, q)| (p - q.target) / q.target).collect()
    }
}

/// Nelder–Mead iterations per start.
const MAX_ITERATIONS: u64 = 600;
/// Latin-hypercube starts of the global method.
const GLOBAL_STARTS: usize = 24;
/// Parameters each sequential stage varies.
const PARAMETERS_PER_STAGE: usize = 2;
/// Initial simplex size, in units of each parameter's range.
const GLOBAL_STEP: f64 = 0.15;
/// Parameters whose influence (Sobol total index) on every property is below
/// this stay put in a local refinement: moving them cannot help, only drift.
const INFLUENTIAL: f64 = 0.02;

fn objective(properties: &[Property], selected: &[usize], x: &[f64]) -> f64 {
    selected
        .iter()
        .map(|&k| {
            let p = &properties[k];
            let r = ((p.predict)(x) - p.target) / p.target;
            if r.is_finite() {
                r * r
            } else {
                1e12
            }
        })
        .sum()
}

/// Nelder–Mead in unit coordinates of the `varied` parameters; outside the
/// unit box the cost is evaluated at the clamped point plus a penalty, so the
/// search stays within the ranges.
struct Boxed<'a> {
    space: &'a Space,
    varied: &'a [usize],
    point: Vec<f64>,
    cost: &'a (dyn Fn(&[f64]) -> f64 + Sync),
}

impl Boxed<'_> {
    fn to_parameters(&self, u: &[f64]) -> Vec<f64> {
        let mut x = self.point.clone();
        for (&i, &ui) in self.varied.iter().zip(u) {
            let (lo, hi) = self.space.ranges[i];
            x[i] = lo + (hi - lo) * ui.clamp(0.0, 1.0);
        }
        x
    }
}

impl CostFunction for Boxed<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Vec<f64>) -> Result<f64, ArgminError> {
        let outside: f64 = u.iter().map(|&v| (v - v.clamp(0.0, 1.0)).powi(2)).sum();
        Ok((self.cost)(&self.to_parameters(u)) + outside)
    }
}

/// Minimises `cost` over the `varied` parameters from unit start `u0`; returns the parameter vector.
fn nelder_mead(
    space: &Space,
    varied: &[usize],
    point: &[f64],
    u0: &[f64],
    step: f64,
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
) -> Vec<f64> {
    let problem = Boxed { space, varied, point: point.to_vec(), cost };
    let mut simplex = vec![u0.to_vec()];
    for k in 0..u0.len() {
        let mut v = u0.to_vec();
        v[k] = if v[k] + step <= 1.0 { v[k] + step } else { v[k] - step };
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-12).expect("a positive tolerance");
    let best = Executor::new(problem, solver)
        .configure(|s| s.max_iters(MAX_ITERATIONS))
        .run()
        .ok()
        .and_then(|r| r.state().get_best_param().cloned())
        .unwrap_or_else(|| u0.to_vec());
    Boxed { space, varied, point: point.to_vec(), cost }.to_parameters(&best)
}

fn unit_of(space: &Space, i: usize, value: f64) -> f64 {
    let (lo, hi) = space.ranges[i];
    ((value - lo) / (hi - lo)).clamp(0.0, 1.0)
}

fn solution(method: &str, properties: &[Property], x: Vec<f64>) -> Solution {
    let all: Vec<usize> = (0..properties.len()).collect();
    Solution {
        method: method.into(),
        predicted: properties.iter().map(|p| (p.predict)(&x)).collect(),
        objective: objective(properties, &all, &x),
        parameters: x,
    }
}

/// The bounded global method: the best of Nelder–Mead runs from a Latin
/// hypercube of starts and from `extra_start` (e.g. a previous solution).
/// Among parameter sets that hit the targets equally well it prefers the one
/// nearest the base point, so parameters the targets do not constrain stay there.
pub fn global(space: &Space, properties: &[Property], extra_start: Option<&[f64]>, seed: u64) -> Solution {
    let varied: Vec<usize> = (0..space.names.len()).filter(|&i| space.free[i]).collect();
    let all: Vec<usize> = (0..properties.len()).collect();
    let u_base: Vec<f64> = varied.iter().map(|&i| unit_of(space, i, space.base[i])).collect();
    let cost = |x: &[f64]| {
        let distance: f64 = varied.iter().zip(&u_base).map(|(&i, &u)| (unit_of(space, i, x[i]) - u).powi(2)).sum();
        objective(properties, &all, x) + PROXIMITY_WEIGHT * distance
    };
    let mut starts = sampling::latin_hypercube(GLOBAL_STARTS, varied.len(), 20, seed);
    starts.push(varied.iter().map(|&i| unit_of(space, i, space.base[i])).collect());
    if let Some(x) = extra_start {
        starts.push(varied.iter().map(|&i| unit_of(space, i, x[i])).collect());
    }
    let best = starts
        .iter()
        .map(|u0| nelder_mead(space, &varied, &space.base, u0, GLOBAL_STEP, &cost))
        .min_by(|a, b| cost(a).total_cmp(&cost(b)))
        .expect("at least one start");
    solution("global", properties, best)
}

/// Weight of the pull towards the base point in [`global`]: small enough not
/// to cost accuracy, large enough to pick, among the many parameter sets that
/// hit the targets, the one nearest the base.
const PROXIMITY_WEIGHT: f64 = 1e-4;
/// Damping of the minimum-norm step in [`Refiner::propose`].
const LOCAL_DAMPING: f64 = 1e-9;

/// Largest move of one refinement, in units of each parameter's range: the
/// linear model is trusted only this far.
const MAX_REFINEMENT_STEP: f64 = 0.35;

/// DE-in-the-loop refinement by Broyden's method. The Jacobian of the DE
/// model's relative misses starts as the SR models' and is corrected by every
/// DE run, so the refinement learns where the DE model departs from its
/// surrogate. Packing parameters and parameters without influence stay put
/// (see [`Space::refinable`]).
#[derive(Clone, Debug)]
pub struct Refiner {
    varied: Vec<usize>,
    /// d(relative miss)/d(unit parameter), properties × varied.
    jacobian: DMatrix<f64>,
    last: Option<(DVector<f64>, DVector<f64>)>,
}

impl Refiner {
    pub fn new(space: &Space, properties: &[Property], at: &[f64]) -> Refiner {
        let varied: Vec<usize> = (0..space.names.len())
            .filter(|&i| {
                space.free[i] && space.refinable[i] && properties.iter().any(|p| p.influence[i] >= INFLUENTIAL)
            })
            .collect();
        let relative = |x: &[f64]| {
            DVector::from_iterator(properties.len(), properties.iter().map(|p| ((p.predict)(x) - p.target) / p.target))
        };
        let r = relative(at);
        let mut jacobian = DMatrix::zeros(properties.len(), varied.len());
        for (j, &i) in varied.iter().enumerate() {
            let (lo, hi) = space.ranges[i];
            let mut probe = at.to_vec();
            probe[i] += 1e-6 * (hi - lo);
            jacobian.set_column(j, &((relative(&probe) - &r) / 1e-6));
        }
        Refiner { varied, jacobian, last: None }
    }

    /// A refiner whose Jacobian (properties × `varied`, per unit of each
    /// parameter's range) was measured, not taken from SR models.
    pub fn with_jacobian(varied: Vec<usize>, jacobian: DMatrix<f64>) -> Refiner {
        Refiner { varied, jacobian, last: None }
    }

    /// The varied parameters (indices into the space).
    pub fn varied(&self) -> &[usize] {
        &self.varied
    }

    /// The relative misses the current Jacobian predicts at `x`, from a run at
    /// `from` with misses `misses`.
    pub fn predict_misses(&self, space: &Space, from: &[f64], misses: &[f64], x: &[f64]) -> Vec<f64> {
        let du = self.unit(space, x) - self.unit(space, from);
        (DVector::from_column_slice(misses) + &self.jacobian * du).iter().copied().collect()
    }

    /// Makes the run at `x` the one the next Broyden update is taken from,
    /// without updating: after a step that was not taken, the next one
    /// starts again from the best run.
    pub fn anchor(&mut self, space: &Space, x: &[f64], misses: &[f64]) {
        self.last = Some((self.unit(space, x), DVector::from_column_slice(misses)));
    }

    fn unit(&self, space: &Space, x: &[f64]) -> DVector<f64> {
        DVector::from_iterator(self.varied.len(), self.varied.iter().map(|&i| unit_of(space, i, x[i])))
    }

    /// Records a DE run at `x` with relative misses `misses` ((achieved − target)/target).
    pub fn observe(&mut self, space: &Space, x: &[f64], misses: &[f64]) {
        let (u, r) = (self.unit(space, x), DVector::from_column_slice(misses));
        if let Some((u0, r0)) = &self.last {
            let du = &u - u0;
            let norm = du.norm_squared();
            if norm > 1e-14 && r.iter().chain(r0.iter()).all(|v| v.is_finite()) {
                let correction = (&r - r0 - &self.jacobian * &du) * du.transpose() / norm;
                self.jacobian += correction;
            }
        }
        self.last = Some((u, r));
    }

    /// The next parameters to run: the minimum-norm step that the current
    /// Jacobian says removes the misses `misses` at `from`, within the ranges
    /// and at most [`MAX_REFINEMENT_STEP`] long.
    pub fn propose(&self, space: &Space, from: &[f64], misses: &[f64]) -> Vec<f64> {
        self.propose_within(space, from, misses, MAX_REFINEMENT_STEP)
    }

    /// As [`Refiner::propose`], with the step at most `radius` long (max-norm, unit coordinates).
    pub fn propose_within(&self, space: &Space, from: &[f64], misses: &[f64], radius: f64) -> Vec<f64> {
        let r = DVector::from_column_slice(misses);
        let u = self.unit(space, from);
        let mut active: Vec<usize> = (0..self.varied.len()).collect();
        let mut step = DVector::zeros(self.varied.len());
        for _ in 0..self.varied.len() {
            let columns: Vec<DVector<f64>> = active.iter().map(|&j| self.jacobian.column(j).into_owned()).collect();
            if columns.is_empty() {
                break;
            }
            let j = DMatrix::from_columns(&columns);
            let gram = &j * j.transpose() + DMatrix::identity(r.len(), r.len()) * LOCAL_DAMPING;
            let Some(solved) = gram.lu().solve(&r) else { break };
            let partial = -(j.transpose() * solved);
            step.fill(0.0);
            for (k, &a) in active.iter().enumerate() {
                step[a] = partial[k];
            }
            let pinned: Vec<usize> = active
                .iter()
                .copied()
                .filter(|&a| (u[a] <= 0.0 && step[a] < 0.0) || (u[a] >= 1.0 && step[a] > 0.0))
                .collect();
            if pinned.is_empty() {
                break;
            }
            active.retain(|a| !pinned.contains(a));
        }
        let length = step.amax();
        if length > radius {
            step *= radius / length;
        }
        let mut x = from.to_vec();
        for (k, &i) in self.varied.iter().enumerate() {
            let (lo, hi) = space.ranges[i];
            x[i] = lo + (hi - lo) * (u[k] + step[k]).clamp(0.0, 1.0);
        }
        x
    }
}

/// The paper's sequential method: properties in `order`, each stage varying
/// its [`PARAMETERS_PER_STAGE`] most influential free parameters that no
/// earlier stage has fixed.
pub fn sequential(space: &Space, properties: &[Property], order: &[usize]) -> (Solution, Vec<SequentialStage>) {
    let mut x = space.base.clone();
    let mut fixed: Vec<bool> = space.free.iter().map(|f| !f).collect();
    let mut stages = Vec::new();
    for &k in order {
        let mut candidates: Vec<usize> = (0..space.names.len()).filter(|&i| !fixed[i]).collect();
        candidates.sort_by(|&a, &b| properties[k].influence[b].total_cmp(&properties[k].influence[a]));
        let varied: Vec<usize> = candidates.into_iter().take(PARAMETERS_PER_STAGE).collect();
        if varied.is_empty() {
            continue;
        }
        let cost = |p: &[f64]| objective(properties, &[k], p);
        let u0: Vec<f64> = varied.iter().map(|&i| unit_of(space, i, x[i])).collect();
        x = nelder_mead(space, &varied, &x, &u0, GLOBAL_STEP, &cost);
        for &i in &varied {
            fixed[i] = true;
        }
        stages.push(SequentialStage {
            property: properties[k].name.clone(),
            varied: varied.iter().map(|&i| space.names[i].clone()).collect(),
            predicted: (properties[k].predict)(&x),
        });
    }
    (solution("sequential", properties, x), stages)
}

#[derive(Clone, Debug, Serialize)]
pub struct SequentialStage {
    pub property: String,
    pub varied: Vec<String>,
    pub predicted: f64,
}

/// The lowest and highest value a property's model reaches within the ranges
/// (free parameters varied, the rest at base), by Nelder–Mead from several starts.
pub fn reachable_range(space: &Space, property: &Property, seed: u64) -> (f64, f64) {
    let varied: Vec<usize> = (0..space.names.len()).filter(|&i| space.free[i]).collect();
    let starts = sampling::latin_hypercube(8, varied.len(), 10, seed);
    let extreme = |sign: f64| {
        let cost = |x: &[f64]| {
            let v = sign * (property.predict)(x);
            if v.is_finite() {
                v
            } else {
                1e300
            }
        };
        starts
            .iter()
            .map(|u0| (property.predict)(&nelder_mead(space, &varied, &space.base, u0, GLOBAL_STEP, &cost)))
            .filter(|v| v.is_finite())
            .fold(if sign > 0.0 { f64::INFINITY } else { f64::NEG_INFINITY }, |a, v| {
                if sign > 0.0 {
                    a.min(v)
                } else {
                    a.max(v)
                }
            })
    };
    (extreme(1.0), extreme(-1.0))
}
