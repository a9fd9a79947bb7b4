//! The native bond stage for an engine that keeps the discs' state itself
//! (the LIGGGHTS callback): the bond lanes (`bond_lanes.rs`) over bonds in
//! their own order, four per instruction where the CPU has AVX2, with the
//! bits [`SoftBond::update`] gives one bond at a time.

use crate::bond_lanes::{ConstantColumns, HistoryColumns, Lanes, CHUNK};
use crate::dim::Vect;
use crate::laws::{BondHistory, BondLaw, BondState, SoftBond};

/// What one bond that was not broken did over a step.
#[derive(Clone, Copy, Debug)]
pub struct BondStep {
    pub bond: usize,
    pub before: BondState,
    pub after: BondState,
    /// The kick on j (i gets its opposite) and the torques on i and j; zero
    /// for a bond that broke in the step.
    pub on_j: Vect,
    pub torque_i: f64,
    pub torque_j: f64,
}

pub struct BondBatch {
    pair: Vec<[u32; 2]>,
    law: Vec<SoftBond>,
    constants: Vec<ConstantColumns>,
    /// Some bond follows a law with a strength scale.
    scaled: bool,
    lanes: Box<Lanes>,
    /// The chunk's histories before the step, copied from the caller's, and after it.
    before: Box<HistoryColumns>,
    after: Box<HistoryColumns>,
    avx2: bool,
    /// One more than the highest disc a bond names.
    discs_named: usize,
}

impl BondBatch {
    /// Bonds `k` = 0, 1, … between discs `pair[k]`, following `law[k]`, with
    /// a normal dashpot `dashpot[k]` (N·s/m).
    pub fn new(pair: Vec<[u32; 2]>, law: Vec<SoftBond>, dashpot: &[f64]) -> BondBatch {
        assert!(law.len() == pair.len() && dashpot.len() == pair.len(), "bonds, laws and dashpots disagree in number");
        let mut constants = vec![ConstantColumns::default(); pair.len().div_ceil(CHUNK)];
        for (k, (law, &dashpot)) in law.iter().zip(dashpot).enumerate() {
            constants[k / CHUNK].set(k % CHUNK, law, dashpot);
        }
        let avx2 = crate::cpu::has_avx2();
        let scaled = law.iter().any(|b| b.law != BondLaw::Soft);
        let discs_named = pair.iter().flatten().map(|&p| p as usize + 1).max().unwrap_or(0);
        BondBatch {
            pair,
            law,
            constants,
            scaled,
            lanes: Box::default(),
            before: Box::default(),
            after: Box::default(),
            avx2,
            discs_named,
        }
    }

    /// Each bond's law, in bond order.
    pub fn laws(&self) -> &[SoftBond] {
        &self.law
    }

    /// Steps every bond not broken before the step over `dt`, from the discs'
    /// positions `x`, velocities `v` and spins `w` (and each disc's
    /// dilatation J − 1, empty when no law reads it): writes its history and
    /// hands `each` what it did, in bond order.
    pub fn step(
        &mut self,
        (x, v, w): (&[Vect], &[Vect], &[f64]),
        dilatation: &[f64],
        history: &mut [BondHistory],
        dt: f64,
        each: impl FnMut(BondStep),
    ) {
        assert!(history.len() == self.pair.len(), "one history per bond");
        assert!(v.len() == x.len() && w.len() == x.len() && (dilatation.is_empty() || dilatation.len() == x.len()));
        assert!(self.discs_named <= x.len(), "a bond names a missing disc");
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only on a CPU that has AVX2.
            return unsafe { self.step_avx2((x, v, w), dilatation, history, dt, each) };
        }
        self.step_chunks((x, v, w), dilatation, history, dt, each)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_avx2(
        &mut self,
        state: (&[Vect], &[Vect], &[f64]),
        dilatation: &[f64],
        history: &mut [BondHistory],
        dt: f64,
        each: impl FnMut(BondStep),
    ) {
        self.step_chunks(state, dilatation, history, dt, each)
    }

