//! The records an engine reports (samples, frames, the run summary): plain
//! serde data. Kept in a file of their own because the LIGGGHTS worker binary,
//! which must not link the gepdem library (see Cargo.toml), compiles this file
//! too, so that both sides of its pipe share one definition.

use serde::{Deserialize, Serialize};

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
    #[serde(skip)]
    pub time_by_stage: Option<TimeByStage>,
}

/// A run's wall time by stage of its steps, and what the threads' waits cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeByStage {
    pub kick_and_drift_s: f64,
    pub neighbour_update_s: f64,
    /// Bonds, contacts, damping and the second half kick.
    pub forces_s: f64,
    pub other_s: f64,
    /// Of the stages' time, what the calling thread spent waiting for its helpers.
    pub waiting_for_threads_s: f64,
    /// Work items of a helper that the calling thread ran, the helper not
    /// having come for them: a host that did not schedule it.
    pub helper_items_run_by_caller: u64,
}

impl TimeByStage {
    pub fn total_s(&self) -> f64 {
        self.kick_and_drift_s + self.neighbour_update_s + self.forces_s + self.other_s
    }

    /// Two runs' times, as one run of both.
    pub fn plus(self, other: TimeByStage) -> TimeByStage {
        TimeByStage {
            kick_and_drift_s: self.kick_and_drift_s + other.kick_and_drift_s,
            neighbour_update_s: self.neighbour_update_s + other.neighbour_update_s,
            forces_s: self.forces_s + other.forces_s,
            other_s: self.other_s + other.other_s,
            waiting_for_threads_s: self.waiting_for_threads_s + other.waiting_for_threads_s,
            helper_items_run_by_caller: self.helper_items_run_by_caller + other.helper_items_run_by_caller,
        }
    }

    /// One line for a person: each stage's share of the steps' time.
    pub fn describe(&self) -> String {
        let total = self.total_s();
        let share = |s: f64| if total > 0.0 { 100.0 * s / total } else { 0.0 };
        let mut line = format!(
            "steps {total:.1} s: kick and drift {:.0} %, neighbour update {:.0} %, forces {:.0} %, other {:.0} %",
            share(self.kick_and_drift_s),
            share(self.neighbour_update_s),
            share(self.forces_s),
            share(self.other_s)
        );
        if self.waiting_for_threads_s > 0.0 || self.helper_items_run_by_caller > 0 {
            line.push_str(&format!(
                "; waiting for threads {:.0} %, {} helper items run by the calling thread",
                share(self.waiting_for_threads_s),
                self.helper_items_run_by_caller
            ));
        }
        line
    }
}
