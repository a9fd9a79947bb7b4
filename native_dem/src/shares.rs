//! How the bond and contact stages share out among threads and still add
//! every force in the order one thread adds it, so results keep their bits.
//!
//! The discs are cut into one slab per thread along the specimen's longer
//! side, by rank of their coordinate there, each slab as large a part of
//! the discs as its thread's fraction of the work (`balance.rs`). Each interaction goes to the
//! share of the slab its first disc sits in. A disc every interaction of
//! which lies in one share is *owned* by that share: only its thread ever
//! writes that disc's force, straight away and in interaction order. The few
//! discs whose interactions span two shares (a band along each cut) form the
//! *halo*: their kicks are kept, and once every share is done they are added
//! in interaction order, merged across the shares. On one thread there is one
//! share, it owns every disc, and the halo is empty.

use std::marker::PhantomData;

use crate::bond_lanes::{ConstantColumns, HistoryColumns, Lanes, CHUNK};
use crate::dim::{self, Vect};
use crate::laws::{BondHistory, BondLaw, BondState, LinearContact, SoftBond};
use crate::packing::order_along_longer_side;
use crate::world::unchecked;

/// `owner` of a halo disc: no share writes it directly.
pub(crate) const HALO: u32 = u32::MAX;

/// Where a contact's kick sorts among all kicks: after every bond.
const CONTACT_ORDER: u64 = 1 << 32;

/// Relative motion of a pair (j relative to i) at the point dividing the
/// centre distance in the fraction `lever_fraction` from i.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PairKinematics {
    /// Unit normal from i to j; the tangent is its quarter turn.
    pub n: Vect,
    pub distance: f64,
    pub lever_i: f64,
    pub lever_j: f64,
    /// Tangential velocity at the contact point (m/s).
    pub slip: f64,
}

impl PairKinematics {
    /// # Safety
    /// `i` and `j` are below the length of all three slices.
    #[inline(always)]
    pub unsafe fn between(
        position: &[Vect],
        velocity: ReadView<Vect>,
        spin: ReadView<f64>,
        [i, j]: [u32; 2],
        lever_fraction: f64,
    ) -> PairKinematics {
        let (i, j) = (i as usize, j as usize);
        // SAFETY: i and j are in bounds by the caller's contract, and no
        // other thread writes the velocities of this pair's discs meanwhile
        // (`ReadView`).
        let (xi, xj, vi, vj, wi, wj) = unsafe {
            (
                *unchecked(position, i),
                *unchecked(position, j),
                velocity.get(i),
                velocity.get(j),
                spin.get(i),
                spin.get(j),
            )
        };
        let d = xj - xi;
        let distance = d.norm();
        let n = d / distance;
        let t = dim::perp(n);
        let lever_i = lever_fraction * distance;
        let lever_j = distance - lever_i;
        let relative = vj - vi;
        let slip = relative.dot(&t) - (wi * lever_i + wj * lever_j);
        PairKinematics { n, distance, lever_i, lever_j, slip }
    }
}

/// A slice several threads write at once, each only at indices no other
/// thread touches during the stage: a share's bonds, contacts and owned discs
/// are disjoint from every other share's by construction.
pub(crate) struct Disjoint<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: the slice is borrowed mutably for 'a, and `at`'s contract keeps
// every index to one thread at a time.
unsafe impl<T: Send> Sync for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    pub fn new(slice: &'a mut [T]) -> Disjoint<'a, T> {
        Disjoint { ptr: slice.as_mut_ptr(), len: slice.len(), _borrow: PhantomData }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    /// A view for reading the elements no thread writes meanwhile.
    pub fn reader(&self) -> ReadView<'_, T> {
        ReadView { ptr: self.ptr, len: self.len, _borrow: PhantomData }
    }

    /// # Safety
    /// `k < self.len()`, and no other thread may read or write index `k`
    /// while the reference lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn at(&self, k: usize) -> &mut T {
        debug_assert!(k < self.len);
        // SAFETY: in bounds and exclusive, both by the caller's contract.
        unsafe { &mut *self.ptr.add(k) }
    }
}

/// A slice read by several threads while some of them write elements no
/// reader reads: the velocities of a share's owned discs, which its thread
/// damps and kicks once its interactions are done, while the other shares'
/// interactions, which never touch those discs, read their own.
pub(crate) struct ReadView<'a, T> {
    ptr: *const T,
    len: usize,
    _borrow: PhantomData<&'a [T]>,
}

impl<T> Clone for ReadView<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for ReadView<'_, T> {}

// SAFETY: reads only, and `get`'s contract keeps them off elements being written.
unsafe impl<T: Sync> Sync for ReadView<'_, T> {}
unsafe impl<T: Sync> Send for ReadView<'_, T> {}

impl<T: Copy> ReadView<'_, T> {
    pub fn len(&self) -> usize {
        self.len
    }

    /// # Safety
    /// `k < self.len()`, and no thread writes element `k` during the read.
    #[inline(always)]
    pub unsafe fn get(&self, k: usize) -> T {
        debug_assert!(k < self.len);
        // SAFETY: in bounds and not being written, by the caller's contract.
        unsafe { *self.ptr.add(k) }
    }
}

