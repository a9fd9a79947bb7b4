//! Which effect explains a gap, and how far it closes it.
//!
//! Screening compares the pattern of the observed gaps over tests × phases
//! (in scatters) with the pattern each effect produces when it is switched
//! on: the effect whose pattern, scaled, best reproduces the gaps leads.
//! Confirmation fits the leading effects' parameter on the calibration tests
//! only, through a surrogate (the change each phase shows at the values run
//! so far, interpolated), and then measures the gap on every test.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::phases::Phase;

/// One test × phase that both the experiment and the model reach.
#[derive(Clone, Debug)]
pub struct Cell {
    pub case: usize,
    pub phase: Phase,
    pub held_out: bool,
    /// The same phase of the calibration test of this test's kind (same
    /// virtual test and specimen, another rate), whose residual this cell's
    /// experiment values have been shifted by: the model's own misfit at the
    /// calibration rate is carried over, and the cell is judged on what it
    /// adds to it.
    pub reference: Option<usize>,
    /// A calibration cell whose residual other cells carry: it takes no part
    /// in screening, fitting or closure.
    pub is_reference: bool,
    /// Per specimen.
    pub experiment: Vec<f64>,
    /// Per packing seed of the base model, the first seed first.
    pub base: Vec<f64>,
    pub scatter: f64,
    pub significant: bool,
}

pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Per cell: the experiment's mean and the base model's.
pub fn cell_means(cells: &[Cell]) -> (Vec<f64>, Vec<f64>) {
    cells.iter().map(|c| (mean(&c.experiment), mean(&c.base))).unzip()
}

impl Cell {
    /// The gap in scatters, experiment − model.
    pub fn z(&self) -> f64 {
        (mean(&self.experiment) - mean(&self.base)) / self.scatter
    }
}

/// How well one effect's pattern reproduces the observed gaps.
#[derive(Clone, Debug, Serialize)]
pub struct Screening {
    pub effect: String,
    /// Multiple of the screening change that best matches the gaps (≥ 0).
    pub scale: f64,
    /// Fraction of the squared gaps (in scatters) that the scaled pattern explains.
    pub explained_fraction: f64,
    /// Cells whose sign the effect gets right, among the significant ones.
    pub sign_agreement: f64,
    /// Σ (change / scatter)² at the screening value over the cells the
    /// diagnosis may look at: how strongly those tests respond to the effect.
    pub response: f64,
    /// Per test and phase: the change the effect made at its screening value.
    pub sensitivity: Vec<Sensitivity>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    /// Index of the test among the diagnosis's cases.
    pub case: usize,
    pub phase: Phase,
    /// Model units.
    pub change: Option<f64>,
    pub change_in_scatters: Option<f64>,
}

/// `delta[k]`: the change of cell k (model units) when the effect is on at its
/// screening value, same seed as the base's first; `None` where it is not
/// reached. Held-out cells take no part.
pub fn screen(effect: &str, cells: &[Cell], delta: &[Option<f64>]) -> Screening {
    let pairs: Vec<(f64, f64, bool)> = cells
        .iter()
        .zip(delta)
        .filter(|(c, _)| !c.held_out && !c.is_reference)
        .filter_map(|(c, d)| d.map(|d| (c.z(), d / c.scatter, c.significant)))
        .collect();
    let zs: f64 = pairs.iter().map(|p| p.0 * p.1).sum();
    let ss: f64 = pairs.iter().map(|p| p.1 * p.1).sum();
    let zz: f64 = pairs.iter().map(|p| p.0 * p.0).sum();
    let scale = if ss > 0.0 { (zs / ss).max(0.0) } else { 0.0 };
    let residual: f64 = pairs.iter().map(|p| (p.0 - scale * p.1).powi(2)).sum();
    let significant: Vec<_> = pairs.iter().filter(|p| p.2).collect();
    let agree = significant.iter().filter(|p| p.0 * p.1 > 0.0).count();
    Screening {
        effect: effect.into(),
        scale,
        explained_fraction: if zz > 0.0 { 1.0 - residual / zz } else { 0.0 },
        sign_agreement: if significant.is_empty() { 0.0 } else { agree as f64 / significant.len() as f64 },
        response: ss,
        sensitivity: cells
            .iter()
            .zip(delta)
            .map(|(c, d)| Sensitivity {
                case: c.case,
                phase: c.phase,
                change: *d,
                change_in_scatters: d.map(|d| d / c.scatter),
            })
            .collect(),
    }
}

