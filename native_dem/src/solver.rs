//! The time step as an explicit pipeline of named stages (after Yade):
//! half kick and drift → neighbour update → bond law → contact law →
//! local damping → half kick.

use std::sync::Mutex;
use std::time::Instant;

use crossbeam_utils::CachePadded;
use rayon::prelude::*;

use crate::affine_frame::AffineFrame;
use crate::balance::Balance;
use crate::dim::Vect;
use crate::laws::{void_growth_bond, BondHistory, BondResponse, BondState};
use crate::neighbors::{CellGrid, Incidence};
use crate::shares::{Disjoint, FinishOwned, ForcesOnly, Share, Shares, StageInputs, StageOutputs};
use crate::stage_clock::{Stage, StageClock, TimeByStage};
use crate::team::{self, Team, TeamWaits};
use crate::world::{unchecked, Bonds, ContactModel, Contacts, Inertia, Motion, Particles};

/// Below this many particles a step runs on the calling thread: handing its
/// stages out costs more than it saves.
pub const PARALLEL_FROM_PARTICLES: usize = 2048;

/// Steps between fits of the affine frame the list's validity is measured
/// against: between them the frame lags the specimen by a few steps' moves,
/// which the residuals then carry.
const REFIT_FRAME_EVERY: u64 = 4;

/// Runs of discs the rebuild's pair search has for each member of a team.
const PAIR_SEARCH_RUNS_PER_MEMBER: usize = 8;

/// Blow-up limits shared by every engine. A fragment thrown clear when a bond
/// snaps may legitimately cross its own radius in a step; several radii, or
/// half a radian of spin, per step can only be an unstable integration.
pub const MAX_TRAVEL_RADII_PER_STEP: f64 = 5.0;
pub const MAX_ROTATION_PER_STEP_RAD: f64 = 0.5;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    pub timestep_s: f64,
    /// Cundall local damping coefficient α (0 = none).
    pub local_damping: f64,
    /// Extra reach of the neighbour list beyond touching (m).
    pub skin_m: f64,
    pub contact: ContactModel,
    /// A free particle moving more than this fraction of the smallest radius
    /// in one step means the integration has blown up.
    pub max_step_fraction_of_radius: f64,
    /// Steps between energy-balance checks: kinetic energy beyond twice the
    /// energy ever put in (initial energy + work of the prescribed particles)
    /// can only come from an unstable integration.
    pub energy_check_every: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondEvent {
    /// The step during which the bond changed state (0: at set-up).
    pub step: u64,
    pub bond: usize,
    pub state: BondState,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The integration blew up: typically a timestep above the critical one.
    Unstable {
        step: u64,
        particle: usize,
        step_displacement_m: f64,
        limit_m: f64,
    },
    /// A disc turning this far in one step: the rotation has blown up, even if
    /// the bonds it tears dissipate the energy before the balance notices.
    Spinning {
        step: u64,
        particle: usize,
        rotation_rad: f64,
    },
    /// Kinetic energy outgrew every source of energy.
    EnergyGrowth {
        step: u64,
        kinetic_j: f64,
        supplied_j: f64,
    },
    NonFinite {
        step: u64,
        particle: usize,
    },
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::Unstable { step, particle, step_displacement_m, limit_m } => write!(
                f,
                "numerical instability at step {step}: particle {particle} moved {step_displacement_m:.3e} m in one step \
                 (limit {limit_m:.3e} m); the timestep is probably above the critical timestep"
            ),
            StepError::EnergyGrowth { step, kinetic_j, supplied_j } => write!(
                f,
                "numerical instability at step {step}: kinetic energy {kinetic_j:.3e} J exceeds twice the \
                 {supplied_j:.3e} J ever supplied; the timestep is probably above the critical timestep"
            ),
            StepError::Spinning { step, particle, rotation_rad } => write!(
                f,
                "numerical instability at step {step}: particle {particle} turned {rotation_rad:.3} rad in one step; \
                 the timestep is probably above the critical timestep"
            ),
            StepError::NonFinite { step, particle } => {
                write!(f, "numerical instability at step {step}: particle {particle} has a non-finite position or velocity")
            }
        }
    }
}

impl std::error::Error for StepError {}

pub struct Solver {
    pub particles: Particles,
    pub bonds: Bonds,
    pub contacts: Contacts,
    pub settings: SolverSettings,
    step: u64,
    bond_incidence: Incidence,
    /// The force stages' work, one share per thread.
    shares: Shares,
    /// A contact list was rebuilt or a bond broke since the work was shared out.
    shares_stale: bool,
    /// The threads of the parallel stages; none on one thread.
    team: Option<Team>,
    /// Each thread's part of the drift's discs and of the force stages'
    /// slabs, moved towards equal finishing times as the steps run, or as
    /// pinned (`pin_thread_split`).
    drift_balance: Balance,
    force_balance: Balance,
    pinned_split: Option<Vec<f64>>,
    /// The waits of teams this solver has replaced, and its steps' time by stage.
    past_team_waits: TeamWaits,
    clock: StageClock,
    /// Whether steps run compiled for AVX2 ([`step`](Self::step)).
    avx2: bool,
    positions_at_rebuild: Vec<Vect>,
    /// The map the discs' moves since the rebuild are measured against,
    /// fitted after each step for the next (`affine_frame.rs`).
    frame: AffineFrame,
    rebuild_due: bool,
    /// The grid of the last rebuild, kept to watch the free-flying particles.
    grid: Option<CellGrid>,
    /// Particles with neither an intact bond nor a contact candidate at the last
    /// rebuild. Their own motion does not invalidate the list (a fragment thrown
    /// clear would otherwise force a rebuild every step); instead each step
    /// checks whether one has come within reach of anything.
    free_flying: Vec<u32>,
    is_free_flying: Vec<bool>,
    min_radius: f64,
    max_radius: f64,
    events: Vec<BondEvent>,
    /// Initial energy plus work done on the system by the prescribed particles (J).
    supplied_energy: f64,
    rebuilds: u64,
    /// Each bond's rest vector (m), kept only when some bond's law reads the
    /// dilatation around it, and each disc's dilatation J − 1 this step.
    rest_vectors: Vec<Vect>,
    dilatation: Vec<f64>,
    /// Each particle's ½Δt/m and ½Δt/I, and the Δt they were taken at: set
    /// at the first step, again whenever the timestep changes. Masses,
    /// inertias and which particles are prescribed are read then, so they
    /// may be changed before the first step only.
    half_kick: Vec<[f64; 2]>,
    half_kick_dt: f64,
    /// The prescribed particles, in order, taken with the half-kick factors:
    /// a step's external work is theirs, and they are a few of many.
    prescribed: Vec<u32>,
}

