//! One evolutionary run of GEP: roulette-wheel selection with elitism over a
//! population of chromosomes, Ferreira's operators, and Levenberg–Marquardt
//! refinement of the elite's constants. Runs are independent and seeded, so
//! many of them can go side by side with the same outcome on any thread count.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::chromosome::{Chromosome, Layout};
use super::constants;
use super::fitness::{self, Scaling};
use super::karva::Scratch;
use super::operators::{self, Rates};

/// What a run fits: input columns and the target over the training rows.
pub struct Problem<'a> {
    pub columns: &'a [Vec<f64>],
    pub y: &'a [f64],
}

/// Everything a run needs besides the data and its seed.
#[derive(Clone, Debug)]
pub struct RunSettings {
    pub layout: Layout,
    pub rates: Rates,
    pub population: usize,
    pub generations: usize,
    pub linear_scaling: bool,
    /// Refine the elite's constants every this many generations (0: only at the end).
    pub optimise_every: usize,
    /// Exponent p of the roulette fitness 1000/(1 + RMSE/σ)^p.
    pub selection_pressure: f64,
    /// Stop early once the training RMSE falls below this fraction of the target's spread.
    pub perfect_fraction: f64,
}

#[derive(Clone, Debug)]
pub struct Individual {
    pub chromosome: Chromosome,
    /// Training RMSE; `None` for an individual whose predictions are not all finite.
    pub rmse: Option<f64>,
    pub scaling: Scaling,
    /// Nodes of the expressed trees, linking included.
    pub size: usize,
}

pub struct RunOutcome {
    pub best: Individual,
    /// Best individual seen at each expressed size: the run's candidates for the Pareto front.
    pub by_size: Vec<Individual>,
    pub generations: usize,
}

pub struct Evaluator<'a> {
    problem: &'a Problem<'a>,
    linear_scaling: bool,
    linking: super::symbols::Function,
    scratch: Scratch,
    out: Vec<f64>,
    /// Node evaluations (one node on one row), for the throughput benchmark.
    pub node_evaluations: u64,
}

impl<'a> Evaluator<'a> {
    pub fn new(problem: &'a Problem<'a>, linear_scaling: bool, linking: super::symbols::Function) -> Self {
        Evaluator {
            problem,
            linear_scaling,
            linking,
            scratch: Scratch::default(),
            out: Vec::new(),
            node_evaluations: 0,
        }
    }

    pub fn evaluate(&mut self, chromosome: Chromosome) -> Individual {
        let expressed = chromosome.express(self.linking);
        let rows = self.problem.y.len();
        expressed.evaluate_into(&chromosome, self.problem.columns, rows, &mut self.scratch, &mut self.out);
        self.node_evaluations += (expressed.size() * rows) as u64;
        let scaling =
            if self.linear_scaling { Scaling::fit(&self.out, self.problem.y) } else { Some(Scaling::IDENTITY) };
        let rmse = scaling.and_then(|s| fitness::rmse(&self.out, self.problem.y, s));
        Individual { chromosome, rmse, scaling: scaling.unwrap_or(Scaling::IDENTITY), size: expressed.size() }
    }
}

/// Ferreira's fitness for the roulette, 1000/(1 + RMSE)^p, with the RMSE
/// relative to the target's spread so that it means the same for every
/// property. Ferreira has p = 1; a larger p sharpens the wheel.
fn roulette_weight(individual: &Individual, spread: f64, pressure: f64) -> f64 {
    individual.rmse.map_or(0.0, |e| 1000.0 / (1.0 + e / spread).powf(pressure))
}

fn better(a: &Individual, b: &Individual) -> bool {
    match (a.rmse, b.rmse) {
        (Some(x), Some(y)) => x < y || (x == y && a.size < b.size),
        (Some(_), None) => true,
        _ => false,
    }
}

/// How a run learns when to stop, and where it reports its work.
pub struct Control<'a> {
    pub deadline: Option<Instant>,
    /// Set by the first run to fit the data exactly; under a time budget the
    /// other runs then stop too (without one they finish, to stay deterministic).
    pub solved: &'a AtomicBool,
    pub node_evaluations: &'a AtomicU64,
}