/// Each cell's change against the effect's parameter, from the values run so
/// far (the neutral value, where the change is zero, always among them).
#[derive(Clone, Debug)]
pub struct Surrogate {
    pub points: Vec<(f64, Vec<Option<f64>>)>,
}

impl Surrogate {
    pub fn new(neutral: f64, cells: usize) -> Surrogate {
        Surrogate { points: vec![(neutral, vec![Some(0.0); cells])] }
    }

    pub fn add(&mut self, value: f64, delta: Vec<Option<f64>>) {
        self.points.retain(|p| p.0 != value);
        self.points.push((value, delta));
        self.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }

    /// Piecewise-linear through the points of cell `k`, extended linearly past the ends.
    pub fn predict(&self, value: f64, k: usize) -> Option<f64> {
        let pts: Vec<(f64, f64)> = self.points.iter().filter_map(|(v, d)| d[k].map(|d| (*v, d))).collect();
        match pts.len() {
            0 => None,
            1 => Some(pts[0].1),
            n => {
                let i = pts.iter().position(|p| p.0 >= value).unwrap_or(n - 1).clamp(1, n - 1);
                let ((v0, d0), (v1, d1)) = (pts[i - 1], pts[i]);
                Some(d0 + (d1 - d0) * (value - v0) / (v1 - v0))
            }
        }
    }
}

/// The next value to run, given the surrogate's proposal: the midpoint of the
/// proposal's bracket (the nearest values run on either side) when the
/// proposal sits in the quarter of that bracket next to the value run last.
///
/// Where a response sets in abruptly (adherend plasticity does nothing until
/// the yield stress falls below the adherends' peak stress), the straight line
/// from the value run last, which barely responded, to a far one that did puts
/// every proposal just beside the last run: the 120 MPa twin crept 530 → 472
/// → 402 → 332 MPa and was read as 265. Halving the bracket instead finds the
/// onset in a few runs; a proposal that is simply close to the answer is taken
/// on the next refinement, from the smaller bracket.
pub fn unstuck(surrogate: &Surrogate, proposed: f64, last_run: f64) -> f64 {
    let below = surrogate.points.iter().map(|p| p.0).filter(|&u| u <= proposed).fold(f64::NAN, f64::max);
    let above = surrogate.points.iter().map(|p| p.0).filter(|&u| u >= proposed).fold(f64::NAN, f64::min);
    if below.is_nan() || above.is_nan() || above <= below {
        return proposed;
    }
    let next_to_last = (below == last_run || above == last_run) && (proposed - last_run).abs() < 0.25 * (above - below);
    if next_to_last {
        0.5 * (below + above)
    } else {
        proposed
    }
}

/// The value to run before trusting a proposal that lies beyond every value
/// run so far, where the surrogate only extrapolates the last two runs: the
/// outermost run's departure from neutral doubled (at least 5 % of the range
/// further out), within the range. `None` when the proposal is bracketed.
///
/// A saturating response needs this: the DCB suite's κ = 15 twin ran 10, 5.5
/// and 10.46, then stopped at 10.53, just past the last run, because the
/// noise between 10 and 10.46 was all the surrogate knew above 10.
pub fn bracketing_probe(surrogate: &Surrogate, proposed: f64, neutral: f64, range: (f64, f64)) -> Option<f64> {
    let (lowest, highest) = (surrogate.points.first()?.0, surrogate.points.last()?.0);
    let step = |edge: f64| (edge - neutral).abs().max(0.05 * (range.1 - range.0));
    if proposed > highest && highest < range.1 {
        Some((highest + step(highest)).min(range.1))
    } else if proposed < lowest && lowest > range.0 {
        Some((lowest - step(lowest)).max(range.0))
    } else {
        None
    }
}

/// Grid points over a parameter's range when the surrogate's best value is sought.
const FIT_GRID: usize = 801;

fn grid(range: (f64, f64)) -> Vec<f64> {
    (0..FIT_GRID).map(|i| range.0 + (range.1 - range.0) * i as f64 / (FIT_GRID - 1) as f64).collect()
}