impl Solver {
    pub fn new(particles: Particles, bonds: Bonds, settings: SolverSettings) -> Solver {
        let bond_incidence = Incidence::build(particles.len(), &bonds.pair);
        let rest_vectors = if bonds.law.iter().any(|b| b.needs_dilatation()) {
            let x = &particles.position;
            bonds.pair.iter().map(|&[i, j]| x[j as usize] - x[i as usize]).collect()
        } else {
            Vec::new()
        };
        let min_radius = particles.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let max_radius = particles.radius.iter().cloned().fold(0.0, f64::max);
        let mut solver = Solver {
            shares: Shares::default(),
            shares_stale: true,
            avx2: crate::cpu::has_avx2(),
            team: None,
            drift_balance: Balance::new(1),
            force_balance: Balance::new(1),
            pinned_split: None,
            past_team_waits: TeamWaits::default(),
            clock: StageClock::default(),
            particles,
            bonds,
            contacts: Contacts::default(),
            settings,
            step: 0,
            bond_incidence,
            positions_at_rebuild: Vec::new(),
            frame: AffineFrame::at_rest(),
            rebuild_due: true,
            grid: None,
            free_flying: Vec::new(),
            is_free_flying: Vec::new(),
            min_radius,
            max_radius,
            events: Vec::new(),
            supplied_energy: 0.0,
            rebuilds: 0,
            rest_vectors,
            dilatation: Vec::new(),
            half_kick: Vec::new(),
            half_kick_dt: f64::NAN,
            prescribed: Vec::new(),
        };
        solver.update_neighbours();
        solver.assemble_team();
        solver.compute_forces(0.0, false);
        // From here on the bond stage keeps the histories, and the states
        // here follow theirs: what is left would only go stale.
        for h in &mut solver.bonds.history {
            (h.shear_disp, h.rotation, h.max_edge_stretch) = (f64::NAN, f64::NAN, f64::NAN);
        }
        solver.apply_local_damping();
        solver.supplied_energy = solver.kinetic_energy() + solver.strain_energy();
        solver
    }

    /// How often the neighbour list has been rebuilt.
    pub fn neighbour_rebuilds(&self) -> u64 {
        self.rebuilds
    }

    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Bond state changes since the last call, in step then bond order.
    pub fn take_events(&mut self) -> Vec<BondEvent> {
        std::mem::take(&mut self.events)
    }

