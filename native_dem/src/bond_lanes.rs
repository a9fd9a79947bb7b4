//! The bond stage's arithmetic, several bonds per instruction.
//!
//! A share's bonds run in chunks of [`CHUNK`], each in three loops:
//! - **gather** reads every bond's two discs, wherever they sit in memory,
//!   into columns (one bond at a time: scattered reads do not pack); the
//!   histories are in columns already ([`HistoryColumns`]);
//! - **laws** works on columns only: the pair's kinematics, the bond law
//!   ([`SoftBond::advance`], which has no jump on the data) and the kicks.
//!   Every lane is independent, so the compiler packs the loop into vector
//!   instructions: four bonds at a time in the step compiled for AVX2
//!   (`Solver::step`), two in the portable one;
//! - **scatter** adds the kicks in bond order, and the histories after the
//!   step replace those before it.
//!
//! Each lane does the operations one bond at a time did, in the same order,
//! and packed IEEE arithmetic rounds exactly as scalar arithmetic does (no
//! fused multiply-add), so every force keeps its bits on any CPU.

use std::ops::{Deref, DerefMut};

use crate::dim::Vect;
use crate::laws::{BondHistory, BondLaw, BondResponse, BondState, SoftBond};

/// Bonds per chunk: the columns of one chunk (about 18 kB) stay in L1
/// between the three loops.
pub(crate) const CHUNK: usize = 64;

/// One value per lane.
#[derive(Clone, Copy)]
struct Column<T>([T; CHUNK]);

impl<T: Copy + Default> Default for Column<T> {
    fn default() -> Self {
        Column([T::default(); CHUNK])
    }
}

impl<T> Deref for Column<T> {
    type Target = [T; CHUNK];
    fn deref(&self) -> &[T; CHUNK] {
        &self.0
    }
}

impl<T> DerefMut for Column<T> {
    fn deref_mut(&mut self) -> &mut [T; CHUNK] {
        &mut self.0
    }
}

/// The constants of up to [`CHUNK`] bonds, one column each: what the law
/// loop reads. Lanes past the chunk's bonds hold zeros, and the loop runs
/// over them too (their results are never read): a fixed trip count packs
/// without a remainder loop.
#[derive(Clone, Default)]
pub(crate) struct ConstantColumns {
    rest_length_m: Column<f64>,
    kn: Column<f64>,
    ks: Column<f64>,
    rbar: Column<f64>,
    area: Column<f64>,
    inertia: Column<f64>,
    tensile_strength: Column<f64>,
    cohesion: Column<f64>,
    tan_friction: Column<f64>,
    onset_stretch: Column<f64>,
    break_stretch: Column<f64>,
    break_strength: Column<f64>,
    compression_ratio: Column<f64>,
    tension_stiffening_per_m: Column<f64>,
    lever_i: Column<f64>,
    dashpot: Column<f64>,
}

impl ConstantColumns {
    /// Puts `law` and its dashpot in lane `l`.
    pub fn set(&mut self, l: usize, law: &SoftBond, dashpot: f64) {
        self.rest_length_m[l] = law.rest_length_m;
        self.kn[l] = law.kn;
        self.ks[l] = law.ks;
        self.rbar[l] = law.rbar;
        self.area[l] = law.area;
        self.inertia[l] = law.inertia;
        self.tensile_strength[l] = law.tensile_strength;
        self.cohesion[l] = law.cohesion;
        self.tan_friction[l] = law.tan_friction;
        self.onset_stretch[l] = law.onset_stretch;
        self.break_stretch[l] = law.break_stretch;
        self.break_strength[l] = law.break_strength;
        self.compression_ratio[l] = law.compression_ratio;
        self.tension_stiffening_per_m[l] = law.tension_stiffening_per_m;
        self.lever_i[l] = law.lever_i;
        self.dashpot[l] = dashpot;
    }

