//! Contact detection: cell grids over the particles' current bounding box,
//! rebuilt only once some particle has moved more than half the skin.

use std::sync::Mutex;

use rayon::prelude::*;

use crate::dim::Vect;

/// Radius bands a grid files its discs in: a band spans a factor of two
/// from the smallest radius, and the last takes every larger disc.
const MAX_SIZE_CLASSES: usize = 8;

/// Cell grids over the particles, one per band of radii. A joint's adherend
/// discs are several times its adhesive's: one grid sized for the largest
/// would have each adhesive disc look at a hundred candidates or more. Each
/// band's cells are sized for that band's largest disc, and a disc looks in
/// each band only as far as a partner of that band can reach it, so no
/// query ever scans more than a single grid would make it scan.
pub struct CellGrid {
    classes: Vec<SizeClass>,
    /// How far beyond r_i + r_j the grid must find a pair (m).
    margin: f64,
}

/// One band's dense grid. Its box spans its discs' positions, or, when that
/// box would hold many more cells than discs, their 1st to 99th percentile,
/// with the discs outside clamped onto its border cells: clamping never
/// moves two points further apart in cells than they were, so no pair is
/// missed, and a fragment flying far from the specimen cannot inflate the grid.
struct SizeClass {
    origin: Vect,
    cell: f64,
    nx: usize,
    ny: usize,
    largest_radius: f64,
    start: Vec<u32>,
    members: Vec<u32>,
}

fn percentile_range(values: &mut [f64]) -> (f64, f64) {
    let n = values.len();
    let lo_k = n / 100;
    let hi_k = n - 1 - n / 100;
    let lo = *values.select_nth_unstable_by(lo_k, f64::total_cmp).1;
    let hi = *values.select_nth_unstable_by(hi_k, f64::total_cmp).1;
    (lo, hi)
}

/// Inclusive cell ranges `[x0, x1, y0, y1]`.
type CellRange = [usize; 4];

impl SizeClass {
    /// The grid of the `count` discs `index(0..count)` names, ascending;
    /// `count` must not be 0.
    fn build(
        position: &[Vect],
        radius: &[f64],
        count: usize,
        index: impl Fn(usize) -> usize,
        margin: f64,
    ) -> SizeClass {
        let largest_radius = (0..count).map(|k| radius[index(k)]).fold(0.0, f64::max);
        let cell = 2.0 * largest_radius + margin;
        let (lo, hi) =
            (0..count).fold((Vect::repeat(f64::INFINITY), Vect::repeat(f64::NEG_INFINITY)), |(lo, hi), k| {
                let p = position[index(k)];
                (lo.inf(&p), hi.sup(&p))
            });
        let cells_spanned = ((hi.x - lo.x) / cell + 3.0) * ((hi.y - lo.y) / cell + 3.0);
        // Not `>`: a NaN extent takes the percentiles too.
        let ((x0, x1), (y0, y1)) = if cells_spanned <= (4 * count + 64) as f64 {
            ((lo.x, hi.x), (lo.y, hi.y))
        } else {
            let along = |axis: usize| (0..count).map(|k| position[index(k)][axis]).collect::<Vec<_>>();
            (percentile_range(&mut along(0)), percentile_range(&mut along(1)))
        };
        let origin = Vect::new(x0 - cell, y0 - cell);
        let nx = ((x1 - x0) / cell) as usize + 3;
        let ny = ((y1 - y0) / cell) as usize + 3;
        let mut class =
            SizeClass { origin, cell, nx, ny, largest_radius, start: vec![0; nx * ny + 1], members: vec![0; count] };
        let cells: Vec<usize> = (0..count).map(|k| class.cell_of(position[index(k)])).collect();
        for &c in &cells {
            class.start[c + 1] += 1;
        }
        for c in 0..nx * ny {
            class.start[c + 1] += class.start[c];
        }
        // Filled in ascending order: each cell lists its discs by index.
        let mut fill = class.start.clone();
        for (k, &c) in cells.iter().enumerate() {
            class.members[fill[c] as usize] = index(k) as u32;
            fill[c] += 1;
        }
        class
    }