    /// One velocity-Verlet step. On a CPU with AVX2 it runs compiled for
    /// it: the bond stage four bonds per instruction (`bond_lanes.rs`), and
    /// three-operand forms of every other instruction. AVX2 brings no fused
    /// multiply-add (a feature of its own), so a step gives the same bits
    /// with it as without it.
    pub fn step(&mut self) -> Result<(), StepError> {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only on a CPU that has AVX2.
            return unsafe { self.step_avx2() };
        }
        self.step_stages()
    }

    /// Every later step runs as every CPU of this architecture runs it,
    /// whatever this one has: what the AVX2 step is checked against.
    pub fn use_portable_instructions(&mut self) {
        self.avx2 = false;
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_avx2(&mut self) -> Result<(), StepError> {
        self.step_stages()
    }

    #[inline(always)]
    fn step_stages(&mut self) -> Result<(), StepError> {
        let dt = self.settings.timestep_s;
        let start = Instant::now();
        self.assemble_team();
        self.refresh_half_kick_factors(dt);
        self.kick_and_drift(dt)?;
        let lap = self.clock.lap(Stage::KickAndDrift, start);
        self.update_neighbours();
        let lap = self.clock.lap(Stage::NeighbourUpdate, lap);
        if !self.compute_forces(dt, true) {
            self.damp_and_kick();
        }
        let lap = self.clock.lap(Stage::Forces, lap);
        self.account_external_work(dt);
        self.step += 1;
        self.clock.count_step();
        if self.settings.energy_check_every > 0 && self.step % self.settings.energy_check_every == 0 {
            let kinetic = self.kinetic_energy();
            if kinetic > 2.0 * self.supplied_energy.max(0.0) + f64::MIN_POSITIVE {
                return Err(StepError::EnergyGrowth {
                    step: self.step,
                    kinetic_j: kinetic,
                    supplied_j: self.supplied_energy,
                });
            }
        }
        self.clock.lap(Stage::Other, lap);
        Ok(())
    }

    /// Where the steps so far spent their wall time, stage by stage.
    pub fn time_by_stage(&self) -> TimeByStage {
        let current = self.team.as_ref().map_or_else(TeamWaits::default, Team::waits);
        self.clock.reading(self.past_team_waits.plus(current))
    }

    fn refresh_half_kick_factors(&mut self, dt: f64) {
        if dt.to_bits() != self.half_kick_dt.to_bits() || self.half_kick.len() != self.particles.len() {
            self.particles.half_kick_factors(dt, &mut self.half_kick);
            self.half_kick_dt = dt;
            self.prescribed = self.particles.prescribed_ones();
        }
        #[cfg(debug_assertions)]
        if self.step % 1024 == 0 {
            let mut now = Vec::new();
            self.particles.half_kick_factors(dt, &mut now);
            debug_assert!(now == self.half_kick, "a mass or inertia changed after the first step");
            debug_assert!(
                self.particles.prescribed_ones() == self.prescribed,
                "a disc was prescribed after the first step"
            );
        }
    }

    /// First half of velocity Verlet: v(t+½Δt) and x(t+Δt). Also the cheapest
    /// place to notice a blow-up and a need to rebuild the neighbour list.
    #[inline(always)]
    fn kick_and_drift(&mut self, dt: f64) -> Result<(), StepError> {
        let (Motion { position, velocity, spin, drive_force, drive_torque, .. }, inertia) =
            self.particles.motion_and_inertia(&self.half_kick);
        let limit = self.settings.max_step_fraction_of_radius * self.min_radius;
        let n = position.len();
        assert!(velocity.len() == n && spin.len() == n, "positions, velocities and spins disagree in number");
        let drift = Drift::new(
            n,
            Drift {
                inertia,
                drive_force,
                drive_torque,
                at_rebuild: &self.positions_at_rebuild,
                is_free_flying: &self.is_free_flying,
                frame: &self.frame,
                dt,
                limit_sq: limit * limit,
            },
        );
        let step_number = self.step;
        let check = |i: usize, v: &Vect, w: f64| blow_up(step_number, i, *v * dt, w * dt, limit);
        let moved = if let Some(team) = &self.team {
            let moved = drift_on_team(team, self.avx2, &self.drift_balance, &drift, position, velocity, spin, &check);
            self.drift_balance.look();
            moved?
        } else {
            match drift.run((0, position, velocity, spin), &check) {
                (_, Some(error)) => return Err(error),
                (moved, None) => moved,
            }
        };
        // Either measure alone proves the list still holds every pair that can touch.
        let (skin, contact) = (self.settings.skin_m, 2.0 * self.max_radius);
        let list_may_miss = AffineFrame::at_rest().may_admit_new_pair(moved.displacement_sq, contact, skin)
            && self.frame.may_admit_new_pair(moved.residual_sq, contact, skin);
        self.rebuild_due |= list_may_miss || self.free_flyer_within_reach();
        // The watch over free-flying discs reads the grid near where they are
        // now, which holds only while every other disc is within half a skin
        // of where it was built: with any, the frame stays at rest.
        // Any map keeps the rule safe, so the fit, which one thread runs while
        // the others wait, is taken again only every few steps.
        self.frame = if !self.free_flying.is_empty() || self.rebuild_due {
            AffineFrame::at_rest()
        } else if self.step % REFIT_FRAME_EVERY == 0 || self.frame.is_at_rest() {
            AffineFrame::fit(&self.positions_at_rebuild, &self.particles.position)
        } else {
            std::mem::replace(&mut self.frame, AffineFrame::at_rest())
        };
        Ok(())
    }

    /// Whether the stages run on several threads: only when the pool the
    /// solver runs in has several and the scene is large enough to repay
    /// handing the work out.
    fn threaded(&self) -> bool {
        rayon::current_num_threads() > 1 && self.particles.len() >= PARALLEL_FROM_PARTICLES
    }

    /// A team as large as the pool the solver runs in (up to the most items
    /// a stage hands out, one per member), or none on one thread.
    fn assemble_team(&mut self) {
        let size = if self.threaded() { rayon::current_num_threads().min(team::MAX_ITEMS) } else { 1 };
        if self.team.as_ref().map_or(1, Team::size) != size {
            if let Some(old) = self.team.take() {
                self.past_team_waits = self.past_team_waits.plus(old.waits());
            }
            self.team = (size > 1).then(|| Team::new(size));
        }
        if self.force_balance.members() != size {
            self.split_afresh(size);
        }
    }

    /// The drift's and the force stages' split for a team of `size`: as
    /// pinned, if pinned for that many, or else equal to start with.
    fn split_afresh(&mut self, size: usize) {
        let balance = || match &self.pinned_split {
            Some(split) if split.len() == size => Balance::pinned(split),
            _ => Balance::new(size),
        };
        (self.drift_balance, self.force_balance) = (balance(), balance());
    }

    /// Each thread's part of the work, in team order (the calling thread
    /// first), kept from now on whenever the solver runs on as many threads
    /// as `split` has parts (any positive numbers: they are scaled to add
    /// up to one); `None` to let the parts follow the threads' times again.
    /// The results are the same either way, bit for bit; a pinned split
    /// makes the timing of two runs comparable, and lets the tests change
    /// the split at a step of their choosing.
    pub fn pin_thread_split(&mut self, split: Option<&[f64]>) {
        if let Some(split) = split {
            // Checked here, where the caller can see it, rather than at the next step.
            drop(Balance::pinned(split));
        }
        self.pinned_split = split.map(<[f64]>::to_vec);
        self.split_afresh(self.team.as_ref().map_or(1, Team::size));
    }

    /// Each thread's part of the force stages' discs, the calling thread's
    /// first: equal at the start, then as the threads' times have moved it.
    pub fn thread_split(&self) -> &[f64] {
        self.force_balance.fractions()
    }

    /// A prescribed particle is held on its path against the interaction force,
    /// so whatever holds it does work −F·v.
    #[inline(always)]
    fn account_external_work(&mut self, dt: f64) {
        let p = &self.particles;
        let mut work = 0.0;
        for &i in &self.prescribed {
            let i = i as usize;
            // A freely turning pin is held in position only: its torque does no external work.
            let held_torque = if p.turns_freely[i] { 0.0 } else { p.torque[i] };
            work -= (p.force[i].dot(&p.velocity[i]) + held_torque * p.spin[i]) * dt;
        }
        self.supplied_energy += work.max(0.0);
    }

    /// Whether some free-flying particle is now within contact reach of another.
    /// Every other particle has moved less than half a skin since the grid was
    /// built, which the grid's margin of one and a half skins allows for, so
    /// the grid still offers every candidate.
    fn free_flyer_within_reach(&self) -> bool {
        let (Some(grid), p, skin) = (&self.grid, &self.particles, self.settings.skin_m) else {
            return false;
        };
        let within = |f: usize, j: usize| {
            let r = p.radius[f] + p.radius[j] + skin;
            j != f && (p.position[j] - p.position[f]).norm_squared() < r * r
        };
        self.free_flying.iter().enumerate().any(|(k, &f)| {
            let f = f as usize;
            grid.near(p.position[f], p.radius[f]).any(|j| !self.is_free_flying[j] && within(f, j))
                || self.free_flying[k + 1..].iter().any(|&g| within(f, g as usize))
        })
    }

    fn update_neighbours(&mut self) {
        if !self.rebuild_due {
            return;
        }
        self.rebuild_due = false;
        self.rebuilds += 1;
        let p = &self.particles;
        let skin = self.settings.skin_m;
        // Half a skin beyond the reach, for the free-flyer watch between rebuilds.
        let grid = CellGrid::build(&p.position, &p.radius, 1.5 * skin);
        let bonds = &self.bonds;
        let incidence = &self.bond_incidence;
        let bonded = |i: usize, j: usize| {
            incidence.of(i).iter().any(|&e| {
                let k = (e >> 1) as usize;
                let pair = bonds.pair[k];
                (pair[0] as usize == j || pair[1] as usize == j) && !bonds.history[k].state.is_broken()
            })
        };
        let reach = |i: usize, j: usize| p.radius[i] + p.radius[j] + skin;
        let pairs = match &self.team {
            Some(team) => {
                // Several runs a member, claimed until none is left: a run's
                // cost follows its discs' neighbourhoods, which the numbering
                // need not spread evenly (in the lap joint the first half of
                // the discs cost three times the second).
                let runs = (PAIR_SEARCH_RUNS_PER_MEMBER * team.size()).min(team::MAX_ITEMS);
                grid.pairs_within_on(&p.position, &p.radius, runs, &|items, job| team.run(items, job), reach, |i, j| {
                    !bonded(i, j)
                })
            }
            None => grid.pairs_within(&p.position, &p.radius, reach, |i, j| !bonded(i, j)),
        };
        let old = std::mem::take(&mut self.contacts);
        let mut contacts = Contacts::default();
        let mut o = 0;
        for pair in pairs {
            while o < old.pair.len() && old.pair[o] < pair {
                o += 1;
            }
            // A pair still in reach keeps its shear history, and its law: the
            // same radii give the same law, without building it again.
            if o < old.pair.len() && old.pair[o] == pair {
                contacts.law.push(old.law[o]);
                contacts.shear_disp.push(old.shear_disp[o]);
            } else {
                let (i, j) = (pair[0] as usize, pair[1] as usize);
                contacts.law.push(self.settings.contact.between(p.radius[i], p.radius[j]));
                contacts.shear_disp.push(0.0);
            }
            contacts.pair.push(pair);
        }
        let n = contacts.pair.len();
        contacts.overlap = vec![0.0; n];
        contacts.shear_force = vec![0.0; n];
        self.contacts = contacts;
        self.shares_stale = true;
        self.positions_at_rebuild = p.position.clone();
        let mut engaged = vec![false; p.len()];
        for pair in self.contacts.pair.iter().chain(
            self.bonds.pair.iter().zip(&self.bonds.history).filter(|(_, h)| !h.state.is_broken()).map(|(pair, _)| pair),
        ) {
            engaged[pair[0] as usize] = true;
            engaged[pair[1] as usize] = true;
        }
        self.is_free_flying = engaged.iter().zip(&p.prescribed).map(|(&e, &fixed)| !e && !fixed).collect();
        self.free_flying = (0..p.len() as u32).filter(|&i| self.is_free_flying[i as usize]).collect();
        self.grid = Some(grid);
    }

    /// The bond and contact stages, each thread over its share. Every disc's
    /// force is the sum of its kicks in interaction order, bonds first, on
    /// any number of threads (`shares.rs`). With `damp_and_kick` and a team,
    /// each thread then damps and kicks the discs its share owns, and the
    /// halo's are done once their kicks are added: one hand-out fewer per
    /// step, and the discs' forces and velocities are still in the core's
    /// caches. Returns whether it did.
    #[inline(always)]
    fn compute_forces(&mut self, dt: f64, damp_and_kick: bool) -> bool {
        self.dilatation_from_bonds();
        if self.shares_stale || self.shares.fractions() != self.force_balance.fractions() {
            let (position, b, split) = (&self.particles.position, &self.bonds, self.force_balance.fractions());
            self.shares.share_out(split, position, &b.pair, &b.law, &b.dashpot, &b.history, &self.contacts.pair);
            self.shares_stale = false;
        }
        let Particles {
            position,
            velocity,
            spin,
            force,
            torque,
            radius,
            drive_force,
            drive_torque,
            prescribed,
            turns_freely,
            ..
        } = &mut self.particles;
        let Bonds { law, .. } = &self.bonds;
        let Contacts { pair: contact_pair, law: contact_law, shear_disp, overlap, shear_force } = &mut self.contacts;
        let Shares { shares, halo, .. } = &mut self.shares;
        let n = position.len();
        let (velocity, spin) = (Disjoint::new(velocity), Disjoint::new(spin));
        let input = StageInputs {
            position,
            velocity: velocity.reader(),
            spin: spin.reader(),
            radius,
            dilatation: &self.dilatation,
            bond_law: law,
            contact_pair,
            contact_law,
            dt,
        };
        let out = StageOutputs {
            force: Disjoint::new(force),
            torque: Disjoint::new(torque),
            shear_disp: Disjoint::new(shear_disp),
            overlap: Disjoint::new(overlap),
            shear_force: Disjoint::new(shear_force),
        };
        let kicked = match &self.team {
            Some(team) => {
                let inertia = Inertia { half_kick: &self.half_kick, prescribed, turns_freely };
                let kick = damp_and_kick && inertia.holds(n);
                let finish = DampAndKickOwned {
                    inertia,
                    alpha: self.settings.local_damping,
                    force: &out.force,
                    torque: &out.torque,
                    velocity: &velocity,
                    spin: &spin,
                    drive_force: Disjoint::new(drive_force),
                    drive_torque: Disjoint::new(drive_torque),
                };
                // On cache lines of their own, as the drift's runs are.
                let locked: Vec<CachePadded<Mutex<&mut Share>>> =
                    shares.iter_mut().map(|share| CachePadded::new(Mutex::new(share))).collect();
                // A closure is compiled once, for the portable instruction set:
                // the shares choose again.
                let (avx2, balance) = (self.avx2, &self.force_balance);
                let dispatched = Instant::now();
                team.run(locked.len(), &|s| {
                    let share = &mut *locked[s].lock().unwrap();
                    if kick {
                        share.run_for_cpu::<true>(avx2, &input, &out, &finish);
                    } else {
                        share.run_for_cpu::<true>(avx2, &input, &out, &ForcesOnly);
                    }
                    balance.finished(s, dispatched);
                });
                drop(locked);
                self.force_balance.look();
                // SAFETY: every thread is done; the halo's discs are the rest.
                unsafe {
                    Shares::add_halo(halo, shares, &out.force, &out.torque);
                    if kick {
                        assert!(finish.holds(n) && halo.iter().all(|&p| (p as usize) < n));
                        halo.iter().for_each(|&p| finish.finish(p as usize));
                    }
                }
                kick
            }
            None => {
                shares[0].run::<false>(&input, &out);
                false
            }
        };
        if self.shares.shares.iter().all(|s| s.changes.is_empty()) {
            return kicked;
        }
        let mut broken = Vec::new();
        for (bond, state) in self.shares.changes() {
            self.bonds.history[bond as usize].state = state;
            if state.is_broken() {
                broken.push(bond as usize);
            }
            // Labelled with the step being completed: the state holds from its end on.
            self.events.push(BondEvent { step: self.step + (dt > 0.0) as u64, bond: bond as usize, state });
        }
        if !broken.is_empty() {
            for bond in broken {
                self.hand_to_contacts(bond);
            }
            self.shares_stale = true;
        }
        kicked
    }

    /// A broken bond's pair joins the contact list, where the rebuild that
    /// would otherwise follow the break puts it if it is within reach: a pair
    /// out of touch adds nothing, so the forces are the same either way, and
    /// the list, sorted as before, is not searched again.
    fn hand_to_contacts(&mut self, bond: usize) {
        let [a, b] = self.bonds.pair[bond];
        let pair = [a.min(b), a.max(b)];
        let c = &mut self.contacts;
        let at = c.pair.partition_point(|p| *p < pair);
        if c.pair.get(at) == Some(&pair) {
            return;
        }
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        c.pair.insert(at, pair);
        c.law.insert(at, self.settings.contact.between(self.particles.radius[i], self.particles.radius[j]));
        c.shear_disp.insert(at, 0.0);
        c.overlap.insert(at, 0.0);
        c.shear_force.insert(at, 0.0);
    }

    /// Each disc's dilatation J − 1 fitted to its intact bonds, for laws that
    /// read it; empty when no bond does. Positions are this step's: no lag.
    fn dilatation_from_bonds(&mut self) {
        if self.rest_vectors.is_empty() {
            return;
        }
        let Bonds { pair, history, .. } = &self.bonds;
        let (incidence, rest, position) = (&self.bond_incidence, &self.rest_vectors, &self.particles.position);
        let one = |i: usize, dilatation: &mut f64| {
            let mut fit = void_growth_bond::StrainFit::default();
            for &e in incidence.of(i) {
                let k = (e >> 1) as usize;
                if !history[k].state.is_broken() {
                    let [a, b] = pair[k];
                    fit.add(position[b as usize] - position[a as usize], rest[k]);
                }
            }
            *dilatation = fit.dilatation();
        };
        self.dilatation.resize(position.len(), 0.0);
        if position.len() < PARALLEL_FROM_PARTICLES {
            self.dilatation.iter_mut().enumerate().for_each(|(i, d)| one(i, d));
        } else {
            self.dilatation.par_iter_mut().enumerate().with_min_len(512).for_each(|(i, d)| one(i, d));
        }
    }

    /// Cundall's local damping: each force component is reduced by α|F| against the motion.
    fn apply_local_damping(&mut self) {
        self.damp_and_maybe_kick(false);
    }

    /// Local damping, then the second half kick of velocity Verlet: v(t+Δt).
    #[inline(always)]
    fn damp_and_kick(&mut self) {
        self.damp_and_maybe_kick(true);
    }

    /// `kick` false: damping only (the set-up, before the first step). On
    /// one thread: a step on a team damps and kicks in its force stage
    /// ([`compute_forces`](Self::compute_forces)), and the set-up's damping
    /// happens once.
    #[inline(always)]
    fn damp_and_maybe_kick(&mut self, kick: bool) {
        let alpha = self.settings.local_damping;
        let (Motion { velocity, spin, force, torque, drive_force, drive_torque, .. }, inertia) =
            self.particles.motion_and_inertia(&self.half_kick);
        let n = velocity.len();
        assert!(spin.len() == n && drive_force.len() == n && drive_torque.len() == n);
        let kick = DampAndKick::new(n, DampAndKick { inertia, force, torque, alpha, kick });
        let work = velocity.iter_mut().zip(spin.iter_mut()).zip(drive_force.iter_mut()).zip(drive_torque.iter_mut());
        for (i, (((v, w), d), dt)) in work.enumerate() {
            kick.one(i, v, w, d, dt);
        }
    }

    /// Kinetic energy of the free particles (J), and the spin energy of freely
    /// turning pins; prescribed ones otherwise move rigidly by design.
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| match (p.prescribed[i], p.turns_freely[i]) {
                (false, _) => 0.5 * (p.mass[i] * p.velocity[i].norm_squared() + p.inertia[i] * p.spin[i] * p.spin[i]),
                (true, true) => 0.5 * p.inertia[i] * p.spin[i] * p.spin[i],
                (true, false) => 0.0,
            })
            .sum()
    }

    /// What bond k carries at the end of the last step: its law evaluated
    /// again at the positions that step's forces were taken at, on a copy of
    /// its history with no further increment, so the same numbers the step
    /// computed.
    pub fn bond_response(&self, k: usize) -> BondResponse {
        let [i, j] = self.bonds.pair[k];
        let (i, j) = (i as usize, j as usize);
        let position = &self.particles.position;
        let distance = (position[j] - position[i]).norm();
        let local_dilatation =
            if self.dilatation.is_empty() { 0.0 } else { 0.5 * (self.dilatation[i] + self.dilatation[j]) };
        let mut history = self.bond_history(k);
        let mut response = BondResponse::default();
        self.bonds.law[k].update(&mut history, distance, 0.0, 0.0, local_dilatation, &mut response);
        response
    }

    /// Elastic energy stored in bonds and contacts (J). The bonds' energies
    /// are taken several bonds per instruction where the shares allow, and
    /// summed in bond order: the bits of
    /// [`strain_energy_one_bond_at_a_time`](Self::strain_energy_one_bond_at_a_time).
    pub fn strain_energy(&self) -> f64 {
        match self.shares.stored_energies(self.avx2, &self.particles.position) {
            Some(per_bond) => per_bond.iter().sum::<f64>() + self.contact_energy(),
            None => self.strain_energy_one_bond_at_a_time(),
        }
    }

    /// [`strain_energy`](Self::strain_energy) with each bond's law evaluated
    /// on its own: what the packed sum is checked against.
    pub fn strain_energy_one_bond_at_a_time(&self) -> f64 {
        let law = &self.bonds.law;
        let bonds: f64 =
            (0..law.len()).map(|k| law[k].stored_energy(&self.bond_history(k), &self.bond_response(k))).sum();
        bonds + self.contact_energy()
    }

    /// Bond k's history at the end of the last step. The bond stage keeps
    /// the histories from the solver's first force stage on (`shares.rs`);
    /// `bonds.history` holds only their states.
    pub fn bond_history(&self, k: usize) -> BondHistory {
        self.shares.history_of(k)
    }

    fn contact_energy(&self) -> f64 {
        let c = &self.contacts;
        c.law.iter().zip(&c.overlap).zip(&c.shear_force).map(|((law, &o), &f)| law.stored_energy(o, f)).sum()
    }
}

