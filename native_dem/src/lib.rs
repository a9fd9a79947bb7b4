//! gepdem's built-in discrete element solver: 2-D discs joined by soft bonds.
//!
//! * [`laws`]: the soft-bond law and the linear frictional contact, one file each;
//! * [`world`]: the plain data sets (particles, bonds, contacts);
//! * [`neighbors`]: cell-grid contact detection;
//! * [`solver`]: the time step, a pipeline of named stages;
//! * `shares`: how the force stages share out among threads, bit for bit;
//! * `bond_lanes`: the bond stage's kinematics, law and kicks, several bonds per instruction;
//! * [`bond_batch`]: those lanes for an engine that keeps the discs' state itself;
//! * `team`: the threads those stages run on;
//! * `balance`: each thread's part of a stage, by the threads' times;
//! * [`stage_clock`]: where the steps' wall time went, stage by stage;
//! * [`timestep`]: the critical timestep estimate;
//! * [`packing`]: specimen packings (expansive random packing, hexagonal lattice).
//!
//! Units are SI throughout (m, kg, s, N, Pa).

mod affine_frame;
mod balance;
pub mod bond_batch;
mod bond_lanes;
mod cpu;
pub mod dim;
pub mod ffi;
pub mod laws;
pub mod neighbors;
pub mod packing;
mod shares;
pub mod solver;
pub mod stage_clock;
mod team;
pub mod timestep;
pub mod world;

pub use solver::{
    locally_damped, BondEvent, Solver, SolverSettings, StepError, MAX_ROTATION_PER_STEP_RAD, MAX_TRAVEL_RADII_PER_STEP,
    PARALLEL_FROM_PARTICLES,
};
pub use stage_clock::TimeByStage;
pub use world::{Bonds, ContactModel, Contacts, Particles};
