//! The records an engine reports (samples, frames, the run summary): plain
//! serde data. Kept in a file of their own because the LIGGGHTS worker binary,
//! which must not link the gepdem library (see Cargo.toml), compiles this file
//! too, so that both sides of its pipe share one definition.

use serde::{Deserialize, Serialize};

pub use native_dem::TimeByStage;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BondCounts {
    pub intact: usize,
    pub softening: usize,
    pub broken_tension: usize,
    pub broken_shear: usize,
}

/// What an engine reports every `sample_every_steps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub step: u64,
    pub time_s: f64,
    /// Per probe, in `Protocol::probes` order: sum of interaction forces (N).
    pub probe_force_n: Vec<[f64; 2]>,
    /// Per probe: mean particle position (m).
    pub probe_position_m: Vec<[f64; 2]>,
    pub kinetic_energy_j: f64,
    pub strain_energy_j: f64,
    pub bonds: BondCounts,
}

/// The whole specimen at one instant, for VTK.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Frame {
    pub step: u64,
    pub time_s: f64,
    pub position_m: Vec<[f64; 2]>,
    pub radius_m: Vec<f64>,
    pub velocity_m_s: Vec<[f64; 2]>,
    pub force_n: Vec<[f64; 2]>,
    /// Fraction of each particle's bonds that are broken.
    pub damage: Vec<f64>,
    /// `Scene::group_codes` of each particle.
    pub group: Vec<i32>,
    pub bond_pair: Vec<[u32; 2]>,
    pub bond_state: Vec<u8>,
    /// Edge normal stress, tension positive (Pa).
    pub bond_normal_stress_pa: Vec<f64>,
}

/// One line of an external engine's worker stdout (LAMMPS and LIGGGHTS).
#[derive(Serialize, Deserialize)]
pub enum WorkerMessage {
    Sample(Sample),
    Frame(Frame),
    Done(RunSummary),
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunSummary {
    pub steps: u64,
    pub simulated_time_s: f64,
    pub first_softening_step: Option<u64>,
    pub first_break_step: Option<u64>,
    pub neighbour_rebuilds: u64,
    /// Where the run's wall time went, where the engine says (the native
    /// one). Not part of the run's record, which is the same bit for bit on
    /// any thread count: `simulate` writes it under `timing`.
    /// The LIGGGHTS worker, which compiles this file too, has none to report.
    #[serde(skip)]
    #[allow(dead_code)]
    pub time_by_stage: Option<TimeByStage>,
}