/// What the force stages read: positions, velocities and the interactions' constants.
pub(crate) struct StageInputs<'a> {
    pub position: &'a [Vect],
    pub velocity: ReadView<'a, Vect>,
    pub spin: ReadView<'a, f64>,
    pub radius: &'a [f64],
    /// Each disc's dilatation J − 1, empty when no bond reads it.
    pub dilatation: &'a [f64],
    pub bond_law: &'a [SoftBond],
    pub contact_pair: &'a [[u32; 2]],
    pub contact_law: &'a [LinearContact],
    pub dt: f64,
}

/// What the force stages write, each element by one share only.
pub(crate) struct StageOutputs<'a> {
    pub force: Disjoint<'a, Vect>,
    pub torque: Disjoint<'a, f64>,
    pub shear_disp: Disjoint<'a, f64>,
    pub overlap: Disjoint<'a, f64>,
    pub shear_force: Disjoint<'a, f64>,
}

/// A kick onto a halo disc, kept until every share is done.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HaloKick {
    /// The kick's place in one thread's order: bonds by index, then contacts.
    pub order: u64,
    pub particle: u32,
    pub force: Vect,
    pub torque: f64,
}

/// What a share's thread does to each disc it owns once every kick onto it
/// is in. A plain type rather than a closure: a closure is compiled on its
/// own, for the portable instruction set, and called disc by disc, where
/// this is compiled into the share's own (AVX2) loop.
pub(crate) trait FinishOwned: Sync {
    /// Whether it holds data for `n` discs: what makes [`finish`](Self::finish) safe.
    fn holds(&self, n: usize) -> bool;

    /// # Safety
    /// `self.holds(n)` for some n > p, and no other thread reads or writes
    /// disc p's force, motion or drive meanwhile.
    unsafe fn finish(&self, p: usize);
}

/// Nothing more to do to a disc: the forces alone were asked for.
pub(crate) struct ForcesOnly;

impl FinishOwned for ForcesOnly {
    fn holds(&self, _: usize) -> bool {
        true
    }

    #[inline(always)]
    unsafe fn finish(&self, _: usize) {}
}

/// One thread's part of the force stages. Aligned as its [`Lanes`] are,
/// for the same reason: each thread writes its share's lists' lengths as
/// it goes, and the shares lie side by side.
#[derive(Default)]
#[repr(align(128))]
pub(crate) struct Share {
    /// The bonds of this share, broken ones too (the bond stage skips
    /// them), in list order.
    pub bonds: Vec<u32>,
    /// Each of `bonds`' discs, side by side, and their constants in columns
    /// of [`CHUNK`] bonds (`bond_lanes.rs`), copied when the work is shared
    /// out: bond constants and dashpots do not change once stepping starts.
    bond_pair: Vec<[u32; 2]>,
    bond_constants: Vec<ConstantColumns>,
    /// The same bonds' histories, kept here from one step to the next: the
    /// solver's own records of them hold only their states.
    bond_history: Vec<Box<HistoryColumns>>,
    /// Whether some bond of the share follows a law with a strength scale.
    scaled: bool,
    /// For each chunk of `bonds`, which lanes' first and which lanes'
    /// second disc is a halo disc, a bit per lane: set with the owners, so
    /// that a kick needs no look at its disc's owner.
    bond_halo: Vec<[u64; 2]>,
    pub contacts: Vec<u32>,
    /// For each of `contacts`, whether its first (bit 0) and its second
    /// (bit 1) disc is a halo disc.
    contact_halo: Vec<u8>,
    /// Discs only this share's interactions touch.
    pub owned: Vec<u32>,
    /// The chunk of bonds in flight, and the columns its histories after
    /// the step go to, which then change places with the chunk's own.
    lanes: Box<Lanes>,
    spare_history: Box<HistoryColumns>,
    pub halo: Vec<HaloKick>,
    /// Bonds that changed state this step, in bond order.
    pub changes: Vec<(u32, BondState)>,
    /// Particles, bonds and contacts when the work was shared out: every
    /// index the share holds was checked against them.
    checked_lengths: [usize; 3],
}

impl Share {
    /// [`run`](Self::run) and then `finish` of each disc the share owns
    /// (its force now complete), compiled for AVX2 if `avx2` (which the
    /// caller has checked this CPU to have).
    pub fn run_for_cpu<const SHARED: bool>(
        &mut self,
        avx2: bool,
        input: &StageInputs,
        out: &StageOutputs,
        finish: &impl FinishOwned,
    ) {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the caller checked that this CPU has AVX2.
            return unsafe { self.run_avx2::<SHARED>(input, out, finish) };
        }
        let _ = avx2;
        self.run_and_finish::<SHARED>(input, out, finish)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2<const SHARED: bool>(
        &mut self,
        input: &StageInputs,
        out: &StageOutputs,
        finish: &impl FinishOwned,
    ) {
        self.run_and_finish::<SHARED>(input, out, finish)
    }

