//! Gene expression programming (Ferreira), one concept per file:
//! * [`symbols`]: the protected function set and the symbols of a gene;
//! * [`karva`]: reading a gene's K-expression into a tree and evaluating it;
//! * [`chromosome`]: multigenic chromosomes with GEP-RNC constants;
//! * [`operators`]: mutation, transposition and recombination;
//! * [`search`]: one evolutionary run (roulette with elitism);
//! * [`constants`]: Levenberg–Marquardt refinement of constants;
//! * [`fitness`]: RMSE, R² and linear scaling;
//! * [`expr`]: the found model as an expression: simplification and exports.
//!
//! This file is the small user-facing API: [`Settings`] (with presets) and [`fit`].

pub mod benchmarks;
pub mod chromosome;
pub mod constants;
pub mod expr;
pub mod fitness;
pub mod karva;
pub mod operators;
pub mod search;
pub mod symbols;

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use chromosome::Layout;
use expr::Expr;
use operators::Rates;
use search::{Problem, RunSettings};
use symbols::Function;

/// A regression's whole configuration; presets fill it, the user may override parts.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Settings {
    pub preset: String,
    pub population: usize,
    pub head: usize,
    pub genes: usize,
    pub functions: Vec<Function>,
    pub linking: Function,
    pub constants_per_gene: usize,
    pub constant_range: (f64, f64),
    pub rates: Rates,
    /// Generation cap of each run.
    pub generations: usize,
    /// Independent runs, spread over the threads.
    pub runs: usize,
    pub linear_scaling: bool,
    pub optimise_every: usize,
    /// Exponent of the roulette fitness 1000/(1 + RMSE/σ)^p (Ferreira: 1).
    pub selection_pressure: f64,
    pub seed: u64,
    /// Wall-time budget for all runs together; `None` stops on generations only (deterministic).
    pub seconds: Option<f64>,
}

pub const PRESETS: &[&str] = &["paper", "thorough"];

/// Share of a time budget kept for refining and ranking the candidates after the runs.
const FINISHING_SHARE: f64 = 0.1;
/// The Pareto front keeps candidates up to this many nodes.
const MAX_FRONT_COMPLEXITY: usize = 120;
/// The chosen model is the simplest on the front whose selection RMSE is
/// within this fraction of the best: a little accuracy traded for a formula
/// that generalises and can be read.
const PARSIMONY_TOLERANCE: f64 = 0.02;
/// A constant this close (relatively) to a round value is tried at that value.
const SNAP_TOLERANCE: f64 = 1e-5;

impl Settings {
    /// `paper`: Table 3 (30 chromosomes, head 8, three genes joined by +, the
    /// Table 3 function set), one run; the only addition is a final
    /// Levenberg–Marquardt pass on the best individual's constants.
    /// `thorough`: a larger population, linear scaling, periodic constant
    /// refinement and many independent runs.
    pub fn preset(name: &str) -> Option<Settings> {
        let paper = Settings {
            preset: name.into(),
            population: 30,
            head: 8,
            genes: 3,
            functions: Function::paper_set(),
            linking: Function::Add,
            constants_per_gene: 10,
            constant_range: (-10.0, 10.0),
            rates: Rates::default(),
            generations: 5000,
            runs: 1,
            linear_scaling: false,
            optimise_every: 0,
            selection_pressure: 1.0,
            seed: 1,
            seconds: None,
        };
        match name {
            "paper" => Some(paper),
            "thorough" => Some(Settings {
                population: 100,
                genes: 4,
                generations: 10000,
                runs: 8,
                linear_scaling: true,
                optimise_every: 25,
                selection_pressure: 4.0,
                ..paper
            }),
            _ => None,
        }
    }

    fn run_settings(&self, variables: usize) -> RunSettings {
        RunSettings {
            layout: Layout {
                functions: self.functions.clone(),
                variables,
                head: self.head,
                genes: self.genes,
                linking: self.linking,
                constants_per_gene: self.constants_per_gene,
                constant_range: self.constant_range,
            },
            rates: self.rates.clone(),
            population: self.population,
            generations: self.generations,
            linear_scaling: self.linear_scaling,
            optimise_every: self.optimise_every,
            selection_pressure: self.selection_pressure,
            perfect_fraction: 1e-12,
        }
    }
}

/// Input columns and a target, over some rows.
#[derive(Clone, Debug)]
pub struct Data {
    pub columns: Vec<Vec<f64>>,
    pub y: Vec<f64>,
}

impl Data {
    pub fn rows(&self) -> usize {
        self.y.len()
    }

    fn row(&self, r: usize) -> Vec<f64> {
        self.columns.iter().map(|c| c[r]).collect()
    }

    pub fn predict(&self, e: &Expr) -> Vec<f64> {
        (0..self.rows()).map(|r| e.evaluate(&self.row(r))).collect()
    }
}

/// A simplified model with its scores.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Candidate {
    pub expression: Expr,
    pub complexity: usize,
    pub rmse_train: f64,
    pub r2_train: f64,
    /// On the selection rows, which choose the model off the front (and so
    /// cannot also judge it: `models::SavedModel` scores the choice on rows of its own).
    pub rmse_selection: f64,
    pub r2_selection: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct FitReport {
    /// The simplest front member within [`PARSIMONY_TOLERANCE`] of the lowest selection RMSE.
    pub chosen: Candidate,
    /// Non-dominated in (complexity, selection RMSE), by rising complexity.
    pub front: Vec<Candidate>,
    pub generations: Vec<usize>,
    pub node_evaluations: u64,
    pub seconds: f64,
}