    // `max` then `min` rather than `clamp`, which checks its bounds on
    // every call; a NaN lands in cell 0 either way.
    #[inline]
    fn column(&self, x: f64) -> usize {
        ((x - self.origin.x) / self.cell).max(0.0).min((self.nx - 1) as f64) as usize
    }

    #[inline]
    fn row(&self, y: f64) -> usize {
        ((y - self.origin.y) / self.cell).max(0.0).min((self.ny - 1) as f64) as usize
    }

    fn cell_of(&self, p: Vect) -> usize {
        self.row(p.y) * self.nx + self.column(p.x)
    }

    /// The cells holding every member within `reach` of `p`. The reach is
    /// widened by far more than rounding, so a pair at the edge is kept.
    #[inline]
    fn cells_within(&self, p: Vect, reach: f64) -> CellRange {
        let reach = reach * (1.0 + 1e-9);
        [self.column(p.x - reach), self.column(p.x + reach), self.row(p.y - reach), self.row(p.y + reach)]
    }

    /// The members filed in the cells `[x0, x1]` of row `cy`, one slice.
    #[inline]
    fn row_members(&self, cy: usize, x0: usize, x1: usize) -> &[u32] {
        let row = cy * self.nx;
        &self.members[self.start[row + x0] as usize..self.start[row + x1 + 1] as usize]
    }
}

impl CellGrid {
    /// Grids over discs at `position` with `radius`, able to find every pair
    /// within r_i + r_j + `margin` (m) of each other.
    pub fn build(position: &[Vect], radius: &[f64], margin: f64) -> CellGrid {
        assert_eq!(position.len(), radius.len(), "one radius per position");
        let (smallest, largest) = radius.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
        if position.is_empty() {
            return CellGrid { classes: Vec::new(), margin };
        }
        // Most specimens' discs fit one band: no list of members to make.
        if largest < 2.0 * smallest {
            return CellGrid { classes: vec![SizeClass::build(position, radius, radius.len(), |k| k, margin)], margin };
        }
        let mut banded: Vec<Vec<u32>> = vec![Vec::new(); MAX_SIZE_CLASSES];
        for (i, &r) in radius.iter().enumerate() {
            let (mut band, mut upper) = (0, 2.0 * smallest);
            while r >= upper && band + 1 < MAX_SIZE_CLASSES {
                (band, upper) = (band + 1, 2.0 * upper);
            }
            banded[band].push(i as u32);
        }
        let classes = banded
            .iter()
            .filter(|members| !members.is_empty())
            .map(|members| SizeClass::build(position, radius, members.len(), |k| members[k] as usize, margin))
            .collect();
        CellGrid { classes, margin }
    }