    #[inline(always)]
    fn run_and_finish<const SHARED: bool>(
        &mut self,
        input: &StageInputs,
        out: &StageOutputs,
        finish: &impl FinishOwned,
    ) {
        self.run::<SHARED>(input, out);
        assert!(
            finish.holds(self.checked_lengths[0]),
            "the discs' finishing data changed length since the work was shared out"
        );
        for &p in &self.owned {
            // SAFETY: `share_out` checked p below the particle count, which
            // `finish` holds, and this share owns p.
            unsafe { finish.finish(p as usize) };
        }
    }

    /// Runs the bond and then the contact stage over this share. `SHARED`:
    /// other shares run at the same time, so kicks onto discs this one does
    /// not own go to its halo list.
    #[inline(always)]
    pub fn run<const SHARED: bool>(&mut self, input: &StageInputs, out: &StageOutputs) {
        // The stages index without bounds checks. `share_out` checked every
        // index against these lengths; here the slices are held to them.
        let [particles, bonds, contacts] = self.checked_lengths;
        let per_particle = [input.position.len(), input.velocity.len(), input.spin.len(), input.radius.len()];
        let per_bond = [input.bond_law.len()];
        let per_contact = [input.contact_pair.len(), input.contact_law.len(), out.shear_disp.len()];
        assert!(
            per_particle.iter().chain(&[out.force.len(), out.torque.len()]).all(|&n| n == particles)
                && per_bond.iter().all(|&n| n == bonds)
                && per_contact.iter().chain(&[out.overlap.len(), out.shear_force.len()]).all(|&n| n == contacts),
            "the force stages' inputs changed length since the work was shared out"
        );
        assert!(input.dilatation.is_empty() || input.dilatation.len() == particles);
        for &p in &self.owned {
            // SAFETY: this share owns p.
            unsafe {
                *out.force.at(p as usize) = Vect::zeros();
                *out.torque.at(p as usize) = 0.0;
            }
        }
        self.halo.clear();
        self.changes.clear();
        self.bond_stage::<SHARED>(input, out);
        self.contact_stage::<SHARED>(input, out);
    }

    /// Adds a kick onto disc p, or keeps it for the halo if `to_halo`
    /// (only ever set when `SHARED`).
    #[inline(always)]
    fn kick<const SHARED: bool>(
        halo: &mut Vec<HaloKick>,
        out: &StageOutputs,
        order: u64,
        p: u32,
        force: Vect,
        torque: f64,
        to_halo: bool,
    ) {
        if !SHARED || !to_halo {
            // SAFETY: this share owns p: the only share there is, or p is
            // one of its interactions' discs and not in the halo.
            unsafe {
                *out.force.at(p as usize) += force;
                *out.torque.at(p as usize) += torque;
            }
        } else {
            halo.push(HaloKick { order, particle: p, force, torque });
        }
    }

    #[inline(always)]
    fn bond_stage<const SHARED: bool>(&mut self, input: &StageInputs, out: &StageOutputs) {
        if self.scaled {
            self.bond_chunks::<SHARED, true>(input, out);
        } else {
            self.bond_chunks::<SHARED, false>(input, out);
        }
    }

