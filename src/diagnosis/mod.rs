//! Sim-to-real gap diagnosis: where a calibrated model misses the
//! experiments (test × curve phase, beyond the scatter), which unmodelled
//! effect explains it, and how far that effect closes it.
//!
//! The pipeline only sees the simulator through [`Runner`], so it works with
//! any engine: the command behind `gepdem diagnose` supplies one that runs
//! the virtual tests (and caches every run so that a diagnosis resumes).
//!
//! The manifest's roles decide what each step may look at: calibration and
//! validation tests find the gaps and choose and fit the effect; held-out
//! tests enter nothing until the verdict is fixed.
//!
//! 1. base model on every test, several packing seeds → [`gaps::phase_gaps`];
//! 2. screening: every effect at its screening value, first seed, on the
//!    calibration and validation tests → [`attribution::screen`];
//! 3. confirmation of the leading candidates: their parameter fitted on those
//!    tests through a [`attribution::Surrogate`] refined by runs;
//! 4. verification at the fitted value on those tests and every seed, with a
//!    bootstrap over specimens and seeds → the ranking and the verdict;
//! 5. when the two leading candidates are both confirmed and the first leaves
//!    room, the pair fitted together ([`attribution::PairSurrogate`]) and
//!    verified the same way; it ranks first only if it closes clearly more;
//! 6. the verdict fixed, every ranked candidate on the held-out tests: the
//!    independent check, [`RankedEffect::held_out_gap_closed_fraction`];
//! 7. [`location::locate`] on the base model at the largest gap.

pub mod attribution;
mod case;
pub mod gaps;
pub mod location;
pub mod phases;
pub mod recalibration;
pub mod twin;

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;

use crate::effects::{self, Effect, EffectSet};
use crate::engine::Frame;
use crate::experiments::Role;
use attribution::{Cell, Confirmation, Screening, Surrogate};
use case::run_jobs;
pub use case::{comparable_extent, model_curve, points_up_to, run_case, si_unit, Case, ModelCurve, Runner};
use gaps::PhaseGap;
use phases::{Phase, PhaseValues, PHASES};