/// How far a disc has moved since the rebuild, squared: in all, and past
/// what the solver's affine frame explains. Largest over discs by `max`,
/// which is exact, so the same on any number of threads.
#[derive(Clone, Copy, Default)]
struct Moved {
    displacement_sq: f64,
    residual_sq: f64,
}

impl Moved {
    fn max(self, other: Moved) -> Moved {
        Moved {
            displacement_sq: self.displacement_sq.max(other.displacement_sq),
            residual_sq: self.residual_sq.max(other.residual_sq),
        }
    }
}

/// A run of discs from its first index on: their positions, velocities and spins.
type DiscRun<'r> = (usize, &'r mut [Vect], &'r mut [Vect], &'r mut [f64]);

/// Whether disc i's step (its velocity and spin now) is a blow-up, and which.
type BlowUpCheck<'c> = dyn Fn(usize, &Vect, f64) -> Option<StepError> + Sync + 'c;

/// What the first half kick and the drift read, shared by every particle.
struct Drift<'a> {
    inertia: Inertia<'a>,
    drive_force: &'a [Vect],
    drive_torque: &'a [f64],
    at_rebuild: &'a [Vect],
    is_free_flying: &'a [bool],
    frame: &'a AffineFrame,
    dt: f64,
    limit_sq: f64,
}