    #[inline(always)]
    fn bond_chunks<const SHARED: bool, const SCALED: bool>(&mut self, input: &StageInputs, out: &StageOutputs) {
        let StageInputs { position, velocity, spin, dilatation, bond_law, dt, .. } = *input;
        let (lanes, spare) = (&mut *self.lanes, &mut self.spare_history);
        let chunks = self.bonds.chunks(CHUNK).zip(self.bond_pair.chunks(CHUNK)).zip(&self.bond_halo);
        for (((bonds, pairs), &[halo_i, halo_j]), (constants, history)) in
            chunks.zip(self.bond_constants.iter().zip(&mut self.bond_history))
        {
            lanes.start_chunk(bonds.len());
            for (l, (&k, &[i, j])) in bonds.iter().zip(pairs).enumerate() {
                let (i, j) = (i as usize, j as usize);
                // SAFETY: `run` checked the slices' lengths against the pair
                // indices `share_out` checked, and bond k belongs to this share alone.
                unsafe {
                    let (xi, xj) = (*unchecked(position, i), *unchecked(position, j));
                    let (vi, vj) = (velocity.get(i), velocity.get(j));
                    let (wi, wj) = (spin.get(i), spin.get(j));
                    lanes.gather(l, xi, xj, vi, vj, wi, wj);
                    if SCALED {
                        let law = unchecked(bond_law, k as usize);
                        let around = if dilatation.is_empty() { 0.0 } else { 0.5 * (dilatation[i] + dilatation[j]) };
                        let scale = match law.law {
                            BondLaw::Soft => 1.0,
                            other => other.strength_scale(law.dilatation_sensitivity, around),
                        };
                        lanes.set_strength_scale(l, scale);
                    }
                }
            }
            let steady = lanes.run_laws::<SCALED>(history, spare, constants, dt);
            let halo = &mut self.halo;
            let (halo_i, halo_j) = if SHARED { (halo_i, halo_j) } else { (0, 0) };
            let mut kick_pair = |l: usize, k: u32, i: u32, j: u32| {
                let (on_j, torque_i, torque_j) = lanes.kick(l);
                let order = k as u64;
                Self::kick::<SHARED>(halo, out, order, i, -on_j, torque_i, halo_i >> l & 1 != 0);
                Self::kick::<SHARED>(halo, out, order, j, on_j, torque_j, halo_j >> l & 1 != 0);
            };
            if steady && halo_i | halo_j == 0 {
                // Every bond intact before and after, and every disc this
                // share's own: each kick goes straight on, with no order to
                // keep and no halo to test (1.7 % of one thread's
                // instructions, 2.5 % of two's, on the default SLJ).
                for (l, &[i, j]) in pairs.iter().enumerate() {
                    let (on_j, torque_i, torque_j) = lanes.kick(l);
                    Self::kick::<false>(halo, out, 0, i, -on_j, torque_i, false);
                    Self::kick::<false>(halo, out, 0, j, on_j, torque_j, false);
                }
            } else if steady {
                // Every bond intact before and after: nothing to skip or record.
                for (l, (&k, &[i, j])) in bonds.iter().zip(pairs).enumerate() {
                    kick_pair(l, k, i, j);
                }
            } else {
                for (l, (&k, &[i, j])) in bonds.iter().zip(pairs).enumerate() {
                    // A bond broken before this step keeps its lane but is done with.
                    let previous = history.state(l);
                    if previous.is_broken() {
                        continue;
                    }
                    let state = spare.state(l);
                    if state != previous {
                        self.changes.push((k, state));
                        if state.is_broken() {
                            continue;
                        }
                    }
                    kick_pair(l, k, i, j);
                }
            }
            // The histories after the step become the chunk's; no copy.
            std::mem::swap(history, spare);
        }
    }

    /// A pair out of touch adds nothing: its kick would be zero.
    #[inline(always)]
    fn contact_stage<const SHARED: bool>(&mut self, input: &StageInputs, out: &StageOutputs) {
        let StageInputs { position, velocity, spin, radius, contact_pair: pair, contact_law, dt, .. } = *input;
        for (&k, &halo) in self.contacts.iter().zip(&self.contact_halo) {
            let order = CONTACT_ORDER + k as u64;
            let k = k as usize;
            let law = &contact_law[k];
            let [i, j] = pair[k];
            let touching_distance = radius[i as usize] + radius[j as usize];
            // SAFETY: contact k belongs to this share alone.
            let (shear_disp, overlap, shear_force) =
                unsafe { (out.shear_disp.at(k), out.overlap.at(k), out.shear_force.at(k)) };
            // Most candidates are apart: a margin far above rounding settles
            // that from the squared distance, without the square root and the
            // division. Only pairs near touching take the exact test below.
            let apart_sq = touching_distance * touching_distance * (1.0 + 1e-9);
            if (position[j as usize] - position[i as usize]).norm_squared() > apart_sq {
                (*shear_disp, *overlap, *shear_force) = (0.0, 0.0, 0.0);
                continue;
            }
            // SAFETY: as in the bond stage.
            let kin = unsafe { PairKinematics::between(position, velocity, spin, pair[k], law.lever_i) };
            let r = law.update(touching_distance - kin.distance, shear_disp, kin.slip * dt);
            (*overlap, *shear_force) = (r.overlap, r.shear_force);
            if r.overlap <= 0.0 {
                continue;
            }
            let on_j = kin.n * r.normal_force + dim::perp(kin.n) * r.shear_force;
            let kicks = &mut self.halo;
            Self::kick::<SHARED>(kicks, out, order, i, -on_j, -kin.lever_i * r.shear_force, halo & 1 != 0);
            Self::kick::<SHARED>(kicks, out, order, j, on_j, -kin.lever_j * r.shear_force, halo & 2 != 0);
        }
    }
}

/// The discs, interactions and owners of every share, and the halo.
#[derive(Default)]
pub(crate) struct Shares {
    pub shares: Vec<Share>,
    /// Each disc's share, or [`HALO`].
    pub owner: Vec<u32>,
    pub halo: Vec<u32>,
    /// Each disc's slab. The discs' order along the cut axis is fixed when
    /// the thread count is, and each slab is a run of that order as long as
    /// its thread's fraction: a slab of material stays together while the
    /// specimen deforms, and a new split only moves the cuts along it.
    slab: Vec<u32>,
    by_rank: Vec<u32>,
    fractions: Vec<f64>,
    /// Each disc's owner as the bonds alone make it, and how many bonds were shared out.
    owner_by_bonds: Vec<u32>,
    bonds_shared: usize,
    /// Each bond's share and place in that share's list.
    bond_slot: Vec<[u32; 2]>,
}