    /// Every disc that may lie within `radius` + r_j + the margin of `p`
    /// (as positioned when the grid was built), and others.
    pub fn near(&self, p: Vect, radius: f64) -> impl Iterator<Item = usize> + '_ {
        self.classes.iter().flat_map(move |class| {
            let [x0, x1, y0, y1] = class.cells_within(p, radius + class.largest_radius + self.margin);
            (y0..=y1).flat_map(move |cy| class.row_members(cy, x0, x1).iter().map(|&j| j as usize))
        })
    }

    /// Every pair (i < j) whose centres are within `reach(i, j)` and that `keep`s, sorted.
    /// `reach(i, j)` must not exceed r_i + r_j + the margin the grid was
    /// built for. `keep` is asked only about pairs already within reach.
    /// Runs of particles are searched on the pool's threads and joined in
    /// particle order, so the list does not depend on the thread count.
    pub fn pairs_within(
        &self,
        position: &[Vect],
        radius: &[f64],
        reach: impl Fn(usize, usize) -> f64 + Sync,
        keep: impl Fn(usize, usize) -> bool + Sync,
    ) -> Vec<[u32; 2]> {
        const RUN: usize = 1024;
        self.pairs_within_on(position, radius, position.len().div_ceil(RUN), &on_pool, reach, keep)
    }

    /// [`pairs_within`](Self::pairs_within) in `runs` runs of consecutive
    /// particles, which `fan_out(runs, job)` calls `job` for, each once, on
    /// whatever threads it has: a solver's team, so that its helpers do not
    /// spin while a pool's threads want their cores.
    pub fn pairs_within_on(
        &self,
        position: &[Vect],
        radius: &[f64],
        runs: usize,
        fan_out: &dyn Fn(usize, &(dyn Fn(usize) + Sync)),
        reach: impl Fn(usize, usize) -> f64 + Sync,
        keep: impl Fn(usize, usize) -> bool + Sync,
    ) -> Vec<[u32; 2]> {
        assert_eq!(position.len(), radius.len(), "one radius per position");
        let runs = runs.clamp(1, position.len().max(1));
        let per = position.len().div_ceil(runs);
        let run_of = |first: usize, run: &[Vect]| {
            let mut out = Vec::new();
            for (k, p) in run.iter().enumerate() {
                let i = first + k;
                // Each particle's partners sorted on their own: i ascends, so the whole list is sorted.
                let start = out.len();
                for class in &self.classes {
                    let [x0, x1, y0, y1] = class.cells_within(*p, radius[i] + class.largest_radius + self.margin);
                    for cy in y0..=y1 {
                        for &j in class.row_members(cy, x0, x1) {
                            let j = j as usize;
                            if j <= i {
                                continue;
                            }
                            let r = reach(i, j);
                            if (position[j] - p).norm_squared() < r * r && keep(i, j) {
                                out.push([i as u32, j as u32]);
                            }
                        }
                    }
                }
                out[start..].sort_unstable();
            }
            out
        };
        if runs == 1 {
            return run_of(0, position);
        }
        let found: Vec<Mutex<Vec<[u32; 2]>>> = (0..runs).map(|_| Mutex::new(Vec::new())).collect();
        fan_out(runs, &|r| {
            let first = (r * per).min(position.len());
            let run = &position[first..(first + per).min(position.len())];
            *found[r].lock().unwrap() = run_of(first, run);
        });
        found.into_iter().flat_map(|run| run.into_inner().unwrap()).collect()
    }
}

/// `job(0..items)` on the pool's threads.
fn on_pool(items: usize, job: &(dyn Fn(usize) + Sync)) {
    if rayon::current_num_threads() == 1 {
        (0..items).for_each(job);
    } else {
        (0..items).into_par_iter().for_each(job);
    }
}

/// For each particle, the interactions touching it, in a fixed order so that
/// force sums do not depend on how the work was split between threads.
/// Entry `2·k` means "i-side of interaction k", `2·k + 1` the j-side.
#[derive(Clone, Debug, Default)]
pub struct Incidence {
    pub start: Vec<u32>,
    pub entry: Vec<u32>,
}