pub fn run(settings: &RunSettings, problem: &Problem, seed: u64, control: &Control) -> RunOutcome {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let layout = &settings.layout;
    let spread = fitness::standard_deviation(problem.y).max(f64::MIN_POSITIVE);
    let mut evaluator = Evaluator::new(problem, settings.linear_scaling, layout.linking);
    let mut population: Vec<Individual> =
        (0..settings.population).map(|_| evaluator.evaluate(layout.random_chromosome(&mut rng))).collect();
    let mut by_size: BTreeMap<usize, Individual> = BTreeMap::new();
    let mut generation = 0;
    loop {
        let elite_index =
            (0..population.len()).fold(0, |b, i| if better(&population[i], &population[b]) { i } else { b });
        if settings.optimise_every > 0 && generation % settings.optimise_every == 0 {
            refine(&mut population[elite_index], layout, problem, settings.linear_scaling, &mut evaluator);
        }
        for individual in &population {
            let slot = by_size.entry(individual.size);
            match slot {
                std::collections::btree_map::Entry::Vacant(v) => {
                    if individual.rmse.is_some() {
                        v.insert(individual.clone());
                    }
                }
                std::collections::btree_map::Entry::Occupied(mut o) => {
                    if better(individual, o.get()) {
                        o.insert(individual.clone());
                    }
                }
            }
        }
        let elite = population[elite_index].clone();
        let perfect = elite.rmse.is_some_and(|e| e <= settings.perfect_fraction * spread);
        let out_of_time = control.deadline.is_some_and(|d| Instant::now() >= d);
        let other_solved = control.deadline.is_some() && control.solved.load(Ordering::Relaxed);
        if perfect {
            control.solved.store(true, Ordering::Relaxed);
        }
        if generation >= settings.generations || perfect || out_of_time || other_solved {
            control.node_evaluations.fetch_add(evaluator.node_evaluations, Ordering::Relaxed);
            let mut best = elite;
            refine(&mut best, layout, problem, settings.linear_scaling, &mut evaluator);
            return RunOutcome { best, by_size: by_size.into_values().collect(), generations: generation };
        }
        population = next_generation(&population, elite, settings, spread, &mut rng)
            .into_iter()
            .map(|c| evaluator.evaluate(c))
            .collect();
        generation += 1;
    }
}

/// Refines an individual's constants in place when that lowers its error.
fn refine(
    individual: &mut Individual,
    layout: &Layout,
    problem: &Problem,
    linear_scaling: bool,
    evaluator: &mut Evaluator,
) {
    if let Some(c) =
        constants::optimise(&individual.chromosome, layout.linking, problem.columns, problem.y, linear_scaling)
    {
        let candidate = evaluator.evaluate(c);
        if better(&candidate, individual) {
            *individual = candidate;
        }
    }
}

fn next_generation(
    population: &[Individual],
    elite: Individual,
    settings: &RunSettings,
    spread: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Chromosome> {
    let weights: Vec<f64> =
        population.iter().map(|i| roulette_weight(i, spread, settings.selection_pressure)).collect();
    let total: f64 = weights.iter().sum();
    let spin = |rng: &mut ChaCha8Rng| {
        if total <= 0.0 {
            return rng.random_range(0..population.len());
        }
        let mut r = rng.random_range(0.0..total);
        for (k, w) in weights.iter().enumerate() {
            if r < *w {
                return k;
            }
            r -= w;
        }
        population.len() - 1
    };
    let mut next: Vec<Chromosome> = vec![elite.chromosome];
    while next.len() < settings.population {
        next.push(population[spin(rng)].chromosome.clone());
    }
    let (layout, rates) = (&settings.layout, &settings.rates);
    let offspring = &mut next[1..];
    for c in offspring.iter_mut() {
        operators::mutate(c, layout, rates.mutation, rng);
        if rng.random_bool(rates.is_transposition) {
            operators::is_transposition(c, layout, rng);
        }
        if rng.random_bool(rates.ris_transposition) {
            operators::ris_transposition(c, layout, rng);
        }
        if rng.random_bool(rates.gene_transposition) {
            operators::gene_transposition(c, rng);
        }
        operators::mutate_constants(c, layout, rates, rng);
    }
    let n = offspring.len();
    if n >= 2 {
        for i in 0..n {
            for (rate, kind) in
                [(rates.one_point_recombination, 0), (rates.two_point_recombination, 1), (rates.gene_recombination, 2)]
            {
                if rng.random_bool(rate) {
                    let mut j = rng.random_range(0..n - 1);
                    if j >= i {
                        j += 1;
                    }
                    let (lo, hi) = (i.min(j), i.max(j));
                    let (left, right) = offspring.split_at_mut(hi);
                    let (a, b) = (&mut left[lo], &mut right[0]);
                    match kind {
                        0 => operators::one_point_recombination(a, b, layout, rng),
                        1 => operators::two_point_recombination(a, b, layout, rng),
                        _ => operators::gene_recombination(a, b, rng),
                    }
                }
            }
        }
    }
    next
}