impl<'a> Drift<'a> {
    /// `drift`, checked to hold `n` particles: [`one`](Self::one) reads its
    /// slices without bounds checks.
    fn new(n: usize, drift: Drift<'a>) -> Drift<'a> {
        let lengths =
            [drift.drive_force.len(), drift.drive_torque.len(), drift.at_rebuild.len(), drift.is_free_flying.len()];
        assert!(
            drift.inertia.holds(n) && lengths.iter().all(|&l| l == n),
            "the integrator's inputs disagree in number"
        );
        drift
    }

    /// Kicks and drifts particle i < n. Returns how far it has moved since the
    /// rebuild (nothing for a free flyer, which is watched apart), and whether
    /// its step needs the exact blow-up check: squared lengths settle every
    /// ordinary step without a square root.
    #[inline(always)]
    fn one(&self, i: usize, x: &mut Vect, v: &mut Vect, w: &mut f64) -> (Moved, bool) {
        assert!(i < self.at_rebuild.len());
        let dt = self.dt;
        // SAFETY: i < n, and `new` checked every slice to hold n.
        let (drive_force, drive_torque, at_rebuild, is_free_flying, prescribed) = unsafe {
            (
                *unchecked(self.drive_force, i),
                *unchecked(self.drive_torque, i),
                *unchecked(self.at_rebuild, i),
                *unchecked(self.is_free_flying, i),
                self.inertia.is_prescribed(i),
            )
        };
        // SAFETY: as above.
        unsafe { self.inertia.half_kick(i, v, w, drive_force, drive_torque) };
        let step = *v * dt;
        *x += step;
        let suspect =
            !prescribed && !(step.norm_squared() <= self.limit_sq && w.abs() * dt <= MAX_ROTATION_PER_STEP_RAD);
        let moved = if is_free_flying {
            Moved::default()
        } else {
            let displacement = *x - at_rebuild;
            Moved {
                displacement_sq: displacement.norm_squared(),
                residual_sq: self.frame.residual_sq(displacement, at_rebuild),
            }
        };
        (moved, suspect)
    }

    /// Kicks and drifts a run of discs. Returns the largest move and the
    /// run's first blow-up, if any.
    #[inline(always)]
    fn run(&self, (first, x, v, w): DiscRun, check: &BlowUpCheck) -> (Moved, Option<StepError>) {
        let (mut moved, mut error) = (Moved::default(), None);
        for (k, ((x, v), w)) in x.iter_mut().zip(v.iter_mut()).zip(w.iter_mut()).enumerate() {
            let (m, suspect) = self.one(first + k, x, v, w);
            moved = moved.max(m);
            if suspect && error.is_none() {
                error = check(first + k, v, *w);
            }
        }
        (moved, error)
    }

    /// [`run`](Self::run), compiled for AVX2 if `avx2` (which the caller
    /// has checked this CPU to have): the team's job that calls it is a
    /// closure, compiled for the portable instruction set.
    fn run_for_cpu(&self, avx2: bool, discs: DiscRun, check: &BlowUpCheck) -> (Moved, Option<StepError>) {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the caller checked that this CPU has AVX2.
            return unsafe { self.run_avx2(discs, check) };
        }
        let _ = avx2;
        self.run(discs, check)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, discs: DiscRun, check: &BlowUpCheck) -> (Moved, Option<StepError>) {
        self.run(discs, check)
    }
}