/// `owner` of a disc no interaction has claimed yet.
const UNCLAIMED: u32 = u32::MAX - 1;

/// Disc p is touched by an interaction of share s: its owner, unless
/// another share touches it too.
fn claim(owner: &mut [u32], p: u32, s: u32) {
    let o = &mut owner[p as usize];
    if *o == UNCLAIMED {
        *o = s;
    } else if *o != s {
        *o = HALO;
    }
}

impl Shares {
    /// Shares the bonds and every contact out among one share per thread,
    /// each thread taking its part of `fractions` (adding up to one) of the
    /// discs, cut into slabs as they sit at `position`.
    ///
    /// The bonds are shared out once (and again only for other fractions or
    /// another set of bonds): a bond that breaks keeps its lane, and the
    /// bond stage skips it. A rebuilt contact list or a break then re-shares
    /// the contacts alone, without copying the bonds' constants.
    #[allow(clippy::too_many_arguments)]
    pub fn share_out(
        &mut self,
        fractions: &[f64],
        position: &[Vect],
        bond_pair: &[[u32; 2]],
        bond_law: &[SoftBond],
        bond_dashpot: &[f64],
        bond_history: &[BondHistory],
        contact_pair: &[[u32; 2]],
    ) {
        let n = position.len();
        let in_bounds = |&[i, j]: &[u32; 2]| (i as usize) < n && (j as usize) < n;
        assert!(contact_pair.iter().all(in_bounds), "a contact names a particle past the last of {n}");
        let bonds = bond_pair.len();
        assert!(bond_law.len() == bonds && bond_dashpot.len() == bonds && bond_history.len() == bonds);
        let threads = fractions.len();
        if self.fractions != fractions || self.slab.len() != n || self.bonds_shared != bonds {
            assert!(bond_pair.iter().all(in_bounds), "a bond names a particle past the last of {n}");
            // Bonds shared out before carry their histories over: once a
            // step has run, the shares hold the only current ones.
            let carried = (bonds > 0 && self.bonds_shared == bonds).then(|| self.histories());
            if self.shares.len() != threads || self.slab.len() != n {
                self.by_rank = if threads > 1 { order_along_longer_side(position) } else { (0..n as u32).collect() };
            }
            self.shares = (0..threads).map(|_| Share::default()).collect();
            self.slab = slabs(&self.by_rank, fractions);
            self.fractions = fractions.to_vec();
            self.share_bonds(bond_pair, bond_law, bond_dashpot, carried.as_deref().unwrap_or(bond_history));
        }
        self.owner.clone_from(&self.owner_by_bonds);
        for share in &mut self.shares {
            share.contacts.clear();
            share.owned.clear();
            share.checked_lengths = [n, bonds, contact_pair.len()];
        }
        for (k, &[i, j]) in contact_pair.iter().enumerate() {
            let s = self.slab[i as usize];
            self.shares[s as usize].contacts.push(k as u32);
            claim(&mut self.owner, i, s);
            claim(&mut self.owner, j, s);
        }
        self.halo.clear();
        for p in 0..n {
            let o = &mut self.owner[p];
            if *o == UNCLAIMED {
                *o = self.slab[p];
            }
            if *o == HALO {
                self.halo.push(p as u32);
            } else {
                self.shares[*o as usize].owned.push(p as u32);
            }
        }
        let in_halo = |p: u32| self.owner[p as usize] == HALO;
        for share in &mut self.shares {
            let chunk_halo = |pairs: &[[u32; 2]]| {
                (pairs.iter().enumerate()).fold([0, 0], |[a, b], (l, &[i, j])| {
                    [a | u64::from(in_halo(i)) << l, b | u64::from(in_halo(j)) << l]
                })
            };
            share.bond_halo.clear();
            share.bond_halo.extend(share.bond_pair.chunks(CHUNK).map(chunk_halo));
            share.contact_halo.clear();
            let contact_halo = |&k: &u32| {
                let [i, j] = contact_pair[k as usize];
                u8::from(in_halo(i)) | u8::from(in_halo(j)) << 1
            };
            share.contact_halo.extend(share.contacts.iter().map(contact_halo));
        }
    }

    /// Every bond to the share of its first disc's slab, its constants into
    /// that share's columns, and the discs' owners as the bonds alone make them.
    fn share_bonds(
        &mut self,
        bond_pair: &[[u32; 2]],
        bond_law: &[SoftBond],
        bond_dashpot: &[f64],
        bond_history: &[BondHistory],
    ) {
        self.owner_by_bonds.clear();
        self.owner_by_bonds.resize(self.slab.len(), UNCLAIMED);
        self.bond_slot.clear();
        for (k, &[i, j]) in bond_pair.iter().enumerate() {
            let s = self.slab[i as usize];
            let share = &mut self.shares[s as usize];
            let lane = share.bonds.len() % CHUNK;
            if lane == 0 {
                share.bond_constants.push(ConstantColumns::default());
                share.bond_history.push(Box::default());
            }
            self.bond_slot.push([s, share.bonds.len() as u32]);
            share.bond_constants.last_mut().unwrap().set(lane, &bond_law[k], bond_dashpot[k]);
            share.bond_history.last_mut().unwrap().set(lane, &bond_history[k]);
            share.scaled |= bond_law[k].law != BondLaw::Soft;
            share.bonds.push(k as u32);
            share.bond_pair.push([i, j]);
            claim(&mut self.owner_by_bonds, i, s);
            claim(&mut self.owner_by_bonds, j, s);
        }
        self.bonds_shared = bond_pair.len();
    }

