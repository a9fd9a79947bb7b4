//! Contact detection: a uniform cell grid over the particles' current bounding
//! box, rebuilt only once some particle has moved more than half the skin.

use crate::dim::Vect;

pub struct CellGrid {
    origin: Vect,
    cell: f64,
    nx: usize,
    ny: usize,
    /// Particles sorted by cell, and where each cell's run starts (counting sort).
    start: Vec<u32>,
    members: Vec<u32>,
}

impl CellGrid {
    pub fn build(position: &[Vect], cell: f64) -> CellGrid {
        let mut lo = Vect::repeat(f64::INFINITY);
        let mut hi = Vect::repeat(f64::NEG_INFINITY);
        for p in position {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if position.is_empty() {
            lo = Vect::zeros();
            hi = Vect::zeros();
        }
        let nx = (((hi.x - lo.x) / cell).floor() as usize + 1).max(1);
        let ny = (((hi.y - lo.y) / cell).floor() as usize + 1).max(1);
        let mut grid = CellGrid {
            origin: lo,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            members: vec![0; position.len()],
        };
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

    fn cell_of(&self, p: Vect) -> usize {
        let ix = (((p.x - self.origin.x) / self.cell) as usize).min(self.nx - 1);
        let iy = (((p.y - self.origin.y) / self.cell) as usize).min(self.ny - 1);
        iy * self.nx + ix
    }

    /// Every pair (i < j) whose centres are within `reach(i, j)`, sorted.
    pub fn pairs_within(
        &self,
        position: &[Vect],
        mut reach: impl FnMut(usize, usize) -> Option<f64>,
    ) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for (i, p) in position.iter().enumerate() {
            let ix = (((p.x - self.origin.x) / self.cell) as usize).min(self.nx - 1);
            let iy = (((p.y - self.origin.y) / self.cell) as usize).min(self.ny - 1);
            for cy in iy.saturating_sub(1)..=(iy + 1).min(self.ny - 1) {
                for cx in ix.saturating_sub(1)..=(ix + 1).min(self.nx - 1) {
                    let c = cy * self.nx + cx;
                    for &j in &self.members[self.start[c] as usize..self.start[c + 1] as usize] {
                        let j = j as usize;
                        if j <= i {
                            continue;
                        }
                        if let Some(r) = reach(i, j) {
                            if (position[j] - p).norm_squared() < r * r {
                                out.push([i as u32, j as u32]);
                            }
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out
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