/// What local damping and the second half kick read, shared by every particle.
struct DampAndKick<'a> {
    inertia: Inertia<'a>,
    force: &'a [Vect],
    torque: &'a [f64],
    alpha: f64,
    /// False: damping only (the set-up, before the first step).
    kick: bool,
}

impl<'a> DampAndKick<'a> {
    /// `kick`, checked to hold `n` particles (the half-kick factors only if
    /// it kicks): [`one`](Self::one) reads its slices without bounds checks.
    fn new(n: usize, kick: DampAndKick<'a>) -> DampAndKick<'a> {
        assert!(kick.force.len() == n && kick.torque.len() == n, "the integrator's inputs disagree in number");
        assert!(!kick.kick || kick.inertia.holds(n), "the half-kick factors are not set for every particle");
        kick
    }

    #[inline(always)]
    fn one(&self, i: usize, v: &mut Vect, w: &mut f64, drive: &mut Vect, drive_torque: &mut f64) {
        assert!(i < self.force.len());
        // SAFETY: i < n, and `new` checked both slices to hold n.
        let (f, torque) = unsafe { (*unchecked(self.force, i), *unchecked(self.torque, i)) };
        if self.kick {
            // SAFETY: `new` checked the inertia to hold n when it kicks.
            unsafe { damp_and_kick_disc(&self.inertia, self.alpha, i, (f, torque), (v, w), (drive, drive_torque)) };
        } else {
            (*drive, *drive_torque) = damped_drive(self.alpha, (f, torque), (*v, *w));
        }
    }
}

/// Local damping and the second half kick of the discs a share owns, once
/// their forces are complete; on a team, each share's thread does its own.
struct DampAndKickOwned<'s, 'a> {
    inertia: Inertia<'a>,
    alpha: f64,
    force: &'s Disjoint<'a, Vect>,
    torque: &'s Disjoint<'a, f64>,
    velocity: &'s Disjoint<'a, Vect>,
    spin: &'s Disjoint<'a, f64>,
    drive_force: Disjoint<'a, Vect>,
    drive_torque: Disjoint<'a, f64>,
}

impl FinishOwned for DampAndKickOwned<'_, '_> {
    fn holds(&self, n: usize) -> bool {
        let lengths = [self.force.len(), self.torque.len(), self.velocity.len(), self.spin.len()];
        self.inertia.holds(n)
            && lengths.iter().chain(&[self.drive_force.len(), self.drive_torque.len()]).all(|&l| l == n)
    }