    /// The bond in lane `l`, as far as [`SoftBond::advance`] reads it.
    #[inline(always)]
    fn bond(&self, l: usize) -> SoftBond {
        SoftBond {
            rest_length_m: self.rest_length_m[l],
            kn: self.kn[l],
            ks: self.ks[l],
            rbar: self.rbar[l],
            area: self.area[l],
            inertia: self.inertia[l],
            tensile_strength: self.tensile_strength[l],
            cohesion: self.cohesion[l],
            tan_friction: self.tan_friction[l],
            onset_stretch: self.onset_stretch[l],
            break_stretch: self.break_stretch[l],
            break_strength: self.break_strength[l],
            lever_i: self.lever_i[l],
            compression_ratio: self.compression_ratio[l],
            tension_stiffening_per_m: self.tension_stiffening_per_m[l],
            law: BondLaw::Soft,
            dilatation_sensitivity: 0.0,
        }
    }
}

/// The histories of up to [`CHUNK`] bonds, one column per field: what the
/// law loop reads before a step, and what it writes. A solver's shares keep
/// their bonds' histories so from one step to the next, which saves each
/// step copying them out of the bonds' own records and back.
#[derive(Clone, Default)]
pub(crate) struct HistoryColumns {
    shear_disp: Column<f64>,
    rotation: Column<f64>,
    max_edge_stretch: Column<f64>,
    state: Column<BondState>,
}

impl HistoryColumns {
    /// Puts `h` in lane `l`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, h: &BondHistory) {
        (self.shear_disp[l], self.rotation[l], self.max_edge_stretch[l]) =
            (h.shear_disp, h.rotation, h.max_edge_stretch);
        self.state[l] = h.state;
    }

    /// Lane `l`'s history.
    #[inline(always)]
    pub fn get(&self, l: usize) -> BondHistory {
        BondHistory {
            shear_disp: self.shear_disp[l],
            rotation: self.rotation[l],
            max_edge_stretch: self.max_edge_stretch[l],
            state: self.state[l],
        }
    }

    /// Lane `l`'s state.
    #[inline(always)]
    pub fn state(&self, l: usize) -> BondState {
        self.state[l]
    }

    /// Whether the first `len` lanes are all intact. Folded without an
    /// early exit, so that the compiler compares several lanes at a time.
    #[inline(always)]
    fn all_intact(&self, len: usize) -> bool {
        self.state[..len].iter().fold(true, |all, s| all & (*s == BondState::Intact))
    }
}

/// One chunk's bonds in flight: the motion gather reads, which the laws
/// loop turns into kicks for scatter to add.
///
/// Aligned to whole pairs of cache lines, as each thread's share has its own
/// and writes it at every chunk: two shares' lanes allocated one after the
/// other would otherwise meet in a line, which the two cores would then pass
/// back and forth all through the bond stage.
#[derive(Clone, Default)]
#[repr(align(128))]
pub(crate) struct Lanes {
    /// x_j − x_i and v_j − v_i.
    dx: Column<f64>,
    dy: Column<f64>,
    dvx: Column<f64>,
    dvy: Column<f64>,
    spin_i: Column<f64>,
    spin_j: Column<f64>,
    /// The strength scale of laws other than the soft bond (1 for the soft bond).
    strength_scale: Column<f64>,
    /// The chunk's bonds.
    len: usize,
    /// The kick on j (i gets its opposite) and the torques on i and j.
    force_x: Column<f64>,
    force_y: Column<f64>,
    torque_i: Column<f64>,
    torque_j: Column<f64>,
    /// Each lane's stored energy, when asked for.
    energy: Column<f64>,
}

impl Lanes {
    /// The next `len` ≤ [`CHUNK`] bonds are about to be gathered.
    pub fn start_chunk(&mut self, len: usize) {
        assert!(len <= CHUNK);
        self.len = len;
    }

