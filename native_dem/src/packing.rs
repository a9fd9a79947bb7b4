//! Specimen packings: where particles sit before any bond exists.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::dim::{self, Vect};
use crate::neighbors::CellGrid;
use crate::world::unchecked;

#[derive(Clone, Debug, Default)]
pub struct Packing {
    pub position: Vec<Vect>,
    pub radius: Vec<f64>,
}

impl Packing {
    /// 1 − (particle volume)/(box volume), overlaps counted twice as PFC does.
    pub fn porosity(&self, width: f64, height: f64) -> f64 {
        let solid: f64 = self.radius.iter().map(|&r| dim::particle_volume(r)).sum();
        1.0 - solid / (width * height * dim::THICKNESS_M)
    }

    /// Pairs whose surface gap is at most `gap_tolerance` (m), sorted.
    pub fn touching_pairs(&self, gap_tolerance: f64) -> Vec<[u32; 2]> {
        let grid = CellGrid::build(&self.position, &self.radius, gap_tolerance);
        grid.pairs_within(
            &self.position,
            &self.radius,
            |i, j| self.radius[i] + self.radius[j] + gap_tolerance,
            |_, _| true,
        )
    }
}

/// The discs' numbers in order of their coordinate along the longer side
/// of their bounding box, ties by number: how the solver's threads cut a
/// specimen into slabs (`shares.rs`), and how a scene is numbered to match.
pub fn order_along_longer_side(position: &[Vect]) -> Vec<u32> {
    let (lo, hi) = position
        .iter()
        .fold((Vect::repeat(f64::INFINITY), Vect::repeat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    let axis = if hi.x - lo.x >= hi.y - lo.y { 0 } else { 1 };
    let mut order: Vec<u32> = (0..position.len() as u32).collect();
    order.sort_by(|&a, &b| position[a as usize][axis].total_cmp(&position[b as usize][axis]).then(a.cmp(&b)));
    order
}

impl Packing {
    /// The same discs, numbered band by band along the longer side of the
    /// `width × height` box, and across each band (one largest diameter wide).
    /// Neighbours then sit close in memory, and the solver's slabs
    /// (`shares.rs`) are nearly runs of consecutive discs, so threads seldom
    /// write the same cache line.
    pub fn numbered_in_bands(self, width_m: f64, height_m: f64) -> Packing {
        let band = 2.0 * self.radius.iter().cloned().fold(0.0, f64::max);
        let (along, across) = if width_m >= height_m { (0, 1) } else { (1, 0) };
        let key = |k: usize| ((self.position[k][along] / band).floor() as i64, self.position[k][across]);
        let mut order: Vec<usize> = (0..self.position.len()).collect();
        order.sort_by(|&a, &b| {
            let ((band_a, x_a), (band_b, x_b)) = (key(a), key(b));
            band_a.cmp(&band_b).then(x_a.total_cmp(&x_b)).then(a.cmp(&b))
        });
        Packing {
            position: order.iter().map(|&k| self.position[k]).collect(),
            radius: order.iter().map(|&k| self.radius[k]).collect(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpansiveSpec {
    pub width_m: f64,
    pub height_m: f64,
    pub rmin_m: f64,
    pub rmax_m: f64,
    pub porosity: f64,
    pub seed: u64,
}

/// Expansive packing (the PFC recipe): radii uniform in [rmin, rmax] until
/// the solid fraction reaches 1 − porosity, discs dropped at random at a
/// fraction of their size, then grown in place and relaxed against rigid
/// walls by frictionless, heavily damped dynamics.
pub fn expansive(spec: &ExpansiveSpec) -> Packing {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let target = (1.0 - spec.porosity) * spec.width_m * spec.height_m * dim::THICKNESS_M;
    let mut radius = Vec::new();
    let mut solid = 0.0;
    while solid < target {
        let r = if spec.rmax_m > spec.rmin_m { rng.random_range(spec.rmin_m..spec.rmax_m) } else { spec.rmin_m };
        solid += dim::particle_volume(r);
        radius.push(r);
    }
    let position: Vec<Vect> = radius
        .iter()
        .map(|&r| {
            let x = rng.random_range(r..(spec.width_m - r).max(r * (1.0 + 1e-9)));
            let y = rng.random_range(r..(spec.height_m - r).max(r * (1.0 + 1e-9)));
            Vect::new(x, y)
        })
        .collect();
    let mut packing = Packing { position, radius };
    relax(&mut packing, spec);
    packing.numbered_in_bands(spec.width_m, spec.height_m)
}

/// The relaxation, compiled for AVX2 on a CPU that has it: the discs'
/// loops then run four lanes wide. No fused multiply-add either way, so
/// the packing has the same bits on every CPU.
fn relax(packing: &mut Packing, spec: &ExpansiveSpec) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx2() {
        // SAFETY: this CPU has AVX2.
        return unsafe { relax_avx2(packing, spec) };
    }
    relax_steps(packing, spec)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn relax_avx2(packing: &mut Packing, spec: &ExpansiveSpec) {
    relax_steps(packing, spec)
}

#[inline(always)]
fn relax_steps(packing: &mut Packing, spec: &ExpansiveSpec) {
    const GROW_STEPS: usize = 3000;
    const SETTLE_STEPS: usize = 2000;
    const START_SCALE: f64 = 0.5;
    let n = packing.radius.len();
    let final_radius = packing.radius.clone();
    // Dimensionless dynamics: unit stiffness, mass ∝ area; only the final positions matter.
    let mass: Vec<f64> = final_radius.iter().map(|&r| r * r).collect();
    let dt = 0.3 * mass.iter().cloned().fold(f64::INFINITY, f64::min).sqrt();
    let skin = 0.5 * spec.rmin_m;
    let mut velocity = vec![Vect::zeros(); n];
    let mut force = vec![Vect::zeros(); n];
    let mut pairs = Vec::new();
    let mut at_build: Vec<Vect> = Vec::new();
    for step in 0..GROW_STEPS + SETTLE_STEPS {
        let scale = START_SCALE + (1.0 - START_SCALE) * (step as f64 / GROW_STEPS as f64).min(1.0);
        for (r, &rf) in packing.radius.iter_mut().zip(&final_radius) {
            *r = rf * scale;
        }
        let stale = at_build.is_empty()
            || packing.position.iter().zip(&at_build).any(|(p, q)| (p - q).norm_squared() > 0.25 * skin * skin);
        if stale || step <= GROW_STEPS && step % 50 == 0 {
            let radius = &packing.radius;
            let grid = CellGrid::build(&packing.position, radius, skin);
            pairs = grid.pairs_within(&packing.position, radius, |i, j| radius[i] + radius[j] + skin, |_, _| true);
            at_build = packing.position.clone();
            assert!(pairs.iter().all(|&[i, j]| i.max(j) < n as u32), "a pair of discs that do not exist");
        }
        // SAFETY: the pairs' indices were checked against n when they were found.
        unsafe { push_apart(&pairs, &packing.position, &packing.radius, &mut force) };
        let walls = packing.radius.iter().zip(packing.position.iter_mut()).zip(force.iter_mut());
        for (((&r, p), f), (v, &m)) in walls.zip(velocity.iter_mut().zip(&mass)) {
            // Taken, and left zero for the next step's pushes.
            let mut f = std::mem::replace(f, Vect::zeros());
            f.x += (r - p.x).max(0.0) - (p.x + r - spec.width_m).max(0.0);
            f.y += (r - p.y).max(0.0) - (p.y + r - spec.height_m).max(0.0);
            // Strong local damping settles the packing without a velocity-dependent bias.
            let drive = Vect::from_fn(|d, _| f[d] - 0.7 * f[d].abs() * v[d].signum());
            *v += drive * (dt / m);
            *p += *v * dt;
        }
    }
    packing.radius = final_radius;
}

/// Each overlapping pair pushes its discs apart by their overlap, in pair
/// order.
///
/// # Safety
/// Every index of `pairs` is below `position.len()`.
#[inline(always)]
unsafe fn push_apart(pairs: &[[u32; 2]], position: &[Vect], radius: &[f64], force: &mut [Vect]) {
    let n = position.len();
    assert!(radius.len() == n && force.len() == n);
    for &[i, j] in pairs {
        let (i, j) = (i as usize, j as usize);
        debug_assert!(i < n && j < n);
        // SAFETY: i, j < n by the caller's contract, and every slice holds n.
        unsafe {
            let d = *unchecked(position, j) - *unchecked(position, i);
            let dist = d.norm();
            let overlap = *unchecked(radius, i) + *unchecked(radius, j) - dist;
            if overlap > 0.0 && dist > 0.0 {
                let push = d * (overlap / dist);
                *force.get_unchecked_mut(j) += push;
                *force.get_unchecked_mut(i) -= push;
            }
        }
    }
}

/// Hexagonal (triangular-lattice) packing of equal discs of radius `r` filling
/// `width × height`; rows run along x, so bonds lie at 0°, 60° and 120°.
pub fn hexagonal(width_m: f64, height_m: f64, r: f64) -> Packing {
    let row_pitch = r * 3f64.sqrt();
    let rows = ((height_m - 2.0 * r) / row_pitch).floor() as usize + 1;
    let mut packing = Packing::default();
    for row in 0..rows {
        let offset = if row % 2 == 1 { r } else { 0.0 };
        let per_row = ((width_m - 2.0 * r - offset) / (2.0 * r)).floor() as usize + 1;
        for c in 0..per_row {
            packing.position.push(Vect::new(r + offset + 2.0 * r * c as f64, r + row_pitch * row as f64));
            packing.radius.push(r);
        }
    }
    packing
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The relaxation compiled for AVX2, where this CPU has it, and for every
    /// CPU of the architecture put every disc in the same place.
    #[test]
    fn the_packing_has_the_same_bits_on_every_instruction_set() {
        let spec =
            ExpansiveSpec { width_m: 3e-3, height_m: 5e-3, rmin_m: 1e-4, rmax_m: 1.6e-4, porosity: 0.1, seed: 11 };
        let fresh = expansive(&ExpansiveSpec { seed: 12, ..spec });
        let mut dispatched = Packing { position: fresh.position.clone(), radius: fresh.radius.clone() };
        let mut portable = dispatched.clone();
        relax(&mut dispatched, &spec);
        relax_steps(&mut portable, &spec);
        let bits = |p: &Packing| p.position.iter().map(|x| (x.x.to_bits(), x.y.to_bits())).collect::<Vec<_>>();
        assert_eq!(bits(&dispatched), bits(&portable));
        assert_ne!(bits(&dispatched), bits(&fresh), "the relaxation moved the discs");
    }

    #[test]
    fn banded_numbering_keeps_the_discs_and_puts_neighbours_close_in_memory() {
        let spec =
            ExpansiveSpec { width_m: 4e-3, height_m: 16e-3, rmin_m: 1e-4, rmax_m: 1.5e-4, porosity: 0.1, seed: 3 };
        let packing = expansive(&spec);
        let discs_of = |p: &Packing| -> Vec<(u64, u64, u64)> {
            let mut discs: Vec<_> =
                p.position.iter().zip(&p.radius).map(|(x, r)| (x.x.to_bits(), x.y.to_bits(), r.to_bits())).collect();
            discs.sort_unstable();
            discs
        };
        let scrambled = Packing {
            position: packing.position.iter().rev().copied().collect(),
            radius: packing.radius.iter().rev().copied().collect(),
        };
        let renumbered = scrambled.numbered_in_bands(spec.width_m, spec.height_m);
        assert_eq!(renumbered.position, packing.position, "the numbering depends on positions only");
        assert_eq!(discs_of(&packing), discs_of(&renumbered), "the same discs");
        // Bands run across the 4 mm side: about 4 / 0.25 = 16 discs each, so a
        // touching neighbour is at most a band or two away in number.
        let pairs = packing.touching_pairs(0.05 * spec.rmin_m);
        let mean_gap = pairs.iter().map(|&[i, j]| (j - i) as f64).sum::<f64>() / pairs.len() as f64;
        assert!(mean_gap < 40.0, "neighbours are {mean_gap:.0} apart in number among {}", packing.position.len());
        let along = |k: usize| packing.position[k].y;
        assert!(along(0) < along(packing.position.len() - 1), "bands follow the longer side (y)");
    }
}