    #[inline(always)]
    unsafe fn finish(&self, p: usize) {
        // SAFETY: p is in bounds of every slice, which `holds` checked, and
        // disc p is the calling thread's alone, both by the caller's contract.
        unsafe {
            damp_and_kick_disc(
                &self.inertia,
                self.alpha,
                p,
                (*self.force.at(p), *self.torque.at(p)),
                (self.velocity.at(p), self.spin.at(p)),
                (self.drive_force.at(p), self.drive_torque.at(p)),
            )
        }
    }
}

/// Disc i's force and torque after local damping against its motion: the
/// drive of its next half kicks.
#[inline(always)]
fn damped_drive(alpha: f64, (f, torque): (Vect, f64), (v, w): (Vect, f64)) -> (Vect, f64) {
    (Vect::from_fn(|d, _| locally_damped(f[d], alpha, v[d])), locally_damped(torque, alpha, w))
}

/// Local damping of disc i's force and torque, kept as the drive of its
/// next half kicks, and the second half kick of this step with them.
///
/// # Safety
/// As for [`Inertia::half_kick`].
#[inline(always)]
unsafe fn damp_and_kick_disc(
    inertia: &Inertia,
    alpha: f64,
    i: usize,
    (f, torque): (Vect, f64),
    (v, w): (&mut Vect, &mut f64),
    (drive, drive_torque): (&mut Vect, &mut f64),
) {
    (*drive, *drive_torque) = damped_drive(alpha, (f, torque), (*v, *w));
    // SAFETY: by the caller's contract.
    unsafe { inertia.half_kick(i, v, w, *drive, *drive_torque) };
}

/// The drift over the team, a run of discs per member, and the largest
/// move. Kept out of the step's own code, which one thread runs alone: in
/// it, this code slowed the one-thread step by 3 %.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn drift_on_team(
    team: &Team,
    avx2: bool,
    balance: &Balance,
    drift: &Drift,
    mut position: &mut [Vect],
    mut velocity: &mut [Vect],
    mut spin: &mut [f64],
    check: &BlowUpCheck,
) -> Result<Moved, StepError> {
    assert_eq!(balance.members(), team.size(), "a split for another team");
    // Each member's run and result on cache lines of its own: members that
    // lock neighbouring slots pass the line between their cores at every lock.
    let mut runs: Vec<CachePadded<Mutex<DiscRun>>> = Vec::with_capacity(team.size());
    for cut in balance.cuts(position.len()).windows(2) {
        let length = cut[1] - cut[0];
        let (x, rest_x) = std::mem::take(&mut position).split_at_mut(length);
        let (v, rest_v) = std::mem::take(&mut velocity).split_at_mut(length);
        let (w, rest_w) = std::mem::take(&mut spin).split_at_mut(length);
        (position, velocity, spin) = (rest_x, rest_v, rest_w);
        runs.push(CachePadded::new(Mutex::new((cut[0], x, v, w))));
    }
    let found: Vec<CachePadded<Mutex<(Moved, Option<StepError>)>>> =
        runs.iter().map(|_| CachePadded::new(Mutex::new((Moved::default(), None)))).collect();
    let dispatched = Instant::now();
    team.run(runs.len(), &|member| {
        let Some(run) = runs.get(member) else { return };
        let (first, x, v, w) = &mut *run.lock().unwrap();
        *found[member].lock().unwrap() = drift.run_for_cpu(avx2, (*first, x, v, w), check);
        balance.finished(member, dispatched);
    });
    let mut moved = Moved::default();
    // Runs in index order: the particle reported is the lowest, as on one thread.
    for result in found {
        let (r, error) = result.into_inner().into_inner().unwrap();
        if let Some(error) = error {
            return Err(error);
        }
        moved = moved.max(r);
    }
    Ok(moved)
}

/// The blow-up a free particle's step of `step` and turn of `rotation` shows, if any.
#[cold]
fn blow_up(step_number: u64, particle: usize, step: Vect, rotation: f64, limit: f64) -> Option<StepError> {
    let moved = step.norm();
    if !(moved.is_finite() && rotation.is_finite()) {
        return Some(StepError::NonFinite { step: step_number, particle });
    }
    if rotation.abs() > MAX_ROTATION_PER_STEP_RAD {
        return Some(StepError::Spinning { step: step_number, particle, rotation_rad: rotation.abs() });
    }
    (moved > limit).then_some(StepError::Unstable {
        step: step_number,
        particle,
        step_displacement_m: moved,
        limit_m: limit,
    })
}

/// Cundall's local damping of one force (or torque) component: reduced by
/// α|F| against the motion, and left alone at rest. Shared with the LIGGGHTS
/// worker, which damps in its own callback.
#[inline(always)]
pub fn locally_damped(force: f64, alpha: f64, velocity: f64) -> f64 {
    let against = if velocity > 0.0 {
        1.0
    } else if velocity < 0.0 {
        -1.0
    } else {
        0.0
    };
    force - alpha * force.abs() * against
}