    /// Lane `l` takes the pair's relative motion; its history stays in the
    /// caller's columns ([`run_laws`](Self::run_laws)).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn gather(&mut self, l: usize, xi: Vect, xj: Vect, vi: Vect, vj: Vect, wi: f64, wj: f64) {
        let (d, relative) = (xj - xi, vj - vi);
        (self.dx[l], self.dy[l], self.dvx[l], self.dvy[l]) = (d.x, d.y, relative.x, relative.y);
        (self.spin_i[l], self.spin_j[l]) = (wi, wj);
    }

    pub fn set_strength_scale(&mut self, l: usize, scale: f64) {
        self.strength_scale[l] = scale;
    }

    /// Lane `l`'s kick on j, and its torques on i and j.
    #[inline(always)]
    pub fn kick(&self, l: usize) -> (Vect, f64, f64) {
        (Vect::new(self.force_x[l], self.force_y[l]), self.torque_i[l], self.torque_j[l])
    }

    /// Every lane's kinematics, law and kicks over a step of `dt`, from the
    /// histories `before`, and the histories after it into `after` (where a
    /// bond broken before the step stays as it was). `SCALED`: some bond of
    /// the chunk follows a law with a strength scale.
    ///
    /// Inlined into the step, which is compiled for AVX2 where the CPU has
    /// it (`Solver::step`): four lanes per instruction then, two without.
    ///
    /// Most chunks are intact, and stay so: their step skips the secant
    /// damage's two divisions (of the four and a square root per bond that
    /// bound the loop), and is done again in full if some bond softened in it.
    ///
    /// Returns whether every bond of the chunk was intact before the step
    /// and is after it: then no bond's state needs a look when the kicks
    /// are added.
    #[inline(always)]
    pub fn run_laws<const SCALED: bool>(
        &mut self,
        before: &HistoryColumns,
        after: &mut HistoryColumns,
        c: &ConstantColumns,
        dt: f64,
    ) -> bool {
        // Read off the state column, not kept up while gathering: a flag
        // and-ed per bond is a store and a reload on every bond's path.
        let all_intact = before.all_intact(self.len);
        if SCALED || !all_intact {
            self.laws::<SCALED, true>(before, after, c, dt);
            return all_intact && after.all_intact(self.len);
        }
        self.laws::<false, false>(before, after, c, dt);
        // Whether a bond softened is its stretch's to say, not its state's:
        // one that broke in shear at the intact stiffness may have held softened.
        let new_max = &after.max_edge_stretch[..self.len];
        if new_max.iter().zip(c.onset_stretch.iter()).any(|(umax, onset)| umax > onset) {
            self.laws::<false, true>(before, after, c, dt);
        }
        after.all_intact(self.len)
    }

    /// Every lane's elastic energy (J) at the positions gathered: the bits of
    /// [`SoftBond::stored_energy`] after a [`SoftBond::update`] with no
    /// increment, as the solver takes it one bond at a time, but four lanes
    /// per instruction under AVX2. For soft bonds (no strength scale); a
    /// broken lane holds what a bond with no response stores.
    #[inline(always)]
    pub fn stored_energies(&mut self, h: &HistoryColumns, c: &ConstantColumns) -> &[f64] {
        for l in 0..CHUNK {
            let (dx, dy) = (self.dx[l], self.dy[l]);
            let distance = (dx * dx + dy * dy).sqrt();
            let before = h.get(l);
            let bond = c.bond(l);
            let (_, response) = bond.advance::<false, true>(before, distance, 0.0, 0.0, 1.0);
            let response = if before.state.is_broken() { BondResponse::default() } else { response };
            self.energy[l] = bond.stored_energy(&before, &response);
        }
        &self.energy[..self.len]
    }

    #[inline(always)]
    fn laws<const SCALED: bool, const MAY_SOFTEN: bool>(
        &mut self,
        h: &HistoryColumns,
        written: &mut HistoryColumns,
        c: &ConstantColumns,
        dt: f64,
    ) {
        for l in 0..CHUNK {
            let (dx, dy, dvx, dvy) = (self.dx[l], self.dy[l], self.dvx[l], self.dvy[l]);
            // The pair's kinematics at the bond point, as `PairKinematics` has them.
            let distance = (dx * dx + dy * dy).sqrt();
            let (nx, ny) = (dx / distance, dy / distance);
            let (tx, ty) = (-ny, nx);
            let lever_i = c.lever_i[l] * distance;
            let lever_j = distance - lever_i;
            let (wi, wj) = (self.spin_i[l], self.spin_j[l]);
            let slip = (dvx * tx + dvy * ty) - (wi * lever_i + wj * lever_j);
            let normal_velocity = dvx * nx + dvy * ny;
            let before = h.get(l);
            let (after, response) = c.bond(l).advance::<SCALED, MAY_SOFTEN>(
                before,
                distance,
                slip * dt,
                (wj - wi) * dt,
                self.strength_scale[l],
            );
            // A bond broken before the step is left as it was.
            let after = if before.state.is_broken() { before } else { after };
            written.set(l, &after);
            let normal = response.normal_force + c.dashpot[l] * normal_velocity;
            let shear = response.shear_force;
            self.force_x[l] = -nx * normal + tx * shear;
            self.force_y[l] = -ny * normal + ty * shear;
            self.torque_i[l] = -lever_i * shear - response.moment;
            self.torque_j[l] = -lever_j * shear + response.moment;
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

    /// Which bonds a test chunk holds.
    #[derive(Clone, Copy, PartialEq, Debug)]
    enum Chunk {
        /// Intact and softening bonds, from deep compression to past the
        /// break stretch: every state the law has.
        Mixed { scaled: bool },
        /// Intact bonds only, some of which soften in the step: the step
        /// without the secant damage, then in full.
        IntactSomeSoften,
        /// Intact bonds that stay so: the step without the secant damage alone.
        IntactStayIntact,
        /// Intact bonds, one in eight of which softens in the step while
        /// sheared close to its strength, which falls with the mean stress:
        /// at the intact stiffness it would break in shear, softened it holds.
        IntactSoftenNearShearStrength,
    }

    /// A chunk of bonds (with and without the extensions and the
    /// void-growth law), each stepped in its lane and one at a time with
    /// [`SoftBond::update`].
    #[test]
    fn every_lane_gives_the_bits_of_one_bond_at_a_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let chunks = [
            Chunk::Mixed { scaled: false },
            Chunk::Mixed { scaled: true },
            Chunk::IntactSomeSoften,
            Chunk::IntactStayIntact,
            Chunk::IntactSoftenNearShearStrength,
        ];
        for chunk in chunks {
            let scaled = chunk == Chunk::Mixed { scaled: true };
            let intact = chunk != Chunk::Mixed { scaled };
            let mut constants = ConstantColumns::default();
            let mut lanes = Lanes::default();
            let (mut before, mut after) = (HistoryColumns::default(), HistoryColumns::default());
            let mut expected = Vec::new();
            let dt = 1.3e-6;
            lanes.start_chunk(CHUNK);
            for l in 0..CHUNK {
                let near_shear_strength = chunk == Chunk::IntactSoftenNearShearStrength && l % 8 == 3;
                let params = SoftBondParams {
                    compression_ratio: if l % 3 == 0 { 1.0 } else { rng.random_range(0.5..8.0) },
                    tension_stiffening: if l % 4 == 0 || near_shear_strength {
                        0.0
                    } else {
                        rng.random_range(0.0..3.0)
                    },
                    law: if scaled && l % 2 == 1 { BondLaw::VoidGrowth } else { BondLaw::Soft },
                    dilatation_sensitivity: 0.6,
                    ..SoftBondParams::table4()
                };
                let (ri, rj) = (rng.random_range(0.8e-4..1.2e-4), rng.random_range(0.8e-4..1.2e-4));
                let law = SoftBond::new(&params, ri, rj, ri + rj);
                let dashpot = if l % 5 == 0 { 0.0 } else { rng.random_range(0.0..1e-3) };
                constants.set(l, &law, dashpot);
                let (reach, most) = match chunk {
                    Chunk::Mixed { .. } if l % 4 < 2 => (law.onset_stretch, 1.2),
                    Chunk::Mixed { .. } => (law.break_stretch, 1.2),
                    Chunk::IntactSomeSoften => (law.onset_stretch, 1.1),
                    Chunk::IntactStayIntact | Chunk::IntactSoftenNearShearStrength => (law.onset_stretch, 0.7),
                };
                let stretch =
                    if near_shear_strength { 3.0 * law.onset_stretch } else { rng.random_range(-2.0..most) * reach };
                let angle = rng.random_range(0.0..std::f64::consts::TAU);
                let xi = Vect::new(rng.random_range(-1e-3..1e-3), rng.random_range(-1e-3..1e-3));
                let xj = xi + Vect::new(angle.cos(), angle.sin()) * (law.rest_length_m + stretch);
                let (vi, vj) = (Vect::new(0.01, -0.02), Vect::new(rng.random_range(-0.1..0.1), 0.03));
                let (wi, wj) = (rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0));
                let softening = !intact && l % 2 == 1;
                let history = BondHistory {
                    shear_disp: if near_shear_strength {
                        10.0 * law.onset_stretch
                    } else {
                        rng.random_range(-1.0..1.0) * law.onset_stretch
                    },
                    rotation: rng.random_range(-0.001..0.001),
                    max_edge_stretch: if softening {
                        rng.random_range(law.onset_stretch..law.break_stretch)
                    } else {
                        rng.random_range(0.0..0.9) * law.onset_stretch
                    },
                    state: if softening { BondState::Softening } else { BondState::Intact },
                };
                lanes.gather(l, xi, xj, vi, vj, wi, wj);
                before.set(l, &history);
                let around = rng.random_range(-0.2..0.9);
                lanes.set_strength_scale(l, law.law.strength_scale(law.dilatation_sensitivity, around));

                // One bond at a time, as the bond stage did it.
                let d = xj - xi;
                let distance = d.norm();
                let n = d / distance;
                let t = dim::perp(n);
                let lever_i = law.lever_i * distance;
                let lever_j = distance - lever_i;
                let relative = vj - vi;
                let slip = relative.dot(&t) - (wi * lever_i + wj * lever_j);
                let (mut h, mut r) = (history, BondResponse::default());
                law.update(&mut h, distance, slip * dt, (wj - wi) * dt, around, &mut r);
                let normal = r.normal_force + dashpot * relative.dot(&n);
                let on_j = -n * normal + t * r.shear_force;
                let torques = (-lever_i * r.shear_force - r.moment, -lever_j * r.shear_force + r.moment);
                expected.push((h, on_j, torques));
            }
            let steady = if scaled {
                lanes.run_laws::<true>(&before, &mut after, &constants, dt)
            } else {
                lanes.run_laws::<false>(&before, &mut after, &constants, dt)
            };
            let intact = |h: &HistoryColumns| (0..CHUNK).all(|l| h.state(l) == BondState::Intact);
            assert_eq!(steady, intact(&before) && intact(&after), "{chunk:?}: whether the chunk stayed intact");
            let mut states = [0usize; 4];
            for (l, (h, on_j, (ti, tj))) in expected.iter().enumerate() {
                let got = after.get(l);
                if l % 8 == 3 {
                    eprintln!("{chunk:?} lane {l}: expected {:?} got {:?}", h.state, got.state);
                }
                states[got.state as usize] += 1;
                let bits = |h: &BondHistory| {
                    (h.shear_disp.to_bits(), h.rotation.to_bits(), h.max_edge_stretch.to_bits(), h.state)
                };
                assert_eq!(bits(&got), bits(h), "{chunk:?}, lane {l}: history");
                if !h.state.is_broken() {
                    let (kick, torque_i, torque_j) = lanes.kick(l);
                    assert_eq!((kick.x.to_bits(), kick.y.to_bits()), (on_j.x.to_bits(), on_j.y.to_bits()));
                    assert_eq!((torque_i.to_bits(), torque_j.to_bits()), (ti.to_bits(), tj.to_bits()));
                }
            }
            let [intact, softening, broken_in_tension, broken_in_shear] = states;
            let exercised = match chunk {
                Chunk::Mixed { .. } => states.iter().all(|&n| n > 0),
                Chunk::IntactSomeSoften => intact > 0 && softening > 0,
                Chunk::IntactStayIntact => intact > 0 && softening + broken_in_tension == 0,
                Chunk::IntactSoftenNearShearStrength => intact > 0 && softening == CHUNK / 8,
            };
            assert!(exercised, "{chunk:?}: states {states:?} (broken in shear {broken_in_shear})");
        }
    }
}
