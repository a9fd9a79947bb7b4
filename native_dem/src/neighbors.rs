//! Contact detection: a uniform cell grid over the particles' current bounding
//! box, rebuilt only once some particle has moved more than half the skin.

use std::sync::Mutex;

use rayon::prelude::*;

use crate::dim::Vect;

/// A dense cell grid over the bulk of the particles. Its box spans the 1st to
/// 99th percentile of positions, and particles outside it are clamped onto
/// its border cells: clamping never separates two nearby particles by more
/// than one cell, so no pair is missed, and a fragment flying far from the
/// specimen cannot inflate the grid.
pub struct CellGrid {
    origin: Vect,
    cell: f64,
    nx: usize,
    ny: usize,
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

impl CellGrid {
    pub fn build(position: &[Vect], cell: f64) -> CellGrid {
        let (mut origin, mut nx, mut ny) = (Vect::zeros(), 1, 1);
        if !position.is_empty() {
            let (x0, x1) = percentile_range(&mut position.iter().map(|p| p.x).collect::<Vec<_>>());
            let (y0, y1) = percentile_range(&mut position.iter().map(|p| p.y).collect::<Vec<_>>());
            origin = Vect::new(x0 - cell, y0 - cell);
            nx = ((x1 - x0) / cell) as usize + 3;
            ny = ((y1 - y0) / cell) as usize + 3;
        }
        let mut grid = CellGrid { origin, cell, nx, ny, start: vec![0; nx * ny + 1], members: vec![0; position.len()] };
        let cells: Vec<usize> = position.iter().map(|p| grid.cell_of(*p)).collect();
        for &c in &cells {
            grid.start[c + 1] += 1;
        }
        for c in 0..nx * ny {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        for (i, &c) in cells.iter().enumerate() {
            grid.members[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        grid
    }

    #[inline]
    fn coords(&self, p: Vect) -> (usize, usize) {
        let fx = ((p.x - self.origin.x) / self.cell).clamp(0.0, (self.nx - 1) as f64);
        let fy = ((p.y - self.origin.y) / self.cell).clamp(0.0, (self.ny - 1) as f64);
        (fx as usize, fy as usize)
    }

    fn cell_of(&self, p: Vect) -> usize {
        let (ix, iy) = self.coords(p);
        iy * self.nx + ix
    }

    /// Particles filed in the 3×3 cells around `p` (as positioned when the grid was built).
    pub fn near(&self, p: Vect) -> impl Iterator<Item = usize> + '_ {
        let (ix, iy) = self.coords(p);
        let (y0, y1) = (iy.saturating_sub(1), (iy + 1).min(self.ny - 1));
        let (x0, x1) = (ix.saturating_sub(1), (ix + 1).min(self.nx - 1));
        (y0..=y1).flat_map(move |cy| {
            let row = cy * self.nx;
            self.members[self.start[row + x0] as usize..self.start[row + x1 + 1] as usize].iter().map(|&j| j as usize)
        })
    }

    /// Every pair (i < j) whose centres are within `reach(i, j)` and that `keep`s, sorted.
    /// `keep` is asked only about pairs already within reach. Runs of particles
    /// are searched on the pool's threads and joined in particle order, so
    /// the list does not depend on the thread count.
    pub fn pairs_within(
        &self,
        position: &[Vect],
        reach: impl Fn(usize, usize) -> f64 + Sync,
        keep: impl Fn(usize, usize) -> bool + Sync,
    ) -> Vec<[u32; 2]> {
        const RUN: usize = 1024;
        self.pairs_within_on(position, position.len().div_ceil(RUN), &on_pool, reach, keep)
    }

    /// [`pairs_within`](Self::pairs_within) in `runs` runs of consecutive
    /// particles, which `fan_out(runs, job)` calls `job` for, each once, on
    /// whatever threads it has: a solver's team, so that its helpers do not
    /// spin while a pool's threads want their cores.
    pub fn pairs_within_on(
        &self,
        position: &[Vect],
        runs: usize,
        fan_out: &dyn Fn(usize, &(dyn Fn(usize) + Sync)),
        reach: impl Fn(usize, usize) -> f64 + Sync,
        keep: impl Fn(usize, usize) -> bool + Sync,
    ) -> Vec<[u32; 2]> {
        let runs = runs.clamp(1, position.len().max(1));
        let per = position.len().div_ceil(runs);
        let run_of = |first: usize, run: &[Vect]| {
            let mut out = Vec::new();
            for (k, p) in run.iter().enumerate() {
                let i = first + k;
                // Each particle's partners sorted on their own: i ascends, so the whole list is sorted.
                let start = out.len();
                let (ix, iy) = self.coords(*p);
                for cy in iy.saturating_sub(1)..=(iy + 1).min(self.ny - 1) {
                    for cx in ix.saturating_sub(1)..=(ix + 1).min(self.nx - 1) {
                        let c = cy * self.nx + cx;
                        for &j in &self.members[self.start[c] as usize..self.start[c + 1] as usize] {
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

    #[test]
    fn every_split_finds_the_pairs_a_brute_force_search_does() {
        let (position, radius) = scattered(3000);
        let reach = |i: usize, j: usize| radius[i] + radius[j];
        let keep = |i: usize, j: usize| (i + j) % 7 != 0;
        let mut expected = Vec::new();
        for i in 0..position.len() {
            for j in i + 1..position.len() {
                if (position[j] - position[i]).norm() < reach(i, j) && keep(i, j) {
                    expected.push([i as u32, j as u32]);
                }
            }
        }
        assert!(expected.len() > 1000, "a test with few pairs proves little: {}", expected.len());
        assert!(expected.contains(&[5, 6]), "the far pair is in reach");
        let grid = CellGrid::build(&position, 1.0);
        assert_eq!(grid.pairs_within(&position, reach, keep), expected);
        let in_turn = |items: usize, job: &(dyn Fn(usize) + Sync)| (0..items).rev().for_each(job);
        for runs in [0, 1, 2, 3, 7, 32, 5000] {
            assert_eq!(grid.pairs_within_on(&position, runs, &in_turn, reach, keep), expected, "{runs} runs");
        }
    }
}
