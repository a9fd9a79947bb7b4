//! What the diagnosis simulates and compares: a test of the manifest ready to
//! run ([`Case`]), the simulator as the diagnosis sees it ([`Runner`]), and
//! the curve a run gives in the experiment's quantities ([`ModelCurve`]).
//! Apart from the pipeline in `mod.rs` so that its stages (recalibration
//! among them) can use these without importing the pipeline back.

use std::collections::BTreeMap;

use serde::Serialize;

use super::phases::{self, PhaseValues};
use crate::config::Parameters;
use crate::effects::EffectSet;
use crate::engine::Frame;
use crate::experiments::{Quantity, Role};
use crate::virtual_tests::TestOutcome;

/// One test of the manifest, ready to simulate.
#[derive(Clone, Debug)]
pub struct Case {
    /// The manifest's name for it.
    pub name: String,
    /// The virtual test.
    pub test: String,
    pub role: Role,
    /// The calibrated model with this test's geometry, adherends and rate.
    pub parameters: Parameters,
    pub x_quantity: Quantity,
    pub y_quantity: Quantity,
    /// Per specimen.
    pub experiment: Vec<PhaseValues>,
    /// When no specimen was taken to failure (see [`comparable_extent`]):
    /// the abscissa (SI) both sides are compared up to.
    pub x_limit: Option<f64>,
}

/// Specimens that all end still rising (none failed, e.g. a loading–unloading
/// series turned at several stretches) are compared with the model up to the
/// shortest one's end: a model run on to failure, or a specimen taken further,
/// has a "peak" and an energy that no other side has.
pub fn comparable_extent(curves: &[(&[f64], &[f64])]) -> Option<f64> {
    let rising = |(x, y): &(&[f64], &[f64])| crate::reduction::bulk::ends_rising(x, y);
    (!curves.is_empty() && curves.iter().all(rising))
        .then(|| curves.iter().filter_map(|(x, _)| x.last().copied()).fold(f64::INFINITY, f64::min))
}

/// A simulated curve in the quantities (SI) of the experiment it is compared with.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct ModelCurve {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

impl ModelCurve {
    pub fn phases(&self) -> Option<PhaseValues> {
        phases::measure(&self.x, &self.y)
    }

    /// The curve up to abscissa `limit` (the whole curve for `None`).
    pub fn up_to(mut self, limit: Option<f64>) -> ModelCurve {
        let n = points_up_to(&self.x, limit);
        self.x.truncate(n);
        self.y.truncate(n);
        self
    }
}

/// How many points of the abscissa `x` come before it first passes `limit` (all for `None`).
pub fn points_up_to(x: &[f64], limit: Option<f64>) -> usize {
    limit.and_then(|limit| x.iter().position(|&v| v > limit)).unwrap_or(x.len())
}

/// A run of `case` as the diagnosis compares it: up to the case's [`Case::x_limit`].
pub fn run_case(runner: &dyn Runner, case: &Case, effects: &EffectSet, seed: u64) -> anyhow::Result<ModelCurve> {
    Ok(runner.run(case, effects, seed)?.up_to(case.x_limit))
}

/// Runs `jobs` (case, effects, seed) in parallel; results in job order.
///
/// The jobs go longest first (by the runner's [`Runner::cost_hint`]), each
/// to the next free worker, so that a stage's long runs (a DCB of the case
/// study takes 36 s against 4 s for a UT) do not end up last, one at a
/// time, with the other workers idle. The order of execution changes no result.
/// After a failure no further job starts; finished runs stay in the runner's cache.
pub(super) fn run_jobs(runner: &dyn Runner, jobs: &[(&Case, &EffectSet, u64)]) -> anyhow::Result<Vec<ModelCurve>> {
    let cost = |j: usize| runner.cost_hint(jobs[j].0);
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|&a, &b| cost(b).total_cmp(&cost(a)));
    let results = crate::runs::side_by_side(rayon::current_num_threads(), &order, |j| {
        let (case, effects, seed) = jobs[j];
        run_case(runner, case, effects, seed).map_err(|e| {
            anyhow::anyhow!("{} (--test {}), effects {}, seed {seed}: {e:#}", case.name, case.test, effects.describe())
        })
    });
    // Jobs left unstarted after a failure have no result; the first error (in job order) is returned.
    results.into_iter().flatten().collect()
}