#[derive(Clone, Debug)]
pub struct Settings {
    /// Packing seeds of the model (its own scatter); the first is the screening seed.
    pub seeds: Vec<u64>,
    /// A gap counts when it exceeds this many combined scatters.
    pub significance: f64,
    /// Effects carried from screening to confirmation.
    pub candidates: usize,
    /// Surrogate refinements (runs on the calibration and validation tests) per candidate.
    pub refinements: usize,
    pub bootstrap: usize,
    /// Seed of the bootstrap's resampling.
    pub bootstrap_seed: u64,
    /// Judge every effect with the model recalibrated on the calibration
    /// tests ([`recalibration`]), as a lab would add it.
    pub recalibrate: bool,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            seeds: vec![1, 2, 3],
            significance: 2.0,
            candidates: 2,
            refinements: 3,
            bootstrap: 400,
            bootstrap_seed: 1,
            recalibrate: true,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct RankedEffect {
    /// One effect's name, or two joined by `+` when a pair fitted together
    /// closes clearly more than either alone (see [`PAIR_MIN_GAIN`]).
    pub effect: String,
    /// Parameter name → fitted value.
    pub parameters: BTreeMap<String, f64>,
    /// Parameter name → bootstrap standard deviation of the fitted value.
    pub parameter_uncertainty: BTreeMap<String, f64>,
    /// Parameter name → the values the fitting tests cannot tell from the
    /// fitted one ([`attribution::indistinguishable_interval`]; for a pair,
    /// with the other member held at its fitted value); an end at the
    /// parameter's range limit means the tests bound it on the other side only.
    pub parameter_interval: BTreeMap<String, [f64; 2]>,
    /// Of the significant gaps (in scatters) on the calibration and
    /// validation tests: what the verdict is decided on.
    pub gap_closed_fraction: Option<f64>,
    pub uncertainty: Option<f64>,
    /// Of the significant gaps on the held-out tests, computed once the
    /// verdict is fixed: the independent check.
    pub held_out_gap_closed_fraction: Option<f64>,
    pub held_out_uncertainty: Option<f64>,
    /// The roles of the tests that fixed the parameter, e.g. "calibration, validation".
    pub fitted_on: String,
    /// With the effect on, the factor on each calibration parameter that
    /// recalibrates the model on the calibration tests (empty when the
    /// diagnosis does not recalibrate).
    pub recalibration: BTreeMap<String, f64>,
    /// Parameter name → the values run while fitting, in order.
    pub values_run: BTreeMap<String, Vec<f64>>,
    pub gaps_after: Vec<PhaseGap>,
    #[serde(skip)]
    pub curves_after: Vec<ModelCurve>,
}

/// Joins the members' names in a pair's `effect` (and so in the verdict).
pub const PAIR_SEPARATOR: char = '+';

impl RankedEffect {
    /// The effects the entry switches on: one, or the two of a pair.
    pub fn members(&self) -> impl Iterator<Item = Result<&'static dyn Effect, effects::EffectError>> + '_ {
        self.effect.split(PAIR_SEPARATOR).map(effects::find)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub gaps: Vec<PhaseGap>,
    pub screening: Vec<Screening>,
    pub ranking: Vec<RankedEffect>,
    /// The top effect's name, or `none` when no gap exceeds the scatter or
    /// no effect is confirmed (see [`confirmed`]); the summary then says
    /// which gaps, if any, the library leaves unexplained.
    pub verdict: String,
    pub summary: String,
    /// The two leading effects fitted together, when they did not close
    /// enough more than the first alone to name both (see [`pair_preferred`]).
    pub rejected_pair: Option<RankedEffect>,
    pub location: Option<location::Location>,
    /// Effects the calibration and validation tests barely respond to: they
    /// cannot be told apart there, whatever the held-out tests show.
    pub not_identifiable: Vec<String>,
    pub seeds: Vec<u64>,
    pub significance: f64,
    #[serde(skip)]
    pub base_curves: Vec<ModelCurve>,
    #[serde(skip)]
    pub location_frame: Option<Frame>,
}

/// Screening carries an effect to confirmation only if its pattern explains
/// at least this fraction of the gaps, and at least this share of the best's.
const MIN_EXPLAINED: f64 = 0.1;
const CANDIDATE_SHARE: f64 = 0.25;
/// A confirmed effect sits at least this fraction of its range away from neutral.
const MIN_DEPARTURE: f64 = 0.02;
/// A candidate must close at least this much of the gap to be the verdict.
const MIN_GAP_CLOSED: f64 = 0.2;
/// Below this summed squared response (in scatters) on the calibration and
/// validation tests, an effect is not identifiable from them.
const MIN_RESPONSE: f64 = 1.0;

/// A pair names both effects only if it closes at least this much more of
/// the gaps than the better of the two alone, beyond twice the combined
/// uncertainty: a second parameter always fits some of the scatter.
pub const PAIR_MIN_GAIN: f64 = 0.1;

/// An effect (or each member of a pair) is confirmed when it closes at least
/// `MIN_GAP_CLOSED` of the gaps, by more than twice its bootstrap
/// uncertainty, at a value that is not the neutral one: a spurious gap in the
/// scatter's tail is fitted by a token amount of some effect, closing little
/// and uncertainly.
pub fn confirmed(r: &RankedEffect) -> bool {
    let Some(closed) = r.gap_closed_fraction else { return false };
    let off_neutral = r.members().all(|e| {
        e.is_ok_and(|e| {
            let p = e.parameter();
            r.parameters.get(p.name).is_some_and(|v| (v - p.neutral).abs() >= MIN_DEPARTURE * (p.max - p.min))
        })
    });
    closed >= MIN_GAP_CLOSED && closed > 2.0 * r.uncertainty.unwrap_or(0.0) && off_neutral
}

/// Whether `pair` should rank above `single`, the better of its members alone.
pub fn pair_preferred(pair: &RankedEffect, single: &RankedEffect) -> bool {
    let (Some(p), Some(q)) = (pair.gap_closed_fraction, single.gap_closed_fraction) else { return false };
    let combined = pair.uncertainty.unwrap_or(0.0).hypot(single.uncertainty.unwrap_or(0.0));
    confirmed(pair) && p - q >= PAIR_MIN_GAIN && p - q > 2.0 * combined
}

/// Runs `jobs` (case index, effects, seed) in parallel, each effect set
/// prepared first ([`Runner::prepare`]); results in job order.
fn run_all(cases: &[Case], runner: &dyn Runner, jobs: &[(usize, EffectSet, u64)]) -> anyhow::Result<Vec<ModelCurve>> {
    let mut sets: Vec<EffectSet> = vec![];
    for (_, effects, _) in jobs {
        if !sets.iter().any(|s| s.cache_key() == effects.cache_key()) {
            sets.push(effects.clone());
        }
    }
    runner.prepare(&sets)?;
    let jobs: Vec<(&Case, &EffectSet, u64)> = jobs.iter().map(|(k, e, seed)| (&cases[*k], e, *seed)).collect();
    run_jobs(runner, &jobs)
}

/// The phase value of `curve` in cell `phase`, if measurable.
fn value(curve: &ModelCurve, phase: Phase) -> Option<f64> {
    curve.phases().and_then(|p| p.get(phase))
}

/// The cases the diagnosis may look at before its verdict: calibration and validation tests.
fn seen_cases(cases: &[Case]) -> Vec<usize> {
    (0..cases.len()).filter(|&k| cases[k].role.seen_before_verdict()).collect()
}

/// Runs `set` on `which` cases with the first seed; one curve per case
/// (empty for the others).
fn runs_on(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    which: &[usize],
    set: &EffectSet,
) -> anyhow::Result<Vec<ModelCurve>> {
    let jobs: Vec<_> = which.iter().map(|&k| (k, set.clone(), s.seeds[0])).collect();
    let mut by_case = vec![ModelCurve::default(); cases.len()];
    for (&k, r) in which.iter().zip(run_all(cases, runner, &jobs)?) {
        by_case[k] = r;
    }
    Ok(by_case)
}

/// The largest significant gap, tests seen before the verdict first.
fn largest_gap(gaps: &[PhaseGap]) -> Option<&PhaseGap> {
    gaps.iter().filter(|g| g.significant && g.z.is_some()).max_by(|a, b| {
        let key = |g: &PhaseGap| (g.role.seen_before_verdict(), g.z.unwrap().abs());
        key(a).partial_cmp(&key(b)).unwrap_or(std::cmp::Ordering::Equal)
    })
}

pub fn diagnose(cases: &[Case], runner: &dyn Runner, s: &Settings) -> anyhow::Result<Diagnosis> {
    anyhow::ensure!(!s.seeds.is_empty(), "the diagnosis needs at least one packing seed");
    let recalibrating = if s.recalibrate { recalibration::Recalibrating::new(runner, cases, s.seeds[0]) } else { None };
    let runner: &dyn Runner = match &recalibrating {
        Some(r) => r,
        None => runner,
    };
    let seeds = &s.seeds;
    runner.progress(&format!("base model: {} tests × {} seeds", cases.len(), seeds.len()));
    // One batch, ordered by the runner's estimates: a batch per seed would
    // leave all but one worker idle while each batch's longest run finishes.
    let jobs: Vec<_> =
        (0..cases.len()).flat_map(|k| seeds.iter().map(move |&seed| (k, EffectSet::none(), seed))).collect();
    let base_runs = run_all(cases, runner, &jobs)?;
    let base: Vec<&[ModelCurve]> = base_runs.chunks(seeds.len()).collect();
    let base_phases: Vec<Vec<PhaseValues>> =
        base.iter().map(|runs| runs.iter().filter_map(ModelCurve::phases).collect()).collect();
    let gaps: Vec<PhaseGap> = cases
        .iter()
        .zip(&base_phases)
        .flat_map(|(c, m)| {
            let units = (si_unit(c.x_quantity), si_unit(c.y_quantity));
            gaps::phase_gaps(&c.name, c.role, units, &c.experiment, m, s.significance)
        })
        .collect();
    let cells = cells_of(cases, &base, &gaps, s.significance);
    let seen = seen_cases(cases);
    let mut d = Diagnosis {
        gaps,
        screening: vec![],
        ranking: vec![],
        verdict: "none".into(),
        summary: String::new(),
        rejected_pair: None,
        location: None,
        not_identifiable: vec![],
        seeds: seeds.clone(),
        significance: s.significance,
        base_curves: base.iter().map(|r| r[0].clone()).collect(),
        location_frame: None,
    };
    if !d.gaps.iter().any(|g| g.significant && g.role.seen_before_verdict()) {
        let held_out = d.gaps.iter().filter(|g| g.significant).count();
        d.summary = if held_out == 0 {
            format!("no gap exceeds {} times the scatter on any test: verdict none", s.significance)
        } else {
            format!(
                "no gap exceeds {} times the scatter on the calibration and validation tests; {held_out} on the \
                 held-out tests, which the diagnosis may not look at before its verdict (give a validation test \
                 that shows them): verdict none",
                s.significance
            )
        };
        return Ok(d);
    }

    // Where: the largest significant gap, on the base model's run with
    // frames. It depends on the base model's gaps alone, so with more than
    // one worker it runs beside everything else, on a thread of its own that
    // fills the cores a batch's last runs leave idle.
    let located = largest_gap(&d.gaps).cloned().map(|g| {
        let k = cases.iter().position(|c| c.name == g.test).expect("gap of a case");
        (g, k)
    });
    let beside = rayon::current_num_threads() > 1;
    std::thread::scope(|scope| {
        let location_run = located.as_ref().filter(|_| beside).map(|(g, k)| {
            runner.progress(&format!("locating the {} gap of {} (beside the rest)", g.phase.words(), g.test));
            let k = *k;
            scope.spawn(move || runner.frames(&cases[k], seeds[0]))
        });
        attribute(cases, runner, s, &recalibrating, &cells, &base, &seen, &mut d)?;
        if let Some((g, k)) = located {
            let (curve, frames, groups) = match location_run {
                Some(run) => {
                    run.join().map_err(|_| anyhow::anyhow!("the run that locates the largest gap panicked"))??
                }
                None => {
                    runner.progress(&format!("locating the {} gap of {}", g.phase.words(), g.test));
                    runner.frames(&cases[k], seeds[0])?
                }
            };
            let curve = curve.up_to(cases[k].x_limit);
            let at = curve.phases().map(|p| p.at_x[g.phase as usize] + p.toe);
            if let Some(frame) = at.and_then(|at| frame_at(&curve, &frames, &groups, at)) {
                d.location = Some(location::locate(frame, &groups, &cases[k].name, g.phase.words()));
                d.location_frame = Some(frame.clone());
            }
        }
        Ok(d)
    })
}

/// Screening, confirmation, verification and the held-out check: `d`'s
/// screening, ranking, verdict and summary.
#[allow(clippy::too_many_arguments)]
fn attribute(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    recalibrating: &Option<recalibration::Recalibrating>,
    cells: &[Cell],
    base: &[&[ModelCurve]],
    seen: &[usize],
    d: &mut Diagnosis,
) -> anyhow::Result<()> {
    let seeds = &s.seeds;
    // The model recalibrated with no effect: what every effect's change is
    // measured from in screening, and its surrogates' neutral point.
    let neutral = match recalibrating {
        Some(_) => {
            runner.progress("recalibrating the model on the calibration tests");
            let first = effects::REGISTRY[0];
            let by_case = runs_on(cases, runner, s, seen, &single(first, first.parameter().neutral)?)?;
            deltas_where(cells, base, &by_case, |c| !c.held_out)
        }
        None => cells.iter().map(|c| (!c.held_out).then_some(0.0)).collect::<Vec<Option<f64>>>(),
    };
    runner.progress(&format!("screening {} effects", effects::REGISTRY.len()));
    let jobs: Vec<_> = effects::REGISTRY
        .iter()
        .flat_map(|e| {
            let set = EffectSet::single(*e, e.parameter().screening);
            seen.iter().map(move |&k| (k, set.clone(), seeds[0]))
        })
        .collect();
    let screening_runs = run_all(cases, runner, &jobs)?;
    let mut screened: Vec<(Screening, &'static dyn Effect, Vec<Option<f64>>)> = effects::REGISTRY
        .iter()
        .zip(screening_runs.chunks(seen.len()))
        .map(|(e, runs)| {
            let mut by_case = vec![ModelCurve::default(); cases.len()];
            for (&k, r) in seen.iter().zip(runs) {
                by_case[k] = r.clone();
            }
            let delta = deltas_where(cells, base, &by_case, |c| !c.held_out);
            let pattern: Vec<Option<f64>> =
                delta.iter().zip(&neutral).map(|(d, n)| d.zip(*n).map(|(d, n)| d - n)).collect();
            (attribution::screen(e.name(), cells, &pattern), *e, delta)
        })
        .collect();
    screened.sort_by(|a, b| b.0.explained_fraction.total_cmp(&a.0.explained_fraction));
    d.screening = screened.iter().map(|s| s.0.clone()).collect();
    d.not_identifiable =
        screened.iter().filter(|s| s.0.response < MIN_RESPONSE).map(|s| s.1.name().to_string()).collect();

    let best = screened.first().map_or(0.0, |s| s.0.explained_fraction);
    let leading = screened.iter().filter(|c| {
        c.0.scale > 0.0
            && c.0.response >= MIN_RESPONSE
            && c.0.explained_fraction >= MIN_EXPLAINED.max(CANDIDATE_SHARE * best)
    });
    let chosen: Vec<_> = leading.take(s.candidates).collect();
    for (screening, effect, _) in &chosen {
        runner.progress(&format!(
            "confirming {} (explains {:.0} % in screening)",
            effect.name(),
            100.0 * screening.explained_fraction
        ));
    }
    // The candidates side by side: each fit is a chain of small batches, and
    // one candidate's runs fill the cores the other's leave idle. On one
    // worker, one after the other: a worker waiting on a run would otherwise
    // start the other candidate and run two at once.
    let fit = |(_, effect, delta): &&(Screening, &'static dyn Effect, Vec<Option<f64>>)| {
        confirm(cases, runner, s, cells, base, *effect, &neutral, delta)
    };
    let mut fitted: Vec<Fitted> = if rayon::current_num_threads() > 1 {
        chosen.par_iter().map(fit).collect::<anyhow::Result<_>>()?
    } else {
        chosen.iter().map(fit).collect::<anyhow::Result<_>>()?
    };
    let closed = |r: &RankedEffect| r.gap_closed_fraction.unwrap_or(f64::NEG_INFINITY);
    fitted.sort_by(|a, b| closed(&b.ranked).total_cmp(&closed(&a.ranked)));
    // Two effects may be at work: when the two leading ones are each
    // confirmed and the first leaves room, they are fitted together.
    let pair = match fitted.as_slice() {
        [first, second, ..]
            if confirmed(&first.ranked)
                && confirmed(&second.ranked)
                && closed(&first.ranked) <= 1.0 - PAIR_MIN_GAIN =>
        {
            runner.progress(&format!("fitting {} and {} together", first.effect.name(), second.effect.name()));
            Some(confirm_pair(cases, runner, s, cells, base, &neutral, [first, second])?)
        }
        _ => None,
    };
    d.ranking = fitted.into_iter().map(|f| f.ranked).collect();
    if let Some(pair) = pair {
        if pair_preferred(&pair, &d.ranking[0]) {
            d.ranking.insert(0, pair);
        } else {
            d.rejected_pair = Some(pair);
        }
    }
    d.verdict = match d.ranking.first() {
        Some(top) if confirmed(top) => top.effect.clone(),
        _ => "none".into(),
    };

    // The verdict is fixed: only now are the held-out tests run with each candidate.
    let mut candidates: Vec<&mut RankedEffect> = d.ranking.iter_mut().chain(d.rejected_pair.as_mut()).collect();
    held_out_checks(cases, runner, s, cells, &mut candidates)?;
    for r in candidates {
        if let Some(re) = recalibrating {
            r.recalibration = re.describe(&effect_set(r)?).unwrap_or_default();
        }
    }
    d.summary = summary(d);

    Ok(())
}

/// The frame of the run nearest the abscissa `at`: frames and curve share
/// time, and only frames of the test's own scene count (a joint test may run
/// an interlaminar model first).
fn frame_at<'a>(
    curve: &ModelCurve,
    frames: &'a [Frame],
    groups: &BTreeMap<String, Vec<u32>>,
    at: f64,
) -> Option<&'a Frame> {
    let particles = groups.values().flatten().map(|&i| i as usize + 1).max()?;
    let own: Vec<&Frame> = frames.iter().filter(|f| f.position_m.len() >= particles).collect();
    let n = curve.x.len();
    if own.is_empty() || n == 0 {
        return None;
    }
    // The fraction of the run at which the curve first reaches `at`.
    let i = curve.x.iter().position(|&v| v >= at).unwrap_or(n - 1);
    let fraction = i as f64 / (n - 1).max(1) as f64;
    Some(own[((fraction * (own.len() - 1) as f64).round() as usize).min(own.len() - 1)])
}

/// The calibration test whose residual `cases[k]` inherits: one of the same
/// virtual test and specimen (parameters equal once the loading speeds are
/// set aside), differing only in rate.
fn reference_case(cases: &[Case], k: usize) -> Option<usize> {
    let unspeeded = |c: &Case| {
        let mut p = c.parameters.clone();
        p.ut.grip_speed_m_s = 0.0;
        p.joint.load_speed_m_s = 0.0;
        p
    };
    let own = unspeeded(&cases[k]);
    (cases[k].role != Role::Calibration)
        .then(|| {
            (0..cases.len()).find(|&r| {
                r != k
                    && cases[r].role == Role::Calibration
                    && cases[r].test == cases[k].test
                    && unspeeded(&cases[r]) == own
            })
        })
        .flatten()
}

/// Attribution cells: test × phase where the experiment and every seed of
/// the model have a value; a test with a calibration test of its kind
/// ([`reference_case`]) is judged on what it adds to that test's residual.
fn cells_of(cases: &[Case], base: &[&[ModelCurve]], gaps: &[PhaseGap], significance: f64) -> Vec<Cell> {
    let mut cells = vec![];
    for (k, case) in cases.iter().enumerate() {
        for &phase in &PHASES {
            let experiment: Vec<f64> = case.experiment.iter().filter_map(|p| p.get(phase)).collect();
            let model: Vec<Option<f64>> = base[k].iter().map(|c| value(c, phase)).collect();
            let g = gaps.iter().find(|g| g.test == case.name && g.phase == phase);
            let (Some(g), false) = (g, experiment.is_empty()) else { continue };
            let (Some(scatter), true) = (g.scatter, model.iter().all(Option::is_some)) else { continue };
            cells.push(Cell {
                case: k,
                phase,
                held_out: !case.role.seen_before_verdict(),
                reference: None,
                is_reference: false,
                experiment,
                base: model.into_iter().flatten().collect(),
                scatter,
                significant: g.significant,
            });
        }
    }
    for i in 0..cells.len() {
        let Some(r) = reference_case(cases, cells[i].case) else { continue };
        let Some(j) = cells.iter().position(|c| c.case == r && c.phase == cells[i].phase) else { continue };
        let residual = attribution::mean(&cells[j].experiment) - attribution::mean(&cells[j].base);
        let scatter = cells[i].scatter.hypot(cells[j].scatter);
        let c = &mut cells[i];
        c.experiment.iter_mut().for_each(|v| *v -= residual);
        c.scatter = scatter;
        c.reference = Some(j);
        c.significant = c.z().abs() > significance;
        cells[j].is_reference = true;
    }
    cells
}

/// Per cell: the change from the base's first seed to `runs` (one per case,
/// same seed), less its reference cell's change.
fn deltas(cells: &[Cell], base: &[&[ModelCurve]], runs: &[ModelCurve]) -> Vec<Option<f64>> {
    let raw: Vec<Option<f64>> = cells
        .iter()
        .map(|c| value(&runs[c.case], c.phase).map(|v| v - value(&base[c.case][0], c.phase).unwrap_or(v)))
        .collect();
    cells
        .iter()
        .zip(&raw)
        .map(|(c, d)| match c.reference {
            Some(j) => d.zip(raw[j]).map(|(d, r)| d - r),
            None => *d,
        })
        .collect()
}

/// [`deltas`] on the cells `keep` takes, `None` on the others.
fn deltas_where(
    cells: &[Cell],
    base: &[&[ModelCurve]],
    runs: &[ModelCurve],
    keep: impl Fn(&Cell) -> bool,
) -> Vec<Option<f64>> {
    cells.iter().zip(deltas(cells, base, runs)).map(|(c, d)| if keep(c) { d } else { None }).collect()
}

/// A confirmed single effect, with what fitting it in a pair reuses.
struct Fitted {
    effect: &'static dyn Effect,
    surrogate: Surrogate,
    ranked: RankedEffect,
}

/// Only the cells of tests seen before the verdict fit an effect (a
/// calibration residual carried to other tests is not fitted itself).
fn fitting_cell(c: &Cell) -> bool {
    !c.held_out && !c.is_reference
}

/// Runs `set` on the calibration and validation tests (first seed) and
/// returns each cell's change from the base; `None` on held-out cells.
fn fitting_deltas(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    cells: &[Cell],
    base: &[&[ModelCurve]],
    set: &EffectSet,
) -> anyhow::Result<Vec<Option<f64>>> {
    let by_case = runs_on(cases, runner, s, &seen_cases(cases), set)?;
    Ok(deltas_where(cells, base, &by_case, fitting_cell))
}

/// Per case, the curves of `set` on every seed (empty for cases not in `which`).
fn runs_on_every_seed(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    which: &[usize],
    set: &EffectSet,
) -> anyhow::Result<Vec<Vec<ModelCurve>>> {
    let mut of_sets = runs_of_sets_on_every_seed(cases, runner, s, which, std::slice::from_ref(set))?;
    Ok(of_sets.remove(0))
}

/// [`runs_on_every_seed`] for each of `sets`, every set's runs in one batch:
/// none depends on another's.
fn runs_of_sets_on_every_seed(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    which: &[usize],
    sets: &[EffectSet],
) -> anyhow::Result<Vec<Vec<Vec<ModelCurve>>>> {
    let jobs: Vec<_> = sets
        .iter()
        .flat_map(|set| which.iter().flat_map(move |&k| s.seeds.iter().map(move |&seed| (k, set.clone(), seed))))
        .collect();
    let runs = run_all(cases, runner, &jobs)?;
    Ok(runs
        .chunks(which.len() * s.seeds.len())
        .map(|of_set| {
            let mut by_case = vec![vec![]; cases.len()];
            for (&k, chunk) in which.iter().zip(of_set.chunks(s.seeds.len())) {
                by_case[k] = chunk.to_vec();
            }
            by_case
        })
        .collect())
}

/// Per cell, its phase value on every seed of `after` (empty unless every
/// seed reached it); a cell with a reference is less the reference's change
/// from the base, seed by seed.
fn after_cells(cells: &[Cell], after: &[Vec<ModelCurve>], seeds: usize) -> Vec<Vec<f64>> {
    let raw: Vec<Vec<f64>> = cells
        .iter()
        .map(|c| after[c.case].iter().filter_map(|r| value(r, c.phase)).collect::<Vec<f64>>())
        .map(|v| if v.len() == seeds { v } else { vec![] })
        .collect();
    cells
        .iter()
        .zip(&raw)
        .map(|(c, v)| match c.reference {
            Some(j) if raw[j].len() == v.len() && cells[j].base.len() == v.len() => {
                (0..v.len()).map(|s| v[s] - raw[j][s] + cells[j].base[s]).collect()
            }
            Some(_) => vec![],
            None => v.clone(),
        })
        .collect()
}

/// The gaps of the cases in `which` with the model `after`.
fn gaps_after(cases: &[Case], s: &Settings, after: &[Vec<ModelCurve>], which: &[usize]) -> Vec<PhaseGap> {
    which
        .iter()
        .flat_map(|&k| {
            let c = &cases[k];
            let m: Vec<PhaseValues> = after[k].iter().filter_map(ModelCurve::phases).collect();
            let units = (si_unit(c.x_quantity), si_unit(c.y_quantity));
            gaps::phase_gaps(&c.name, c.role, units, &c.experiment, &m, s.significance)
        })
        .collect()
}

/// A fitted candidate on the calibration and validation tests and every
/// seed: its gaps, curves, and the bootstrap of its fitted values and of the
/// gap it closes.
struct Verified {
    confirmation: Confirmation,
    gaps_after: Vec<PhaseGap>,
    curves_after: Vec<ModelCurve>,
}

fn verify(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    cells: &[Cell],
    set: &EffectSet,
    refit: &dyn Fn(&[f64], &[f64]) -> Vec<f64>,
) -> anyhow::Result<Verified> {
    runner.progress(&format!("verifying {} on the calibration and validation tests", set.describe()));
    let seen = seen_cases(cases);
    // Every verified set is checked on the held-out tests once the verdict
    // is fixed. With a runner that keeps its runs, those runs go into this
    // batch to fill the cores the verification leaves idle, and their curves
    // are dropped here unread: the check reads them from the runner after
    // the verdict.
    let ahead: Vec<usize> =
        if runner.keeps_runs() { (0..cases.len()).filter(|k| !seen.contains(k)).collect() } else { vec![] };
    let batch: Vec<usize> = seen.iter().chain(&ahead).copied().collect();
    let mut after = runs_on_every_seed(cases, runner, s, &batch, set)?;
    for &k in &ahead {
        after[k].clear();
    }
    let values = after_cells(cells, &after, s.seeds.len());
    let confirmation = attribution::bootstrap(cells, &values, refit, fitting_cell, s.bootstrap, s.bootstrap_seed);
    Ok(Verified {
        confirmation,
        gaps_after: gaps_after(cases, s, &after, &seen),
        curves_after: after.iter().map(|r| r.first().cloned().unwrap_or_default()).collect(),
    })
}

/// The effects a ranking entry switches on, at its fitted values.
fn effect_set(r: &RankedEffect) -> anyhow::Result<EffectSet> {
    let mut set = EffectSet::none();
    for e in r.members() {
        let e = e?;
        set.push(e, r.parameters[e.parameter().name])?;
    }
    Ok(set)
}

/// The independent check, once the verdict is fixed: each candidate at its
/// fitted value on the held-out tests, every seed, and the share of their
/// gaps it closes (bootstrapped over their specimens and seeds).
fn held_out_checks(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    cells: &[Cell],
    candidates: &mut [&mut RankedEffect],
) -> anyhow::Result<()> {
    let held: Vec<usize> = (0..cases.len()).filter(|&k| !cases[k].role.seen_before_verdict()).collect();
    if held.is_empty() || candidates.is_empty() {
        return Ok(());
    }
    let sets: Vec<EffectSet> = candidates.iter().map(|r| effect_set(r)).collect::<anyhow::Result<_>>()?;
    let named: Vec<String> = sets.iter().map(EffectSet::describe).collect();
    runner.progress(&format!("checking {} on the held-out tests", named.join("; ")));
    // Their reference calibration tests too (already run, so cached): a held-out
    // test of a calibration test's kind is judged against its residual.
    let mut with_references = held.clone();
    for c in cells.iter().filter(|c| c.held_out) {
        if let Some(j) = c.reference {
            if !with_references.contains(&cells[j].case) {
                with_references.push(cells[j].case);
            }
        }
    }
    let of_sets = runs_of_sets_on_every_seed(cases, runner, s, &with_references, &sets)?;
    for (r, after) in candidates.iter_mut().zip(of_sets) {
        let values = after_cells(cells, &after, s.seeds.len());
        let check =
            attribution::bootstrap(cells, &values, &|_, _| vec![], |c| c.held_out, s.bootstrap, s.bootstrap_seed);
        r.held_out_gap_closed_fraction = check.gap_closed_fraction;
        r.held_out_uncertainty = check.uncertainty;
        r.gaps_after.extend(gaps_after(cases, s, &after, &held));
        let order = |g: &PhaseGap| cases.iter().position(|c| c.name == g.test);
        r.gaps_after.sort_by_key(order);
        for &k in &held {
            r.curves_after[k] = after[k].first().cloned().unwrap_or_default();
        }
    }
    Ok(())
}

/// The roles of the tests an effect is fitted on, e.g. "calibration, validation".
fn fitting_roles(cases: &[Case]) -> String {
    let mut roles: Vec<String> = vec![];
    for c in cases.iter().filter(|c| c.role.seen_before_verdict()) {
        if !roles.contains(&c.role.to_string()) {
            roles.push(c.role.to_string());
        }
    }
    roles.join(", ")
}

/// The ranking entry of `members` (effect, fitted value, interval, values run) once verified.
fn ranked(members: &[(&'static dyn Effect, f64, [f64; 2], Vec<f64>)], fitted_on: String, v: Verified) -> RankedEffect {
    let name = |i: usize| members[i].0.parameter().name.to_string();
    let per_member = |f: &dyn Fn(usize) -> f64| (0..members.len()).map(|i| (name(i), f(i))).collect();
    let c = v.confirmation;
    RankedEffect {
        effect: members.iter().map(|m| m.0.name()).collect::<Vec<_>>().join(&PAIR_SEPARATOR.to_string()),
        parameters: per_member(&|i| members[i].1),
        parameter_uncertainty: per_member(&|i| c.value_uncertainties[i]),
        parameter_interval: (0..members.len()).map(|i| (name(i), members[i].2)).collect(),
        gap_closed_fraction: c.gap_closed_fraction,
        uncertainty: c.uncertainty,
        held_out_gap_closed_fraction: None,
        held_out_uncertainty: None,
        fitted_on,
        recalibration: BTreeMap::new(),
        values_run: (0..members.len()).map(|i| (name(i), members[i].3.clone())).collect(),
        gaps_after: v.gaps_after,
        curves_after: v.curves_after,
    }
}

#[allow(clippy::too_many_arguments)]
fn confirm(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    cells: &[Cell],
    base: &[&[ModelCurve]],
    effect: &'static dyn Effect,
    neutral: &[Option<f64>],
    screening_delta: &[Option<f64>],
) -> anyhow::Result<Fitted> {
    let p = effect.parameter();
    let range = (p.min, p.max);
    // Its neutral point is the recalibrated base (zero change without recalibration).
    let mut surrogate = Surrogate { points: vec![(p.neutral, neutral.to_vec())] };
    surrogate.add(p.screening, screening_delta.to_vec());
    let (e, b) = attribution::cell_means(cells);
    let mut values_run = vec![p.screening];
    // The first refinement runs halfway from neutral to the screening value:
    // responses that saturate (or set in late) are curved there, and a
    // straight line from neutral to the screening value would misplace a
    // magnitude below it, with every later refinement starting from there.
    let halfway = 0.5 * (p.neutral + p.screening);
    for refinement in 0..s.refinements + 1 {
        let v = if refinement == 0 {
            halfway
        } else {
            // A proposal past every run is bracketed first. Converged when the
            // surrogate's best value was run already (to 1 % of the range); only
            // a proposal that still moves is checked for creeping.
            let proposed = attribution::fit(&surrogate, cells, &e, &b, range, fitting_cell);
            if let Some(probe) = attribution::bracketing_probe(&surrogate, proposed, p.neutral, range) {
                probe
            } else if surrogate.points.iter().any(|(u, _)| (u - proposed).abs() <= 0.01 * (range.1 - range.0)) {
                break;
            } else {
                attribution::unstuck(&surrogate, proposed, *values_run.last().unwrap())
            }
        };
        let delta = fitting_deltas(cases, runner, s, cells, base, &single(effect, v)?)?;
        surrogate.add(v, delta);
        values_run.push(v);
    }
    let fitted = attribution::fit(&surrogate, cells, &e, &b, range, fitting_cell);
    let (lo, hi) = attribution::indistinguishable_interval(&surrogate, cells, &e, &b, range, fitting_cell);
    values_run.push(fitted);
    let refit = |e: &[f64], b: &[f64]| vec![attribution::fit(&surrogate, cells, e, b, range, fitting_cell)];
    let verified = verify(cases, runner, s, cells, &single(effect, fitted)?, &refit)?;
    let ranked = ranked(&[(effect, fitted, [lo, hi], values_run)], fitting_roles(cases), verified);
    Ok(Fitted { effect, surrogate, ranked })
}

/// Refinement runs (calibration and validation tests, first seed) when two effects are fitted together.
const PAIR_REFINEMENTS: usize = 3;

/// The two leading confirmed effects fitted together through a
/// [`attribution::PairSurrogate`] built from their single-effect runs and
/// corrected by runs of the pair.
fn confirm_pair(
    cases: &[Case],
    runner: &dyn Runner,
    s: &Settings,
    cells: &[Cell],
    base: &[&[ModelCurve]],
    neutral: &[Option<f64>],
    members: [&Fitted; 2],
) -> anyhow::Result<RankedEffect> {
    let ranges = members.map(|m| (m.effect.parameter().min, m.effect.parameter().max));
    let (e, b) = attribution::cell_means(cells);
    let mut pair = attribution::PairSurrogate::new(&members[0].surrogate, &members[1].surrogate, cells.len());
    // Each member's surrogate carries the recalibration's own change once: the pair counts it once.
    pair.shared = neutral.iter().map(|n| n.unwrap_or(0.0)).collect();
    let pair_set = |v: [f64; 2]| -> anyhow::Result<EffectSet> {
        let mut set = single(members[0].effect, v[0])?;
        set.push(members[1].effect, v[1])?;
        Ok(set)
    };
    // From the better member's own fit and the other at neutral, the sweeps
    // can only lower the surrogate's misfit: starting both at their single
    // values would count a shared part of the gaps twice (large-strain
    // stiffening and strain rate both stiffen the UT curve; started there, the
    // pair closed 4 % against 76 % for stiffening alone).
    let start =
        [members[0].ranked.parameters[members[0].effect.parameter().name], members[1].effect.parameter().neutral];
    let mut runs: Vec<[f64; 2]> = vec![];
    for _ in 0..PAIR_REFINEMENTS {
        let proposed = pair.fit(cells, &e, &b, ranges, start, fitting_cell);
        let close = |r: &[f64; 2]| (0..2).all(|m| (r[m] - proposed[m]).abs() <= 0.01 * (ranges[m].1 - ranges[m].0));
        if runs.iter().any(close) {
            break;
        }
        let delta = fitting_deltas(cases, runner, s, cells, base, &pair_set(proposed)?)?;
        pair.measured(proposed, &delta);
        runs.push(proposed);
    }
    let fitted = pair.fit(cells, &e, &b, ranges, start, fitting_cell);
    let intervals = pair.intervals(cells, &e, &b, ranges, fitted, fitting_cell);
    let refit = |e: &[f64], b: &[f64]| pair.fit(cells, e, b, ranges, fitted, fitting_cell).to_vec();
    let verified = verify(cases, runner, s, cells, &pair_set(fitted)?, &refit)?;
    let member = |m: usize| {
        let mut run: Vec<f64> = runs.iter().map(|r| r[m]).collect();
        run.push(fitted[m]);
        (members[m].effect, fitted[m], [intervals[m].0, intervals[m].1], run)
    };
    Ok(ranked(&[member(0), member(1)], fitting_roles(cases), verified))
}

/// "at least 7.8: the tests cannot tell larger values apart", when the
/// indistinguishable interval runs to one end of the parameter's range.
fn one_sided_bound(r: &RankedEffect) -> Option<String> {
    let bounds: Vec<String> = r
        .members()
        .filter_map(|e| {
            let p = e.ok()?.parameter();
            let [lo, hi] = *r.parameter_interval.get(p.name)?;
            if hi >= p.max && lo > p.min {
                Some(format!("{} at least {lo:.3}: the fitting tests cannot tell larger values apart", p.name))
            } else if lo <= p.min && hi < p.max {
                Some(format!("{} at most {hi:.3}: the fitting tests cannot tell smaller values apart", p.name))
            } else {
                None
            }
        })
        .collect();
    (!bounds.is_empty()).then(|| bounds.join("; "))
}

fn single(effect: &'static dyn Effect, value: f64) -> anyhow::Result<EffectSet> {
    let mut set = EffectSet::none();
    set.push(effect, value)?;
    Ok(set)
}

/// "compression_stiffening closes 78 % ± 6 % of the enf post-peak softening gap; ..."
fn summary(d: &Diagnosis) -> String {
    let flagged: Vec<&PhaseGap> = d.gaps.iter().filter(|g| g.significant).collect();
    let worst = largest_gap(&d.gaps);
    let mut parts: Vec<String> = vec![];
    let pct = |f: Option<f64>, u: Option<f64>| match (f, u) {
        (Some(f), Some(u)) => format!("{:.0} % ± {:.0} %", 100.0 * f, 100.0 * u),
        (Some(f), None) => format!("{:.0} %", 100.0 * f),
        _ => "none".into(),
    };
    for (k, r) in d.ranking.iter().enumerate() {
        let values: Vec<String> = r.parameters.iter().map(|(n, v)| format!("{n} = {v:.3}")).collect();
        let values = values.join(", ");
        if k == 0 {
            let place = worst.map_or(String::new(), |g| format!(" (largest: {} {})", g.test, g.phase.words()));
            let bound = one_sided_bound(r).map_or(String::new(), |b| format!("; {b}"));
            parts.push(format!(
                "{} ({values}{bound}) closes {} of the gaps beyond the scatter on the {} tests{place}; once that \
                 verdict was fixed, {} on the held-out tests",
                r.effect,
                pct(r.gap_closed_fraction, r.uncertainty),
                r.fitted_on,
                pct(r.held_out_gap_closed_fraction, r.held_out_uncertainty)
            ));
        } else {
            parts.push(format!("{} {}", r.effect, pct(r.gap_closed_fraction, r.uncertainty)));
        }
    }
    if let Some(r) = &d.rejected_pair {
        parts.push(format!(
            "{} fitted together close {}, not {:.0} % more than the first alone beyond their uncertainty: one effect is named",
            r.effect.replace(PAIR_SEPARATOR, " and "),
            pct(r.gap_closed_fraction, r.uncertainty),
            100.0 * PAIR_MIN_GAIN
        ));
    }
    let singles = d.ranking.iter().filter(|r| r.members().count() == 1).count();
    let others = d.screening.len().saturating_sub(singles);
    let unmatched = others.saturating_sub(d.not_identifiable.len());
    if unmatched > 0 {
        let effects = if unmatched == 1 { "effect does" } else { "effects do" };
        parts.push(format!("{unmatched} {effects} not match the pattern in screening"));
    }
    if !d.not_identifiable.is_empty() {
        parts.push(format!(
            "not identifiable from these tests (the calibration and validation tests barely respond to them): {}",
            d.not_identifiable.join(", ")
        ));
    }
    if d.verdict == "none" {
        parts.push("no effect is confirmed (closing ≥ 20 % of the gaps, beyond twice its uncertainty, away from neutral): the library leaves these gaps unexplained".into());
    }
    format!("{} gaps beyond {} scatters; {}; verdict: {}", flagged.len(), d.significance, parts.join("; "), d.verdict)
}