impl FitReport {
    pub fn node_evaluations_per_second(&self) -> f64 {
        self.node_evaluations as f64 / self.seconds.max(1e-9)
    }
}

fn score(e: Expr, train: &Data, selection: &Data) -> Option<Candidate> {
    let simplified = snap_constants(e.simplify(), train);
    let (pt, ps) = (train.predict(&simplified), selection.predict(&simplified));
    let rmse_train = fitness::rmse(&pt, &train.y, fitness::Scaling::IDENTITY)?;
    let rmse_selection = fitness::rmse(&ps, &selection.y, fitness::Scaling::IDENTITY)?;
    Some(Candidate {
        complexity: simplified.size(),
        r2_train: fitness::r_squared(&pt, &train.y),
        r2_selection: fitness::r_squared(&ps, &selection.y),
        expression: simplified,
        rmse_train,
        rmse_selection,
    })
}

/// Replaces constants that are round to within [`SNAP_TOLERANCE`] (integers,
/// or zero) by the round value where that does not raise the training error:
/// the step that turns 2.9999997·x into 3·x and recovers exact formulas.
fn snap_constants(e: Expr, train: &Data) -> Expr {
    let error = |e: &Expr| fitness::rmse(&train.predict(e), &train.y, fitness::Scaling::IDENTITY);
    let Some(mut best_error) = error(&e) else { return e };
    let spread = fitness::standard_deviation(&train.y);
    let mut best = e;
    let mut k = 0;
    while let Some(c) = best.constant(k) {
        let round = c.round();
        if round != c && (c - round).abs() <= SNAP_TOLERANCE * c.abs().max(1.0) {
            let trial = best.with_constant(k, round).simplify();
            if let Some(err) = error(&trial) {
                if err <= best_error * (1.0 + SNAP_TOLERANCE) + SNAP_TOLERANCE * spread {
                    best_error = err;
                    best = trial;
                    k = 0;
                    continue;
                }
            }
        }
        k += 1;
    }
    best
}

fn pareto_front(mut candidates: Vec<Candidate>) -> Vec<Candidate> {
    candidates.sort_by(|a, b| a.complexity.cmp(&b.complexity).then(a.rmse_selection.total_cmp(&b.rmse_selection)));
    let mut front: Vec<Candidate> = Vec::new();
    for c in candidates {
        if c.complexity <= MAX_FRONT_COMPLEXITY && front.last().is_none_or(|l| c.rmse_selection < l.rmse_selection) {
            front.push(c);
        }
    }
    front
}

/// Progress of a fit, for a progress bar: runs finished, and node evaluations so far.
#[derive(Default)]
pub struct FitProgress {
    pub runs_done: AtomicUsize,
    pub node_evaluations: AtomicU64,
}

/// Runs `settings.runs` independent GEP runs on `train` (in parallel), refines
/// and simplifies their candidates, and ranks them on `selection` (rows kept
/// out of training that choose the model off the Pareto front).
/// `None` if no run found an expression that is finite on every row.
pub fn fit(settings: &Settings, train: &Data, selection: &Data, progress: &FitProgress) -> Option<FitReport> {
    let start = Instant::now();
    let run_settings = settings.run_settings(train.columns.len());
    let problem = Problem { columns: &train.columns, y: &train.y };
    let threads = rayon::current_num_threads().max(1);
    // Runs queue on the threads, so each gets its share of the budget from when it starts.
    let per_run = settings.seconds.map(|s| {
        let waves = settings.runs.div_ceil(threads) as f64;
        Duration::from_secs_f64((s * (1.0 - FINISHING_SHARE) / waves).max(0.01))
    });
    let solved = AtomicBool::new(false);
    let outcomes: Vec<search::RunOutcome> = (0..settings.runs)
        .into_par_iter()
        .map(|r| {
            let control = search::Control {
                deadline: per_run.map(|d| Instant::now() + d),
                solved: &solved,
                node_evaluations: &progress.node_evaluations,
            };
            let seed = settings.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(r as u64);
            let outcome = search::run(&run_settings, &problem, seed, &control);
            progress.runs_done.fetch_add(1, Ordering::Relaxed);
            outcome
        })
        .collect();
    let layout = &run_settings.layout;
    let to_expr = |i: &search::Individual| Expr::from_chromosome(&i.chromosome, layout.linking, i.scaling);
    let mut candidates: Vec<Expr> = Vec::new();
    for o in &outcomes {
        candidates.push(to_expr(&o.best));
        candidates.extend(o.by_size.iter().map(to_expr));
    }
    let scored: Vec<Candidate> = candidates.into_par_iter().filter_map(|e| score(e, train, selection)).collect();
    let front = pareto_front(scored);
    let lowest = front.iter().map(|c| c.rmse_selection).fold(f64::INFINITY, f64::min);
    let chosen = front.iter().find(|c| c.rmse_selection <= lowest * (1.0 + PARSIMONY_TOLERANCE))?.clone();
    Some(FitReport {
        chosen,
        front,
        generations: outcomes.iter().map(|o| o.generations).collect(),
        node_evaluations: progress.node_evaluations.load(Ordering::Relaxed),
        seconds: start.elapsed().as_secs_f64(),
    })
}