    /// Adds the halo kicks of every share onto their discs (`halo`), in the
    /// order one thread would have added them.
    ///
    /// # Safety
    /// No other thread reads or writes the halo discs' forces meanwhile.
    pub unsafe fn add_halo(halo: &[u32], shares: &[Share], force: &Disjoint<Vect>, torque: &Disjoint<f64>) {
        assert!(halo.iter().all(|&p| (p as usize) < force.len() && (p as usize) < torque.len()));
        debug_assert!(shares.iter().flat_map(|s| &s.halo).all(|k| halo.binary_search(&k.particle).is_ok()));
        // SAFETY: every index is a halo disc, checked in bounds above, and
        // exclusive by the caller's contract.
        let (force, torque) = unsafe { (|p: u32| force.at(p as usize), |p: u32| torque.at(p as usize)) };
        for &p in halo {
            (*force(p), *torque(p)) = (Vect::zeros(), 0.0);
        }
        let mut next = vec![0usize; shares.len()];
        loop {
            let head = (shares.iter().zip(&next).enumerate())
                .filter_map(|(s, (share, &k))| share.halo.get(k).map(|kick| (kick.order, s)))
                .min();
            let Some((_, s)) = head else { break };
            let kick = shares[s].halo[next[s]];
            next[s] += 1;
            *force(kick.particle) += kick.force;
            *torque(kick.particle) += kick.torque;
        }
    }

    /// Each thread's part of the discs as last shared out; empty before.
    pub fn fractions(&self) -> &[f64] {
        &self.fractions
    }

    /// Bond k's history, once the work has been shared out.
    pub fn history_of(&self, k: usize) -> BondHistory {
        let [s, m] = self.bond_slot[k];
        self.shares[s as usize].bond_history[m as usize / CHUNK].get(m as usize % CHUNK)
    }

    /// Every bond's history, in bond order.
    pub fn histories(&self) -> Vec<BondHistory> {
        (0..self.bond_slot.len()).map(|k| self.history_of(k)).collect()
    }

