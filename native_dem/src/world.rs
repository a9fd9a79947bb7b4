//! Plain data sets the step pipeline works on: particles, bonds and contacts,
//! each as parallel arrays so every stage is a straight loop.

use crate::dim::{self, Spin, Vect};
use crate::laws::{BondHistory, LinearContact, SoftBond, SoftBondParams};

#[derive(Clone, Debug, Default)]
pub struct Particles {
    pub position: Vec<Vect>,
    pub velocity: Vec<Vect>,
    pub spin: Vec<Spin>,
    /// Sum of the interaction forces (N), before local damping.
    pub force: Vec<Vect>,
    pub torque: Vec<Spin>,
    /// Force and torque that drive the integrator: interaction plus damping.
    pub(crate) drive_force: Vec<Vect>,
    pub(crate) drive_torque: Vec<Spin>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    /// Prescribed particles keep the velocity and spin they were given.
    pub prescribed: Vec<bool>,
    /// Prescribed particles whose spin still follows their torque: pins, which
    /// move on their path but pass no moment.
    pub turns_freely: Vec<bool>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    pub fn push(&mut self, position: Vect, radius: f64, mass: f64) {
        self.position.push(position);
        self.velocity.push(Vect::zeros());
        self.spin.push(0.0);
        self.force.push(Vect::zeros());
        self.torque.push(0.0);
        self.drive_force.push(Vect::zeros());
        self.drive_torque.push(0.0);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(dim::particle_inertia(mass, radius));
        self.prescribed.push(false);
        self.turns_freely.push(false);
    }
}

/// How each particle answers a force: its mass and inertia, and whether it
/// is prescribed (held on its path) or a pin that still turns freely.
pub(crate) struct Inertia<'a> {
    /// Each particle's ½Δt/m and ½Δt/I for this step's Δt
    /// ([`Particles::half_kick_factors`]).
    pub half_kick: &'a [[f64; 2]],
    pub prescribed: &'a [bool],
    pub turns_freely: &'a [bool],
}

impl Inertia<'_> {
    /// Whether every slice holds `n` particles: what makes
    /// [`half_kick`](Self::half_kick) and [`is_prescribed`](Self::is_prescribed) safe.
    pub fn holds(&self, n: usize) -> bool {
        self.half_kick.len() == n && self.prescribed.len() == n && self.turns_freely.len() == n
    }

    /// Half a velocity-Verlet kick of particle i under `force` and `torque`.
    ///
    /// # Safety
    /// `self.holds(n)` for some n > i.
    #[inline(always)]
    pub unsafe fn half_kick(&self, i: usize, v: &mut Vect, w: &mut f64, force: Vect, torque: f64) {
        // SAFETY: i is in bounds of all three slices by the caller's contract.
        let ([linear, angular], prescribed, turns_freely) = unsafe {
            (*unchecked(self.half_kick, i), *unchecked(self.prescribed, i), *unchecked(self.turns_freely, i))
        };
        if !prescribed {
            *v += force * linear;
        }
        if !prescribed || turns_freely {
            *w += torque * angular;
        }
    }

    /// # Safety
    /// As for [`half_kick`](Self::half_kick).
    #[inline(always)]
    pub unsafe fn is_prescribed(&self, i: usize) -> bool {
        // SAFETY: by the caller's contract.
        unsafe { *unchecked(self.prescribed, i) }
    }
}

/// `slice[i]` without the bounds check, for a step's loops: their indices
/// and slices are checked once per stage (or when the work is shared out),
/// not on every access.
///
/// # Safety
/// `i < slice.len()`.
#[inline(always)]
pub(crate) unsafe fn unchecked<T>(slice: &[T], i: usize) -> &T {
    debug_assert!(i < slice.len());
    // SAFETY: by the caller's contract.
    unsafe { slice.get_unchecked(i) }
}

/// The particles' state a step changes, borrowed apart from their [`Inertia`].
pub(crate) struct Motion<'a> {
    pub position: &'a mut [Vect],
    pub velocity: &'a mut [Vect],
    pub spin: &'a mut [Spin],
    pub force: &'a [Vect],
    pub torque: &'a [Spin],
    pub drive_force: &'a mut [Vect],
    pub drive_torque: &'a mut [Spin],
}

impl Particles {
    /// Each particle's half-kick factors ½Δt/m and ½Δt/I. Kept from step to
    /// step, they spare the integrator four divisions per particle and step,
    /// and give the same bits: the same expression, evaluated once.
    pub(crate) fn half_kick_factors(&self, dt: f64, factors: &mut Vec<[f64; 2]>) {
        factors.clear();
        factors.extend(self.mass.iter().zip(&self.inertia).map(|(&m, &i)| [0.5 * dt / m, 0.5 * dt / i]));
    }

    /// The prescribed particles' indices, in order.
    pub(crate) fn prescribed_ones(&self) -> Vec<u32> {
        (0..self.len() as u32).filter(|&i| self.prescribed[i as usize]).collect()
    }

    /// The state a step changes and the constants it reads, borrowed at once.
    pub(crate) fn motion_and_inertia<'a>(&'a mut self, half_kick: &'a [[f64; 2]]) -> (Motion<'a>, Inertia<'a>) {
        (
            Motion {
                position: &mut self.position,
                velocity: &mut self.velocity,
                spin: &mut self.spin,
                force: &self.force,
                torque: &self.torque,
                drive_force: &mut self.drive_force,
                drive_torque: &mut self.drive_torque,
            },
            Inertia { half_kick, prescribed: &self.prescribed, turns_freely: &self.turns_freely },
        )
    }
}

/// Bonds with their constants, history and last response.
#[derive(Clone, Debug, Default)]
pub struct Bonds {
    pub pair: Vec<[u32; 2]>,
    /// Fixed, with `dashpot`, once the solver has stepped: the bond stage
    /// keeps its own copy in columns.
    pub law: Vec<SoftBond>,
    /// Each bond's history when the solver is built. From then on only the
    /// states here are kept up; the rest is the bond stage's
    /// (`Solver::bond_history`) and reads NaN here.
    pub history: Vec<BondHistory>,
    /// Viscous normal dashpot coefficient of each bond (N·s/m); zero when off.
    pub dashpot: Vec<f64>,
}

impl Bonds {
    pub fn len(&self) -> usize {
        self.pair.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pair.is_empty()
    }
}

/// What an unbonded contact is made of: the soft-bond stiffness and a friction coefficient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactModel {
    pub bond: SoftBondParams,
    pub friction: f64,
}

impl ContactModel {
    pub fn between(&self, ri: f64, rj: f64) -> LinearContact {
        let as_bond = SoftBond::new(&self.bond, ri, rj, ri + rj);
        LinearContact {
            // The paper's symmetric k_n·A: a bond's optional extensions are not a contact's.
            normal_stiffness: as_bond.linear_normal_stiffness(),
            shear_stiffness: as_bond.shear_stiffness(),
            friction: self.friction,
            lever_i: as_bond.lever_i,
        }
    }
}

/// Candidate contact pairs (within reach after the last neighbour rebuild) with their shear history.
#[derive(Clone, Debug, Default)]
pub struct Contacts {
    /// Sorted by (i, j), i < j, so history can be merged across rebuilds.
    pub pair: Vec<[u32; 2]>,
    pub law: Vec<LinearContact>,
    pub shear_disp: Vec<f64>,
    /// Each contact's overlap (m, ≤ 0 apart) and shear force (N) at the last
    /// step: what its stored energy is computed from.
    pub overlap: Vec<f64>,
    pub shear_force: Vec<f64>,
}