impl Incidence {
    pub fn build(n_particles: usize, pairs: &[[u32; 2]]) -> Incidence {
        let mut start = vec![0u32; n_particles + 1];
        for p in pairs {
            start[p[0] as usize + 1] += 1;
            start[p[1] as usize + 1] += 1;
        }
        for i in 0..n_particles {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut entry = vec![0u32; 2 * pairs.len()];
        for (k, p) in pairs.iter().enumerate() {
            for side in 0..2 {
                let a = p[side] as usize;
                entry[fill[a] as usize] = 2 * k as u32 + side as u32;
                fill[a] += 1;
            }
        }
        Incidence { start, entry }
    }

    pub fn of(&self, particle: usize) -> &[u32] {
        &self.entry[self.start[particle] as usize..self.start[particle + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Discs scattered at pseudo-random over a 40 × 10 box, a few far outside
    /// the grid's percentile box (clamped onto its border cells).
    fn scattered(n: usize) -> (Vec<Vect>, Vec<f64>) {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut position: Vec<Vect> = (0..n).map(|_| Vect::new(40.0 * next(), 10.0 * next())).collect();
        position[5] = Vect::new(-60.0, 5.0);
        position[6] = Vect::new(-60.3, 5.2);
        let radius = (0..n).map(|_| 0.2 + 0.3 * next()).collect();
        (position, radius)
    }

    /// Every pair a brute-force search finds within `reach` and `keep`s, sorted.
    fn brute_force(
        position: &[Vect],
        reach: impl Fn(usize, usize) -> f64,
        keep: impl Fn(usize, usize) -> bool,
    ) -> Vec<[u32; 2]> {
        let mut expected = Vec::new();
        for i in 0..position.len() {
            for j in i + 1..position.len() {
                if (position[j] - position[i]).norm() < reach(i, j) && keep(i, j) {
                    expected.push([i as u32, j as u32]);
                }
            }
        }
        expected
    }

    #[test]
    fn every_split_finds_the_pairs_a_brute_force_search_does() {
        let (position, radius) = scattered(3000);
        let reach = |i: usize, j: usize| radius[i] + radius[j];
        let keep = |i: usize, j: usize| (i + j) % 7 != 0;
        let expected = brute_force(&position, reach, keep);
        assert!(expected.len() > 1000, "a test with few pairs proves little: {}", expected.len());
        assert!(expected.contains(&[5, 6]), "the far pair is in reach");
        let grid = CellGrid::build(&position, &radius, 0.0);
        assert_eq!(grid.classes.len(), 2, "radii 0.2–0.5 span two bands");
        assert_eq!(grid.pairs_within(&position, &radius, reach, keep), expected);
        let in_turn = |items: usize, job: &(dyn Fn(usize) + Sync)| (0..items).rev().for_each(job);
        for runs in [0, 1, 2, 3, 7, 32, 5000] {
            assert_eq!(grid.pairs_within_on(&position, &radius, runs, &in_turn, reach, keep), expected, "{runs} runs");
        }
    }

    /// A joint's mix: a layer of small discs between two rows of discs five
    /// times larger, and a few of each flung far outside the grids' boxes.
    fn layered(n_small: usize) -> (Vec<Vect>, Vec<f64>) {
        let (mut position, mut radius) = scattered(n_small);
        for (p, r) in position.iter_mut().zip(&mut radius) {
            (p.y, *r) = (0.1 * p.y, 0.2 * *r);
        }
        for k in 0..80 {
            for (y, r) in [(-0.45, 0.45), (1.45, 0.42)] {
                position.push(Vect::new(0.5 * k as f64 + 0.07 * (k % 3) as f64, y));
                radius.push(r);
            }
        }
        position[7] = Vect::new(90.0, -30.0);
        let last = position.len() - 1;
        position[last] = Vect::new(90.2, -30.1);
        (position, radius)
    }

    #[test]
    fn discs_of_very_different_sizes_find_every_pair_a_brute_force_search_does() {
        let (position, radius) = layered(4000);
        let skin = 0.03;
        let reach = |i: usize, j: usize| radius[i] + radius[j] + skin;
        let expected = brute_force(&position, reach, |_, _| true);
        let small = |i: u32| radius[i as usize] < 0.2;
        assert!(expected.iter().filter(|&&[i, j]| small(i) != small(j)).count() > 100, "small discs touch large ones");
        assert!(expected.contains(&[7, position.len() as u32 - 1]), "the far pair of mixed sizes is in reach");
        let grid = CellGrid::build(&position, &radius, skin);
        assert_eq!(grid.classes.len(), 3, "the small discs in two bands, the large in a third");
        for class in &grid.classes {
            let cells = class.nx * class.ny;
            assert!(cells < 10 * class.members.len() + 100, "the flung discs inflated a grid to {cells} cells");
        }
        assert_eq!(grid.pairs_within(&position, &radius, reach, |_, _| true), expected);
        // `near` offers every disc within the query's reach, of either size.
        for i in (0..position.len()).step_by(37).chain([7]) {
            let mut offered: Vec<usize> = grid.near(position[i], radius[i]).collect();
            offered.sort_unstable();
            for j in 0..position.len() {
                if (position[j] - position[i]).norm() < reach(i, j) {
                    assert!(offered.binary_search(&j).is_ok(), "disc {j} is within reach of {i} but not offered");
                }
            }
        }
    }
}