/// Σ over the cells `use_cell` selects of weight × (gap left at `value`, in `unit`s)².
fn misfit(
    surrogate: &Surrogate,
    cells: &[Cell],
    experiment_mean: &[f64],
    base_mean: &[f64],
    value: f64,
    use_cell: &impl Fn(&Cell) -> bool,
    unit_and_weight: impl Fn(&Cell) -> (f64, f64),
) -> f64 {
    cells
        .iter()
        .enumerate()
        .filter(|(_, c)| use_cell(c))
        .filter_map(|(k, c)| {
            let (unit, weight) = unit_and_weight(c);
            surrogate.predict(value, k).map(|d| weight * ((experiment_mean[k] - base_mean[k] - d) / unit).powi(2))
        })
        .sum()
}

/// The parameter value in `range` whose predicted changes best close the gaps
/// of the cells `use_cell` selects (least squares in scatters), for the given
/// experiment and base means per cell.
pub fn fit(
    surrogate: &Surrogate,
    cells: &[Cell],
    experiment_mean: &[f64],
    base_mean: &[f64],
    range: (f64, f64),
    use_cell: impl Fn(&Cell) -> bool,
) -> f64 {
    grid(range)
        .into_iter()
        .map(|v| (v, misfit(surrogate, cells, experiment_mean, base_mean, v, &use_cell, |c| (c.scatter, 1.0))))
        .fold((range.0, f64::INFINITY), |best, (v, j)| if j < best.1 { (v, j) } else { best })
        .0
}

/// The values in `range` that the cells `use_cell` selects cannot tell from
/// the best fit: the connected stretch around the surrogate's best value where
/// the misfit, counted in standard errors of each cell's gap, stays within 1
/// of its minimum.
///
/// A cell's gap is a difference of two means, so its standard error is the
/// scatter shrunk by the specimens and seeds behind each mean (the combined
/// scatter split evenly between experiment and model). The phases of one test
/// share their specimens and packings, and a stiffer packing is stiffer in
/// every phase, so each test counts once: its cells' squared misfits are
/// averaged, not summed. Past the outermost values run, the surrogate is held
/// flat, because nothing was run there to tell those values apart. When the
/// stretch reaches the range's end, the tests bound the parameter on one side
/// only: a response that saturates (compression stiffening past about 8)
/// looks the same for every larger value.
pub fn indistinguishable_interval(
    surrogate: &Surrogate,
    cells: &[Cell],
    experiment_mean: &[f64],
    base_mean: &[f64],
    range: (f64, f64),
    use_cell: impl Fn(&Cell) -> bool,
) -> (f64, f64) {
    let standard_error = |c: &Cell| {
        let (ne, nb) = (c.experiment.len().max(1) as f64, c.base.len().max(1) as f64);
        c.scatter * (0.5 / ne + 0.5 / nb).sqrt()
    };
    let cases = cells.iter().map(|c| c.case + 1).max().unwrap_or(0);
    let mut cells_per_test = vec![0.0; cases];
    for c in cells.iter().filter(|c| use_cell(c)) {
        cells_per_test[c.case] += 1.0;
    }
    let grid = grid(range);
    let (first_run, last_run) = (surrogate.points[0].0, surrogate.points[surrogate.points.len() - 1].0);
    let misfit: Vec<f64> = grid
        .iter()
        .map(|&v| {
            let v = v.clamp(first_run, last_run);
            misfit(surrogate, cells, experiment_mean, base_mean, v, &use_cell, |c| {
                (standard_error(c), 1.0 / cells_per_test[c.case])
            })
        })
        .collect();
    let best = (0..grid.len()).fold(0, |b, i| if misfit[i] < misfit[b] { i } else { b });
    let within = |i: usize| misfit[i] <= misfit[best] + 1.0;
    let (mut lo, mut hi) = (best, best);
    while lo > 0 && within(lo - 1) {
        lo -= 1;
    }
    while hi + 1 < grid.len() && within(hi + 1) {
        hi += 1;
    }
    (grid[lo], grid[hi])
}

/// Two effects on together: each one's own changes, as its single-effect
/// surrogate predicts them, plus per cell the interaction measured where the
/// pair was last run (none before the pair has run). Additive is the right
/// first guess for effects that act on different parts of the model (voids
/// in the bulk, a weak interface at the adherends); the measured interaction
/// corrects it where they meet.
#[derive(Clone, Debug)]
pub struct PairSurrogate<'a> {
    pub members: [&'a Surrogate; 2],
    pub interaction: Vec<f64>,
    /// Per cell, the change both members' surrogates include at neutral (the
    /// model's recalibration alone), counted once in the pair.
    pub shared: Vec<f64>,
}