    /// Each bond's stored energy (J), by bond index, from the shares'
    /// columns ([`Lanes::stored_energies`]); `None` when some bonds follow
    /// a law with a strength scale, which the caller then takes one bond at
    /// a time. Compiled for AVX2 if `avx2` (which the caller has checked this CPU to have).
    pub fn stored_energies(&self, avx2: bool, position: &[Vect]) -> Option<Vec<f64>> {
        assert_eq!(self.slab.len(), position.len(), "the discs changed in number since the work was shared out");
        if self.shares.iter().any(|s| s.scaled) {
            return None;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the caller checked that this CPU has AVX2.
            return Some(unsafe { self.stored_energies_avx2(position) });
        }
        let _ = avx2;
        Some(self.stored_energies_in_lanes(position))
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn stored_energies_avx2(&self, position: &[Vect]) -> Vec<f64> {
        self.stored_energies_in_lanes(position)
    }

    #[inline(always)]
    fn stored_energies_in_lanes(&self, position: &[Vect]) -> Vec<f64> {
        let mut energy = vec![0.0; self.bond_slot.len()];
        let mut lanes = Box::<Lanes>::default();
        let at_rest = Vect::zeros();
        for share in &self.shares {
            let chunks = share.bonds.chunks(CHUNK).zip(share.bond_pair.chunks(CHUNK));
            for ((bonds, pairs), (constants, history)) in
                chunks.zip(share.bond_constants.iter().zip(&share.bond_history))
            {
                lanes.start_chunk(bonds.len());
                for (l, &[i, j]) in pairs.iter().enumerate() {
                    let (xi, xj) = (position[i as usize], position[j as usize]);
                    lanes.gather(l, xi, xj, at_rest, at_rest, 0.0, 0.0);
                }
                for (&k, &e) in bonds.iter().zip(lanes.stored_energies(history, constants)) {
                    energy[k as usize] = e;
                }
            }
        }
        energy
    }

    /// Every share's bond state changes, in bond order.
    pub fn changes(&self) -> Vec<(u32, BondState)> {
        let mut all: Vec<(u32, BondState)> = self.shares.iter().flat_map(|s| s.changes.iter().copied()).collect();
        if self.shares.len() > 1 {
            all.sort_unstable_by_key(|&(k, _)| k);
        }
        all
    }
}

/// Each disc's slab: one run of `by_rank` for each of `fractions`, as long as its part.
fn slabs(by_rank: &[u32], fractions: &[f64]) -> Vec<u32> {
    let mut slab = vec![0u32; by_rank.len()];
    for (s, run) in crate::balance::cuts(fractions, by_rank.len()).windows(2).enumerate() {
        for &p in &by_rank[run[0]..run[1]] {
            slab[p as usize] = s as u32;
        }
    }
    slab
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 40 × 30 grid of discs with bonds to the right and upward neighbours,
    /// numbered in a scrambled order, and contacts along the diagonals.
    fn grid() -> (Vec<Vect>, Vec<[u32; 2]>, Vec<[u32; 2]>) {
        let (nx, ny) = (40u32, 30u32);
        let id = |x: u32, y: u32| (y * nx + x) * 7919 % (nx * ny);
        let mut position = vec![Vect::zeros(); (nx * ny) as usize];
        let (mut bonds, mut contacts) = (Vec::new(), Vec::new());
        for y in 0..ny {
            for x in 0..nx {
                position[id(x, y) as usize] = Vect::new(x as f64, y as f64);
                let pair = |a: u32, b: u32, to: &mut Vec<[u32; 2]>| to.push([a.min(b), a.max(b)]);
                if x + 1 < nx {
                    pair(id(x, y), id(x + 1, y), &mut bonds);
                }
                if y + 1 < ny {
                    pair(id(x, y), id(x, y + 1), &mut bonds);
                }
                if x + 1 < nx && y + 1 < ny {
                    pair(id(x, y), id(x + 1, y + 1), &mut contacts);
                }
            }
        }
        bonds.sort_unstable();
        contacts.sort_unstable();
        (position, bonds, contacts)
    }

    #[test]
    fn every_interaction_has_one_share_and_an_owned_disc_meets_only_its_own() {
        let (position, bond_pair, contact_pair) = grid();
        let broken = BondHistory { state: BondState::BrokenTension, ..BondHistory::default() };
        let history: Vec<BondHistory> =
            (0..bond_pair.len()).map(|k| if k % 5 == 0 { broken } else { BondHistory::default() }).collect();
        let every_bond: Vec<u32> = (0..bond_pair.len() as u32).collect();
        let laws = vec![SoftBond::new(&crate::laws::SoftBondParams::table4(), 1.0, 1.0, 2.0); bond_pair.len()];
        // Equal parts on one to three threads, and unequal ones on two and three.
        let splits: [&[f64]; 5] = [&[1.0], &[0.5, 0.5], &[1.0 / 3.0; 3], &[0.3, 0.7], &[0.45, 0.2, 0.35]];
        for fractions in splits {
            let threads = fractions.len();
            let mut shares = Shares::default();
            shares.share_out(
                fractions,
                &position,
                &bond_pair,
                &laws,
                &vec![0.0; bond_pair.len()],
                &history,
                &contact_pair,
            );
            let mut bonds: Vec<u32> = shares.shares.iter().flat_map(|s| s.bonds.iter().copied()).collect();
            bonds.sort_unstable();
            assert_eq!(bonds, every_bond, "{fractions:?}: each bond, broken or not, in exactly one share");
            // Each slab holds its part of the discs, to the nearest disc.
            for (s, f) in fractions.iter().enumerate() {
                let discs = shares.slab.iter().filter(|&&slab| slab == s as u32).count() as f64;
                assert!((discs - f * position.len() as f64).abs() <= 1.0, "{fractions:?}: slab {s} has {discs} discs");
            }
            let contacts: usize = shares.shares.iter().map(|s| s.contacts.len()).sum();
            assert_eq!(contacts, contact_pair.len());
            let mut discs: Vec<u32> =
                shares.shares.iter().flat_map(|s| s.owned.iter().copied()).chain(shares.halo.iter().copied()).collect();
            discs.sort_unstable();
            assert_eq!(discs, (0..position.len() as u32).collect::<Vec<_>>(), "each disc owned once or in the halo");
            for (s, share) in shares.shares.iter().enumerate() {
                assert!(share.bonds.windows(2).all(|w| w[0] < w[1]) && share.contacts.windows(2).all(|w| w[0] < w[1]));
                let pairs = share.bonds.iter().map(|&k| bond_pair[k as usize]);
                let pairs = pairs.chain(share.contacts.iter().map(|&k| contact_pair[k as usize]));
                for [i, j] in pairs {
                    for p in [i, j] {
                        let owner = shares.owner[p as usize];
                        assert!(owner == s as u32 || owner == HALO, "disc {p} of share {s} is owned by {owner}");
                    }
                }
            }
            // Each lane's and contact's halo bits name exactly its halo discs.
            for share in &shares.shares {
                let in_halo = |p: u32| shares.owner[p as usize] == HALO;
                for (c, pairs) in share.bond_pair.chunks(CHUNK).enumerate() {
                    for (l, &[i, j]) in pairs.iter().enumerate() {
                        let [halo_i, halo_j] = share.bond_halo[c];
                        assert_eq!((halo_i >> l & 1 != 0, halo_j >> l & 1 != 0), (in_halo(i), in_halo(j)));
                    }
                }
                assert_eq!(share.contact_halo.len(), share.contacts.len());
                for (&k, &bits) in share.contacts.iter().zip(&share.contact_halo) {
                    let [i, j] = contact_pair[k as usize];
                    assert_eq!((bits & 1 != 0, bits & 2 != 0), (in_halo(i), in_halo(j)));
                }
            }
            let halo_lanes: u32 =
                (shares.shares.iter().flat_map(|s| &s.bond_halo)).map(|[a, b]| a.count_ones() + b.count_ones()).sum();
            assert_eq!(halo_lanes == 0, threads == 1, "{fractions:?}: {halo_lanes} lanes reach a halo disc");
            // The cuts run across the 40-disc side: a band of a few columns each.
            let cuts = threads - 1;
            assert!(shares.halo.len() <= cuts * 3 * 30, "{fractions:?}: {} halo discs", shares.halo.len());
            assert_eq!(shares.halo.is_empty(), threads == 1);
        }
    }

    /// The shares' packed energy sum gives every bond the bits of its law
    /// taken on its own, on one to three threads, intact, softened and broken,
    /// with and without the law's extensions; a law with a strength scale
    /// leaves it to the caller.
    #[test]
    fn each_bond_s_stored_energy_has_the_bits_of_its_law_taken_alone() {
        use crate::laws::{BondResponse, SoftBondParams};
        let (mut position, bond_pair, contact_pair) = grid();
        // Stretched, compressed and sheared: each disc moved by up to a third.
        for (k, x) in position.iter_mut().enumerate() {
            let wobble = |m: usize| ((k * m) % 97) as f64 / 97.0 - 0.5;
            *x += Vect::new(0.6 * wobble(31), 0.6 * wobble(57));
        }
        let laws: Vec<SoftBond> = (0..bond_pair.len())
            .map(|k| {
                let params = SoftBondParams {
                    compression_ratio: [1.0, 3.0, 0.7][k % 3],
                    tension_stiffening: [0.0, 0.0, 1.5, 4.0][k % 4],
                    ..SoftBondParams::table4()
                };
                // Onset at a stretch of 0.15: a third of the bonds past it.
                let law = SoftBond::new(&params, 0.5, 0.5, 1.0);
                SoftBond { onset_stretch: 0.15, break_stretch: 0.6, ..law }
            })
            .collect();
        let history: Vec<BondHistory> = (0..bond_pair.len())
            .map(|k| {
                let reached = ((k * 13) % 10) as f64 * 0.04;
                let state = match k % 7 {
                    0 => BondState::BrokenTension,
                    3 => BondState::BrokenShear,
                    _ if reached > 0.15 => BondState::Softening,
                    _ => BondState::Intact,
                };
                let shear_disp = ((k * 7) % 11) as f64 * 0.01 - 0.05;
                BondHistory {
                    shear_disp,
                    rotation: ((k * 5) % 9) as f64 * 0.02 - 0.08,
                    max_edge_stretch: reached,
                    state,
                }
            })
            .collect();
        let expected: Vec<u64> = (0..bond_pair.len())
            .map(|k| {
                let [i, j] = bond_pair[k];
                let distance = (position[j as usize] - position[i as usize]).norm();
                let (mut after, mut response) = (history[k], BondResponse::default());
                laws[k].update(&mut after, distance, 0.0, 0.0, 0.0, &mut response);
                laws[k].stored_energy(&history[k], &response).to_bits()
            })
            .collect();
        let past_onset = history.iter().filter(|h| h.state == BondState::Softening).count();
        let stretched = expected.iter().filter(|&&e| f64::from_bits(e) != 0.0).count();
        assert!(past_onset > 50 && stretched > bond_pair.len() / 2, "{past_onset} softened, {stretched} loaded");
        let dashpot = vec![0.0; bond_pair.len()];
        for threads in [1, 2, 3] {
            let mut shares = Shares::default();
            shares.share_out(
                &vec![1.0 / threads as f64; threads],
                &position,
                &bond_pair,
                &laws,
                &dashpot,
                &history,
                &contact_pair,
            );
            for avx2 in [false, crate::cpu::has_avx2()] {
                let got = shares.stored_energies(avx2, &position).expect("soft bonds only");
                let got: Vec<u64> = got.iter().map(|e| e.to_bits()).collect();
                let differ = got.iter().zip(&expected).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{threads} threads, AVX2 {avx2}: {differ} bonds' energies differ");
            }
        }
        let mut scaled = laws.clone();
        scaled[17].law = BondLaw::VoidGrowth;
        let mut shares = Shares::default();
        shares.share_out(&[0.5, 0.5], &position, &bond_pair, &scaled, &dashpot, &history, &contact_pair);
        assert!(shares.stored_energies(false, &position).is_none());
    }
}