/// The simulator, as the diagnosis sees it.
pub trait Runner: Sync {
    fn run(&self, case: &Case, effects: &EffectSet, seed: u64) -> anyhow::Result<ModelCurve>;
    /// The base model's frames over the run and its scene's groups, for locating a gap.
    fn frames(&self, case: &Case, seed: u64) -> anyhow::Result<(ModelCurve, Vec<Frame>, BTreeMap<String, Vec<u32>>)>;
    /// Called as stages start and runs finish.
    fn progress(&self, _message: &str) {}
    /// Called before a batch of runs is dispatched, with the batch's distinct
    /// effect sets, on the dispatching thread: work every run of a set
    /// shares is done here, for all the sets at once.
    fn prepare(&self, _effect_sets: &[EffectSet]) -> anyhow::Result<()> {
        Ok(())
    }
    /// How long a run of `case` is expected to take, in any unit (0 when
    /// unknown): the longest runs are started first.
    fn cost_hint(&self, _case: &Case) -> f64 {
        0.0
    }
    /// Whether a run made once is kept, so that asking for it again costs
    /// nothing: then the diagnosis may start runs it reads only later.
    fn keeps_runs(&self) -> bool {
        false
    }
}

pub fn si_unit(q: Quantity) -> &'static str {
    match q {
        Quantity::Strain => "-",
        Quantity::Displacement => "m",
        Quantity::Stress => "Pa",
        Quantity::Load => "N",
        Quantity::LoadPerWidth => "N/m",
    }
}

/// The columns of a virtual test's curve that measure `x` and `y`, in SI.
pub fn model_curve(outcome: &TestOutcome, x: Quantity, y: Quantity) -> anyhow::Result<ModelCurve> {
    let headers = &outcome.curve.headers;
    let pick = |q: Quantity| -> Option<(String, f64)> {
        let find = |pred: &dyn Fn(&str) -> bool| headers.iter().find(|h| pred(h)).cloned();
        match q {
            Quantity::Strain => find(&|h| h == "eng_strain").map(|h| (h, 1.0)),
            Quantity::Displacement => find(&|h| h.ends_with("_mm") && !h.contains("stress")).map(|h| (h, 1e-3)),
            Quantity::Stress => find(&|h| h == "eng_stress_mpa" || h == "traction_mpa").map(|h| (h, 1e6)),
            Quantity::Load => find(&|h| h == "load_n").map(|h| (h, 1.0)),
            Quantity::LoadPerWidth => find(&|h| h == "load_n_per_mm").map(|h| (h, 1e3)),
        }
    };
    let column = |q: Quantity| -> anyhow::Result<Vec<f64>> {
        let (h, factor) = pick(q).ok_or_else(|| {
            anyhow::anyhow!(
                "the `{}` virtual test records no {} column (it has {}); the experiment measures {q:?}",
                outcome.test,
                si_unit(q),
                headers.join(", ")
            )
        })?;
        Ok(outcome.curve.column(&h).unwrap_or_default().iter().map(|v| v * factor).collect())
    };
    let (mut xs, mut ys) = (column(x)?, column(y)?);
    // A gauge springs back once the specimen has broken: like a lab file, the
    // curve ends where its abscissa stops growing.
    let end = xs.iter().enumerate().fold(0, |best, (i, v)| if *v > xs[best] { i } else { best });
    xs.truncate(end + 1);
    ys.truncate(end + 1);
    Ok(ModelCurve { x: xs, y: ys })
}