/// Coordinate sweeps of the pair fit: each sweep refits one member with the
/// other held, then the other.
const PAIR_SWEEPS: usize = 20;

impl<'a> PairSurrogate<'a> {
    pub fn new(first: &'a Surrogate, second: &'a Surrogate, cells: usize) -> PairSurrogate<'a> {
        PairSurrogate { members: [first, second], interaction: vec![0.0; cells], shared: vec![0.0; cells] }
    }

    pub fn predict(&self, values: [f64; 2], k: usize) -> Option<f64> {
        Some(
            self.members[0].predict(values[0], k)? + self.members[1].predict(values[1], k)? - self.shared[k]
                + self.interaction[k],
        )
    }

    /// Records the pair's measured changes at `values`: what the sum of the
    /// members' predictions misses there becomes the interaction.
    pub fn measured(&mut self, values: [f64; 2], delta: &[Option<f64>]) {
        for (k, d) in delta.iter().enumerate() {
            let (Some(d), Some(a), Some(b)) =
                (d, self.members[0].predict(values[0], k), self.members[1].predict(values[1], k))
            else {
                continue;
            };
            self.interaction[k] = d - a - b + self.shared[k];
        }
    }

    /// The base means with member `held` on at `value` (and the interaction):
    /// against them, the other member is fitted as a single effect.
    fn base_with(&self, base_mean: &[f64], held: usize, value: f64) -> Vec<f64> {
        (0..base_mean.len())
            .map(|k| {
                base_mean[k] + self.members[held].predict(value, k).unwrap_or(0.0) - self.shared[k]
                    + self.interaction[k]
            })
            .collect()
    }

    /// Least squares in scatters over the cells `use_cell` selects, by
    /// coordinate sweeps from `start` (each a one-effect [`fit`]).
    pub fn fit(
        &self,
        cells: &[Cell],
        experiment_mean: &[f64],
        base_mean: &[f64],
        ranges: [(f64, f64); 2],
        start: [f64; 2],
        use_cell: impl Fn(&Cell) -> bool,
    ) -> [f64; 2] {
        let mut v = start;
        for _ in 0..PAIR_SWEEPS {
            let before = v;
            for m in 0..2 {
                let base = self.base_with(base_mean, 1 - m, v[1 - m]);
                v[m] = fit(self.members[m], cells, experiment_mean, &base, ranges[m], &use_cell);
            }
            if v == before {
                break;
            }
        }
        v
    }

    /// Each member's [`indistinguishable_interval`] with the other held at its fitted value.
    pub fn intervals(
        &self,
        cells: &[Cell],
        experiment_mean: &[f64],
        base_mean: &[f64],
        ranges: [(f64, f64); 2],
        fitted: [f64; 2],
        use_cell: impl Fn(&Cell) -> bool,
    ) -> [(f64, f64); 2] {
        [0, 1].map(|m| {
            let base = self.base_with(base_mean, 1 - m, fitted[1 - m]);
            indistinguishable_interval(self.members[m], cells, experiment_mean, &base, ranges[m], &use_cell)
        })
    }
}

/// 1 − |gap after| / |gap before| over the significant cells `select` takes,
/// each gap in the cell's scatter; `None` when there is no such cell.
pub fn gap_closed(
    cells: &[Cell],
    experiment_mean: &[f64],
    base_mean: &[f64],
    after_mean: &[Option<f64>],
    select: &impl Fn(&Cell) -> bool,
) -> Option<f64> {
    let (mut before, mut after) = (0.0, 0.0);
    let mut any = false;
    for (k, c) in cells.iter().enumerate() {
        if !(c.significant && select(c)) {
            continue;
        }
        let Some(a) = after_mean[k] else { continue };
        any = true;
        before += ((experiment_mean[k] - base_mean[k]) / c.scatter).powi(2);
        after += ((experiment_mean[k] - a) / c.scatter).powi(2);
    }
    (any && before > 0.0).then(|| 1.0 - (after / before).sqrt())
}

/// A candidate's figures on the cells one bootstrap scores, with bootstrap
/// standard deviations.
#[derive(Clone, Debug, Serialize)]
pub struct Confirmation {
    /// One per fitted parameter.
    pub values: Vec<f64>,
    pub value_uncertainties: Vec<f64>,
    pub gap_closed_fraction: Option<f64>,
    pub uncertainty: Option<f64>,
}