    #[inline(always)]
    fn step_chunks(
        &mut self,
        (x, v, w): (&[Vect], &[Vect], &[f64]),
        dilatation: &[f64],
        history: &mut [BondHistory],
        dt: f64,
        mut each: impl FnMut(BondStep),
    ) {
        let (lanes, before, after) = (&mut *self.lanes, &mut *self.before, &mut *self.after);
        for (c, constants) in self.constants.iter().enumerate() {
            let first = c * CHUNK;
            let pairs = &self.pair[first..(first + CHUNK).min(self.pair.len())];
            lanes.start_chunk(pairs.len());
            for (l, &[i, j]) in pairs.iter().enumerate() {
                let (i, j) = (i as usize, j as usize);
                lanes.gather(l, x[i], x[j], v[i], v[j], w[i], w[j]);
                before.set(l, &history[first + l]);
                if self.scaled {
                    let law = &self.law[first + l];
                    let around = if dilatation.is_empty() { 0.0 } else { 0.5 * (dilatation[i] + dilatation[j]) };
                    lanes.set_strength_scale(l, law.law.strength_scale(law.dilatation_sensitivity, around));
                }
            }
            if self.scaled {
                lanes.run_laws::<true>(before, after, constants, dt);
            } else {
                lanes.run_laws::<false>(before, after, constants, dt);
            }
            for l in 0..pairs.len() {
                let state_before = before.state(l);
                if state_before.is_broken() {
                    continue;
                }
                let now = after.get(l);
                history[first + l] = now;
                let (on_j, torque_i, torque_j) =
                    if now.state.is_broken() { (Vect::zeros(), 0.0, 0.0) } else { lanes.kick(l) };
                each(BondStep { bond: first + l, before: state_before, after: now.state, on_j, torque_i, torque_j });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::dim;
    use crate::laws::{BondResponse, SoftBondParams};

    /// Bonds around and past their onset, some broken already, with and
    /// without a law that reads the dilatation, over more than one chunk:
    /// every history and kick has the bits of `SoftBond::update` one bond at
    /// a time, and broken bonds are left alone.
    #[test]
    fn a_batch_gives_the_bits_of_one_bond_at_a_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for scaled in [false, true] {
            let discs = 300;
            let (mut x, mut v, mut w, mut dilatation) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for _ in 0..discs {
                x.push(Vect::new(rng.random_range(0.0..1e-2), rng.random_range(0.0..1e-2)));
                v.push(Vect::new(rng.random_range(-1e-2..1e-2), rng.random_range(-1e-2..1e-2)));
                w.push(rng.random_range(-1.0..1.0));
                dilatation.push(rng.random_range(-0.2..0.9));
            }
            let (mut pair, mut law, mut dashpot, mut history) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for k in 0..150 {
                let (i, j) = (rng.random_range(0..discs), rng.random_range(0..discs));
                if i == j {
                    continue;
                }
                let (ri, rj) = (rng.random_range(1e-4..2e-4), rng.random_range(1e-4..2e-4));
                let mut params = SoftBondParams::table4();
                if scaled && k % 2 == 0 {
                    params.law = BondLaw::VoidGrowth;
                    params.dilatation_sensitivity = 2.0;
                }
                let distance = (x[j] - x[i]).norm();
                // Rest lengths that put the bonds short of, near and past their onset.
                let probe = SoftBond::new(&params, ri, rj, distance);
                let stretch = probe.onset_stretch * rng.random_range(0.0..3.0);
                let b = SoftBond::new(&params, ri, rj, distance - stretch);
                let state = if k % 9 == 4 { BondState::BrokenTension } else { BondState::Intact };
                let before = BondHistory { shear_disp: rng.random_range(-1e-7..1e-7), state, ..Default::default() };
                pair.push([i as u32, j as u32]);
                law.push(b);
                dashpot.push(rng.random_range(0.0..1e-3));
                history.push(before);
            }
            let dt = 1e-6;
            let reads = if scaled { dilatation.clone() } else { Vec::new() };
            let mut expected = Vec::new();
            for (k, &[i, j]) in pair.iter().enumerate() {
                let (i, j) = (i as usize, j as usize);
                if history[k].state.is_broken() {
                    continue;
                }
                let d = x[j] - x[i];
                let distance = d.norm();
                let n = d / distance;
                let t = dim::perp(n);
                let lever_i = law[k].lever_i * distance;
                let lever_j = distance - lever_i;
                let relative = v[j] - v[i];
                let slip = relative.dot(&t) - (w[i] * lever_i + w[j] * lever_j);
                let around = if reads.is_empty() { 0.0 } else { 0.5 * (reads[i] + reads[j]) };
                let (mut h, mut r) = (history[k], BondResponse::default());
                law[k].update(&mut h, distance, slip * dt, (w[j] - w[i]) * dt, around, &mut r);
                let normal = r.normal_force + dashpot[k] * relative.dot(&n);
                let on_j = if h.state.is_broken() { Vect::zeros() } else { -n * normal + t * r.shear_force };
                let torques = if h.state.is_broken() {
                    (0.0, 0.0)
                } else {
                    (-lever_i * r.shear_force - r.moment, -lever_j * r.shear_force + r.moment)
                };
                expected.push((k, h, on_j, torques));
            }
            let before = history.clone();
            let mut batch = BondBatch::new(pair, law, &dashpot);
            let mut got = Vec::new();
            batch.step((&x, &v, &w), &reads, &mut history, dt, |s| got.push(s));
            assert_eq!(got.len(), expected.len(), "one step per bond not broken before");
            let mut softened = 0;
            for (s, (k, h, on_j, (ti, tj))) in got.iter().zip(&expected) {
                assert_eq!(s.bond, *k);
                let bits = |h: &BondHistory| [h.shear_disp, h.rotation, h.max_edge_stretch].map(f64::to_bits);
                assert_eq!((bits(&history[*k]), history[*k].state), (bits(h), h.state), "bond {k}: history");
                assert_eq!(s.after, h.state);
                assert_eq!(
                    [s.on_j.x, s.on_j.y, s.torque_i, s.torque_j].map(f64::to_bits),
                    [on_j.x, on_j.y, *ti, *tj].map(f64::to_bits)
                );
                softened += (h.state != BondState::Intact) as usize;
            }
            assert!(softened > 10 && softened < expected.len() - 10, "the bonds must straddle the onset: {softened}");
            for (k, b) in before.iter().enumerate() {
                if b.state.is_broken() {
                    assert_eq!(history[k], *b, "a broken bond is left alone");
                }
            }
        }
    }
}