/// Resamples the specimens and packing seeds of the tests whose cells
/// `select` takes (paired between the base and the model with the effect)
/// `replicates` times, and recomputes on every replicate the fitted values
/// (`refit` from the experiment and base means per cell; cells `select`
/// leaves out keep their means) and the gap closed on the selected cells.
/// Only the selected tests are drawn from, so nothing about the others
/// (their number of specimens included) moves the result.
pub fn bootstrap(
    cells: &[Cell],
    after: &[Vec<f64>],
    refit: &dyn Fn(&[f64], &[f64]) -> Vec<f64>,
    select: impl Fn(&Cell) -> bool,
    replicates: usize,
    seed: u64,
) -> Confirmation {
    let after_mean = |a: &[Vec<f64>]| a.iter().map(|v| (!v.is_empty()).then(|| mean(v))).collect::<Vec<_>>();
    let (e, b) = cell_means(cells);
    let fitted = refit(&e, &b);
    let closed = gap_closed(cells, &e, &b, &after_mean(after), &select);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut drawn: Vec<usize> = cells.iter().filter(|c| select(c)).map(|c| c.case).collect();
    drawn.sort_unstable();
    drawn.dedup();
    let (mut values, mut closes) = (vec![], vec![]);
    for _ in 0..replicates {
        // One draw per test, shared by its phases: a specimen is resampled whole.
        let mut specimen_draw = std::collections::BTreeMap::new();
        let mut seed_draw = std::collections::BTreeMap::new();
        for &case in &drawn {
            let first = cells.iter().find(|c| c.case == case).expect("a drawn test has a cell");
            let (ne, nb) = (first.experiment.len(), first.base.len());
            specimen_draw.insert(case, (0..ne).map(|_| rng.random_range(0..ne)).collect::<Vec<usize>>());
            seed_draw.insert(case, (0..nb).map(|_| rng.random_range(0..nb)).collect::<Vec<usize>>());
        }
        let pick = |v: &[f64], draw: Option<&Vec<usize>>| -> Vec<f64> {
            match draw {
                Some(draw) if v.len() == draw.len() => draw.iter().map(|&i| v[i]).collect(),
                _ => v.to_vec(),
            }
        };
        let e: Vec<f64> = cells.iter().map(|c| mean(&pick(&c.experiment, specimen_draw.get(&c.case)))).collect();
        let b: Vec<f64> = cells.iter().map(|c| mean(&pick(&c.base, seed_draw.get(&c.case)))).collect();
        let a: Vec<Vec<f64>> = cells.iter().zip(after).map(|(c, a)| pick(a, seed_draw.get(&c.case))).collect();
        values.push(refit(&e, &b));
        if let Some(x) = gap_closed(cells, &e, &b, &after_mean(&a), &select) {
            closes.push(x);
        }
    }
    let sd = |v: &[f64]| super::gaps::Stats::of(v.iter().map(|&x| Some(x))).filter(|s| s.count > 1).map(|s| s.std_dev);
    let value_uncertainties = (0..fitted.len())
        .map(|i| sd(&values.iter().map(|v: &Vec<f64>| v[i]).collect::<Vec<_>>()).unwrap_or(0.0))
        .collect();
    Confirmation {
        values: fitted,
        value_uncertainties,
        gap_closed_fraction: closed,
        uncertainty: closed.and(sd(&closes)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(k: usize, experiment: f64, base: f64, held_out: bool) -> Cell {
        Cell {
            case: k,
            phase: Phase::PeakLoad,
            held_out,
            reference: None,
            is_reference: false,
            experiment: vec![experiment - 0.1, experiment, experiment + 0.1],
            base: vec![base, base],
            scatter: 0.1,
            significant: (experiment - base).abs() > 0.2,
        }
    }

    #[test]
    fn screening_prefers_the_effect_whose_pattern_matches_and_refuses_the_wrong_sign() {
        let cells = vec![cell(0, 2.0, 1.0, false), cell(1, 1.0, 1.0, false), cell(2, 3.0, 1.0, false)];
        let matching = screen("a", &cells, &[Some(0.5), Some(0.0), Some(1.0)]);
        let elsewhere = screen("b", &cells, &[Some(0.0), Some(1.0), Some(0.0)]);
        let opposite = screen("c", &cells, &[Some(-0.5), Some(0.0), Some(-1.0)]);
        assert!((matching.scale - 2.0).abs() < 1e-9 && (matching.explained_fraction - 1.0).abs() < 1e-9);
        assert!(elsewhere.explained_fraction <= 0.0 + 1e-12);
        assert_eq!(opposite.scale, 0.0);
        assert_eq!(opposite.sign_agreement, 0.0);
        // A held-out cell is not looked at: an effect seen only there has no response.
        let held = vec![cell(0, 2.0, 1.0, false), cell(1, 3.0, 1.0, true)];
        let only_there = screen("d", &held, &[Some(0.0), Some(1.0)]);
        assert_eq!((only_there.response, only_there.explained_fraction), (0.0, 0.0));
    }

    #[test]
    fn a_proposal_creeping_beside_the_last_run_is_replaced_by_the_bracket_midpoint() {
        let mut s = Surrogate::new(1000.0, 1);
        s.add(60.0, vec![Some(-10.0)]);
        s.add(530.0, vec![Some(0.0)]);
        assert_eq!(unstuck(&s, 472.0, 530.0), 295.0);
        // Far from the last run, or beside a point not run last: taken as proposed.
        assert_eq!(unstuck(&s, 200.0, 530.0), 200.0);
        assert_eq!(unstuck(&s, 70.0, 530.0), 70.0);
    }

    #[test]
    fn a_proposal_past_every_run_is_bracketed_first_and_a_bracketed_one_is_not() {
        let mut s = Surrogate::new(1.0, 1);
        s.add(10.0, vec![Some(5.0)]);
        s.add(5.5, vec![Some(4.0)]);
        assert_eq!(bracketing_probe(&s, 10.5, 1.0, (1.0, 30.0)), Some(19.0));
        assert_eq!(bracketing_probe(&s, 7.0, 1.0, (1.0, 30.0)), None);
        // Within the range, and below the runs for an effect whose neutral is its maximum.
        let mut weak = Surrogate::new(1.0, 1);
        weak.add(0.45, vec![Some(-3.0)]);
        assert_eq!(bracketing_probe(&weak, 0.41, 1.0, (0.1, 1.0)), Some(0.1));
        s.add(30.0, vec![Some(5.1)]);
        assert_eq!(bracketing_probe(&s, 31.0, 1.0, (1.0, 30.0)), None);
    }

    #[test]
    fn a_saturating_response_is_bounded_below_only_and_a_linear_one_on_both_sides() {
        // Two calibration cells, gaps of 6 scatters each, 8 specimens and 8 seeds
        // and a scatter of 1 (standard error 0.35).
        let cells: Vec<Cell> = (0..2)
            .map(|k| Cell { experiment: vec![6.0; 8], base: vec![0.0; 8], scatter: 1.0, ..cell(k, 6.0, 0.0, false) })
            .collect();
        let (e, b) = (vec![6.0, 6.0], vec![0.0, 0.0]);
        let range = (1.0, 30.0);
        let mut linear = Surrogate::new(1.0, 2);
        linear.add(11.0, vec![Some(10.0), Some(10.0)]);
        let (lo, hi) = indistinguishable_interval(&linear, &cells, &e, &b, range, |_| true);
        assert!(lo < 7.0 && 7.0 < hi && hi < 8.0 && lo > 6.0, "linear: {lo}..{hi}");
        // Rises to 6 by 8 and stays there: everything above 8 fits as well.
        let mut saturating = Surrogate::new(1.0, 2);
        saturating.add(8.0, vec![Some(6.0), Some(6.0)]);
        saturating.add(30.0, vec![Some(6.1), Some(6.1)]);
        let (lo, hi) = indistinguishable_interval(&saturating, &cells, &e, &b, range, |_| true);
        assert!(hi == 30.0 && lo > 7.0 && lo < 8.0, "saturating: {lo}..{hi}");
        // Nothing run above 8: no evidence that larger values differ.
        let mut unexplored = Surrogate::new(1.0, 2);
        unexplored.add(8.0, vec![Some(6.0), Some(6.0)]);
        let (lo, hi) = indistinguishable_interval(&unexplored, &cells, &e, &b, range, |_| true);
        assert!(hi == 30.0 && lo > 7.0 && lo < 8.0, "unexplored: {lo}..{hi}");
    }

    #[test]
    fn the_fit_on_calibration_cells_recovers_a_linear_effect_and_closes_the_held_out_gap() {
        // Each cell changes by slope·v; the experiment was made at v = 3.
        let slopes = [0.5, 0.2, 1.0];
        let cells: Vec<Cell> = slopes.iter().enumerate().map(|(k, s)| cell(k, 1.0 + 3.0 * s, 1.0, k == 2)).collect();
        let mut surrogate = Surrogate::new(0.0, 3);
        surrogate.add(1.0, slopes.iter().map(|s| Some(*s)).collect());
        let e: Vec<f64> = cells.iter().map(|c| mean(&c.experiment)).collect();
        let b: Vec<f64> = cells.iter().map(|c| mean(&c.base)).collect();
        let v = fit(&surrogate, &cells, &e, &b, (0.0, 10.0), |c| !c.held_out);
        assert!((v - 3.0).abs() < 0.02, "{v}");
        let after: Vec<Vec<f64>> = slopes.iter().map(|s| vec![1.0 + v * s; 2]).collect();
        let refit = |e: &[f64], b: &[f64]| vec![fit(&surrogate, &cells, e, b, (0.0, 10.0), |c: &Cell| !c.held_out)];
        let c = bootstrap(&cells, &after, &refit, |c| !c.held_out, 50, 1);
        assert!((c.values[0] - 3.0).abs() < 0.02 && c.value_uncertainties[0] < 0.1, "{c:?}");
        assert!(c.gap_closed_fraction.unwrap() > 0.95, "{c:?}");
        assert!(c.uncertainty.unwrap() < 0.1, "{c:?}");
        let held_out = bootstrap(&cells, &after, &|_: &[f64], _: &[f64]| vec![], |c| c.held_out, 50, 1);
        assert!(held_out.gap_closed_fraction.unwrap() > 0.95, "{held_out:?}");
        // The held-out cell's data move neither the fit nor the closure scored without it.
        let mut moved = cells.clone();
        moved[2].experiment.iter_mut().for_each(|v| *v *= 1.5);
        let again = bootstrap(&moved, &after, &refit, |c| !c.held_out, 50, 1);
        assert_eq!(format!("{again:?}"), format!("{c:?}"));
    }

    #[test]
    fn the_pair_fit_recovers_two_effects_that_each_alone_fit_only_in_part() {
        // Effect a moves cells 0 and 1, effect b cells 1 and 2; the experiment
        // was made with a = 2 and b = 3 and an interaction of +0.5 on cell 1.
        let (a, b) = ([0.5, 0.5, 0.0], [0.0, 0.4, 0.3]);
        let truth = |va: f64, vb: f64| -> Vec<f64> {
            (0..3).map(|k| a[k] * va + b[k] * vb + if k == 1 { 0.5 } else { 0.0 }).collect()
        };
        let cells: Vec<Cell> = truth(2.0, 3.0).iter().enumerate().map(|(k, d)| cell(k, 1.0 + d, 1.0, false)).collect();
        let (e, base): (Vec<f64>, Vec<f64>) = cells.iter().map(|c| (mean(&c.experiment), mean(&c.base))).unzip();
        let linear = |slopes: [f64; 3]| {
            let mut s = Surrogate::new(0.0, 3);
            for v in [1.0, 10.0] {
                s.add(v, slopes.iter().map(|s| Some(s * v)).collect());
            }
            s
        };
        let (sa, sb) = (linear(a), linear(b));
        let ranges = [(0.0, 10.0), (0.0, 10.0)];
        // Alone, a overshoots to make up for b's share of cell 1.
        let alone = fit(&sa, &cells, &e, &base, ranges[0], |_| true);
        assert!(alone > 2.5, "{alone}");
        let mut pair = PairSurrogate::new(&sa, &sb, 3);
        let first = pair.fit(&cells, &e, &base, ranges, [alone, 0.0], |_| true);
        // Measuring the pair once teaches the surrogate the interaction.
        pair.measured(first, &truth(first[0], first[1]).into_iter().map(Some).collect::<Vec<_>>());
        let v = pair.fit(&cells, &e, &base, ranges, first, |_| true);
        assert!((v[0] - 2.0).abs() < 0.05 && (v[1] - 3.0).abs() < 0.05, "{first:?} → {v:?}");
        let [ia, ib] = pair.intervals(&cells, &e, &base, ranges, v, |_| true);
        assert!(ia.0 <= 2.0 && 2.0 <= ia.1 && ib.0 <= 3.0 && 3.0 <= ib.1, "{ia:?} {ib:?}");
        assert!(ia.1 - ia.0 < 1.0 && ib.1 - ib.0 < 1.5, "{ia:?} {ib:?}");
    }
}
